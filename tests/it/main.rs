//! The integration tests, one binary: each module was a test file of its own. One binary links
//! the library once instead of once per file, which keeps the release build small and fast.

mod common;

mod adapt_boundary;
mod bids_phantom;
mod boundary_cli;
mod carry;
mod cli_fixes;
mod cli_json;
mod cli_limits;
mod dicom_cli;
mod dicom_lengths;
mod fuzz_findings;
mod fuzz_readers;
mod hostile;
mod image_cli;
mod improve_cli;
mod improve_properties;
mod improve_reference;
mod improve_warp;
mod io_bad_input;
mod io_round_trip;
mod mesh3d;
mod mesh_cli;
mod mesh_surface;
mod meshing_surfaces;
mod pipeline;
mod reach_box;
mod reference_meshes;
mod remesh_quality;
mod reproducible;
mod resume;
mod seed_parts;
mod seeds_first;
mod topology;
mod track;
mod tracking;
mod vertex_ids;
mod wall_motion;
mod warp;
mod warp_affine;
