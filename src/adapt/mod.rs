//! Mesh adaptation: the mesh changes where the tracked boundary can no longer be carried
//! (topology events, fold-over), with the transfer of what is tracked to the new mesh.

pub mod remesh;
