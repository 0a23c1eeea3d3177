//! The per-cell quality arrays the commands write with a mesh. They would sit best in `quality`
//! (or `io`); they are kept here until one of those modules takes them.

use crate::geometry::{Dim, Dimension, Mesh};
use crate::io::Fields;
use crate::quality::cell_qualities;

/// The cell array `inverse_mean_ratio` (from |det| for inverted cells).
pub(crate) fn inverse_mean_ratio<const D: usize>(mesh: &Mesh<D>) -> Fields
where
    Dim<D>: Dimension<D>,
{
    let q: Vec<f64> = cell_qualities(mesh).iter().map(|c| c.q).collect();
    Fields::default().cell("inverse_mean_ratio", q, 1)
}

/// The per-cell quality arrays written with a mesh: `inverse_mean_ratio` (from |det| for
/// inverted cells) and `inverted` (1 or 0).
pub(crate) fn quality_fields<const D: usize>(mesh: &Mesh<D>) -> Fields
where
    Dim<D>: Dimension<D>,
{
    let q = cell_qualities(mesh);
    Fields::default()
        .cell("inverse_mean_ratio", q.iter().map(|c| c.q).collect(), 1)
        .cell(
            "inverted",
            q.iter().map(|c| f64::from(u8::from(c.inverted))).collect(),
            1,
        )
}
