//! Mesh adaptation between tracking steps: the mesh changes where the tracked boundary changed a
//! lot or can no longer be carried, with the transfer of what is tracked.
//!
//! [`boundary`]: edge split and edge collapse on the boundary (and interface) edges and their
//! cells, to keep the boundary spacing within bounds, with a persistent id per boundary vertex.
//! [`remesh`]: the whole domain remeshed at a topology event (a part splits, merges, vanishes or
//! appears; fold-over), with the first-scan positions and component identity transferred.

pub mod boundary;
pub mod remesh;
