//! File formats: VTU, VTP, PVD, legacy VTK, OBJ, point tables, and the image formats (PNG,
//! TIFF, NIfTI, VTK image data, DICOM). Algorithms never see a file: they take and return
//! `Mesh<D>`, [`Volume`](crate::image::Volume) and plain arrays; this module turns files into
//! those and back, naming the file in every error. Every writer goes through [`write_atomic`]:
//! the file is written under a temporary name and renamed, so a failed write leaves nothing
//! half written.
//!
//! - meshes: [`read_mesh`] (`.vtu`, `.vtk`, `.vtk.gz`), [`write_vtu`] / [`write_vtu_with`]
//!   (inline base64, optionally zlib), [`write_legacy_vtk`] (ASCII with a `fixed` scalar),
//!   [`write_mesh`] by extension;
//! - surfaces: [`read_surface`] (`.vtp`, `.obj`, legacy `.vtk` / `.vtk.gz`), [`write_vtp`],
//!   [`write_obj`], [`write_surface`] by extension;
//! - volumes: [`read_volume`] (`.png`, `.tif`, `.nii(.gz)`, `.vti`, DICOM, folders and globs
//!   of slices), [`write_volume`] / [`write_mask`] by extension, [`write_png`],
//!   [`write_nifti`], [`write_vti`] / [`write_vti_arrays`];
//! - point tables: CSV targets and polylines;
//! - series: [`write_pvd`], with the `TimeValue` of each step in [`Fields::time`].
//!
//! Array names: point `boundary_id` (and `fixed` in legacy files), `displacement`; cell
//! `region`, `inverse_mean_ratio`, `inverted`.

mod error;
mod input;
pub(crate) use input::read_input;
mod output;
pub use error::FormatError;
pub use output::{
    canonical, check_output_file, check_output_folder, interrupt, manifest_lines,
    open_output_folder, remove_stale_temporaries, reopen_output_folder, watch_output_folder,
    MANIFEST,
};

mod dicom;
mod grid;
mod legacy;
mod nifti;
mod obj;
mod png_tiff;
mod polyline_csv;
mod pvd;
pub mod record;
mod tables;
mod targets;
mod tsv;
mod volume;
mod vti;
mod vtp;
mod vtu;
mod xml;

pub use dicom::read_dicom_series;
pub use legacy::{
    read_legacy_vtk, read_legacy_vtk_any, read_legacy_vtk_surface, write_legacy_vtk,
    write_legacy_vtk_surface, LegacyData,
};
pub use nifti::{world_frame_of, write_nifti, write_nifti_with, NiftiCopy, WorldFrame};
pub use obj::{read_obj, write_obj};
pub use png_tiff::{write_mask_png, write_png};
pub use polyline_csv::{parse_polyline_csv, polyline_csv, read_polyline_csv, write_polyline_csv};
pub use pvd::write_pvd;
pub use tables::{step_table_csv, step_table_markdown};
pub use targets::{read_point_table, PointTable};
pub use tsv::{read_tsv, write_tsv, Table};
pub use volume::{natural_cmp, read_volume, write_mask, write_volume, VolumeReadOptions};
pub use vti::{read_vti, write_vti, write_vti_arrays, VtiArray};
pub use vtp::{read_vtp, write_vtp};
pub use vtu::{read_float_array, read_int_array, read_vtu, write_vtu, write_vtu_with, VtuOptions};

use crate::geometry::{Dim, Dimension, Mesh, Surface};
use crate::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A mesh read from a file, whose dimension is known only at run time.
#[derive(Debug, Clone)]
pub enum AnyMesh {
    /// Triangles.
    D2(Mesh<2>),
    /// Tetrahedra.
    D3(Mesh<3>),
}

/// A surface read from a file, whose dimension is known only at run time.
#[derive(Debug, Clone)]
pub enum AnySurface {
    /// Segments (a 2D boundary).
    D2(Surface<2>),
    /// Triangles (a 3D boundary).
    D3(Surface<3>),
}

/// Options for reading meshes (volumes take [`VolumeReadOptions`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadOptions {
    /// Flip negatively oriented cells of a mesh with mixed orientation instead of failing.
    pub fix_orientation: bool,
}

/// Extra named arrays written with a mesh.
#[derive(Debug, Clone, Default)]
pub struct Fields {
    /// Point arrays: name, values (flat), components per point.
    pub point: Vec<(String, Vec<f64>, usize)>,
    /// Cell arrays: name, values (flat), components per cell.
    pub cell: Vec<(String, Vec<f64>, usize)>,
    /// Integer point arrays (written as `Int32`): name, values (flat), components per point.
    pub point_int: Vec<(String, Vec<i32>, usize)>,
    /// Integer cell arrays (written as `Int32`): name, values (flat), components per cell.
    pub cell_int: Vec<(String, Vec<i32>, usize)>,
    /// 64-bit integer point arrays (written as `Int64`: persistent ids).
    pub point_i64: Vec<(String, Vec<i64>, usize)>,
    /// Integer field data (one `Int64` value each, next to `TimeValue`).
    pub field_int: Vec<(String, i64)>,
    /// The `TimeValue` field array, if the file is one step of a series.
    pub time: Option<f64>,
}

impl Fields {
    /// Adds a point array with `ncomp` components per point.
    pub fn point(mut self, name: &str, values: Vec<f64>, ncomp: usize) -> Self {
        self.point.push((name.to_string(), values, ncomp));
        self
    }

    /// Adds a cell array with `ncomp` components per cell.
    pub fn cell(mut self, name: &str, values: Vec<f64>, ncomp: usize) -> Self {
        self.cell.push((name.to_string(), values, ncomp));
        self
    }

    /// Adds an integer point array (ids, labels, flags) with `ncomp` components per point.
    pub fn point_int(mut self, name: &str, values: Vec<i32>, ncomp: usize) -> Self {
        self.point_int.push((name.to_string(), values, ncomp));
        self
    }

    /// Adds an integer cell array (labels, flags) with `ncomp` components per cell.
    pub fn cell_int(mut self, name: &str, values: Vec<i32>, ncomp: usize) -> Self {
        self.cell_int.push((name.to_string(), values, ncomp));
        self
    }

    /// Adds a 64-bit integer point array (persistent ids) with `ncomp` components per point.
    pub fn point_i64(mut self, name: &str, values: Vec<i64>, ncomp: usize) -> Self {
        self.point_i64.push((name.to_string(), values, ncomp));
        self
    }

    /// Adds an integer to the field data (the mesh generation, say).
    pub fn field_int(mut self, name: &str, value: i64) -> Self {
        self.field_int.push((name.to_string(), value));
        self
    }

    /// Sets the time value.
    pub fn at_time(mut self, t: f64) -> Self {
        self.time = Some(t);
        self
    }
}

/// The lower-case file name of `path` (for choosing a format by extension).
fn lower_name(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

/// Reads a mesh, choosing the format by extension: `.vtu`, `.vtk` or `.vtk.gz` (legacy, ASCII
/// or binary).
pub fn read_mesh(path: &Path, opts: &ReadOptions) -> Result<AnyMesh> {
    let name = lower_name(path);
    if name.ends_with(".vtu") {
        read_vtu(path, opts)
    } else if name.ends_with(".vtk") || name.ends_with(".vtk.gz") {
        read_legacy_vtk(path, opts)
    } else {
        Err(FormatError::UnknownMeshFormat.in_file(path))
    }
}

/// Reads a surface, choosing the format by extension: `.vtp`, `.obj`, or legacy `.vtk` /
/// `.vtk.gz` (POLYDATA, or an unstructured grid of triangles).
pub fn read_surface(path: &Path) -> Result<AnySurface> {
    let name = lower_name(path);
    if name.ends_with(".vtp") {
        read_vtp(path)
    } else if name.ends_with(".obj") {
        read_obj(path)
    } else if name.ends_with(".vtk") || name.ends_with(".vtk.gz") {
        read_legacy_vtk_surface(path)
    } else {
        Err(FormatError::UnknownSurfaceFormat.in_file(path))
    }
}

/// Writes a mesh, choosing the format by extension: `.vtu` (with `opts`) or `.vtk` (legacy
/// ASCII with the `fixed` point scalar).
pub fn write_mesh<const D: usize>(
    path: &Path,
    mesh: &Mesh<D>,
    fields: &Fields,
    opts: &VtuOptions,
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let name = lower_name(path);
    if name.ends_with(".vtu") {
        write_vtu_with(path, mesh, fields, opts)
    } else if name.ends_with(".vtk") {
        write_legacy_vtk(path, mesh, fields)
    } else {
        Err(FormatError::UnknownMeshOutput.in_file(path))
    }
}

/// Writes a surface, choosing the format by extension: `.vtp` (with `fields`), `.obj`, or
/// `.vtk` (legacy ASCII `POLYDATA`, with `fields` but no time value).
pub fn write_surface<const D: usize>(
    path: &Path,
    surface: &Surface<D>,
    fields: &Fields,
) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let name = lower_name(path);
    if name.ends_with(".vtp") {
        write_vtp(path, surface, fields)
    } else if name.ends_with(".obj") {
        write_obj(path, surface)
    } else if name.ends_with(".vtk") {
        write_legacy_vtk_surface(path, surface, fields)
    } else {
        Err(FormatError::UnknownSurfaceOutput.in_file(path))
    }
}

/// Reads a mesh and requires dimension `D`.
pub fn read_mesh_d<const D: usize>(path: &Path, opts: &ReadOptions) -> Result<Mesh<D>>
where
    Dim<D>: Dimension<D>,
{
    let any = read_mesh(path, opts)?;
    let found = match &any {
        AnyMesh::D2(_) => 2,
        AnyMesh::D3(_) => 3,
    };
    let boxed: Box<dyn std::any::Any> = match any {
        AnyMesh::D2(m) => Box::new(m),
        AnyMesh::D3(m) => Box::new(m),
    };
    boxed
        .downcast::<Mesh<D>>()
        .map(|m| *m)
        .map_err(|_| FormatError::MeshDimension { expected: D, found }.in_file(path))
}

/// Sets `boundary_id` from a per-point `fixed` flag read from a file: fixed vertices keep their
/// topological component id (or get a new id when they are not on the topological boundary);
/// vertices not fixed become free.
pub fn boundary_from_fixed<const D: usize>(mesh: &mut Mesh<D>, fixed: &[bool])
where
    Dim<D>: Dimension<D>,
{
    let mut extra = mesh.boundary_id.iter().copied().max().unwrap_or(0);
    for (p, &f) in fixed.iter().enumerate() {
        if !f {
            mesh.boundary_id[p] = 0;
        } else if mesh.boundary_id[p] == 0 {
            extra += 1;
            mesh.boundary_id[p] = extra;
        }
    }
}

/// Writes a file atomically: `write` fills a buffered temporary file next to `path`, which is
/// renamed to `path` only when everything succeeded.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let tmp = temp_name(path);
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        write(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_data()?;
        std::fs::rename(&tmp, path)?;
        output::wrote(path);
        Ok(())
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

fn temp_name(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}
