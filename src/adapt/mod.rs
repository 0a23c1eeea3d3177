//! Mesh adaptation between tracking steps: local changes of the mesh topology where the tracked
//! boundary changed a lot.
//!
//! [`boundary`]: edge split and edge collapse on the boundary (and interface) edges and their
//! cells, to keep the boundary spacing within bounds, with a persistent id per boundary vertex.

pub mod boundary;
