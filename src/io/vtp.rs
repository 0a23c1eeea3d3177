//! VTP (VTK XML PolyData) surfaces: 2D boundaries as lines, 3D boundaries as triangles.

use super::grid::{build_surface, SurfaceKind};
use super::vtu::{
    check_fields, header, read_xml, take_points, write_array, write_fields, write_i64_fields,
    write_int_fields, write_points, write_time, VtuOptions,
};
use super::{write_atomic, AnySurface, Fields};
use crate::geometry::{Dim, Dimension, Surface};
use crate::{Error, Result};
use std::path::Path;

/// Writes a surface as VTP: segments as 2-point `Lines` in 2D (z = 0), triangles as `Polys` in
/// 3D, with the extra `fields` (point arrays per surface point, cell arrays per facet, and the
/// field data: `TimeValue` and the integers of [`Fields::field_int`]).
pub fn write_vtp<const D: usize>(path: &Path, surface: &Surface<D>, fields: &Fields) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    let opts = VtuOptions::default();
    check_fields(fields, surface.points.len(), surface.n_facets()).map_err(Error::BadInput)?;
    write_atomic(path, |w| {
        let nf = surface.n_facets();
        w.write_all(header("PolyData", &opts).as_bytes())?;
        writeln!(w, "  <PolyData>")?;
        write_time(w, fields, &opts)?;
        use crate::geometry::FacetShape::{Segment, Triangle};
        let (nl, npoly, block) = match <Dim<D>>::FACET_SHAPE {
            Segment => (nf, 0, "Lines"),
            Triangle => (0, nf, "Polys"),
        };
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{nl}\" NumberOfStrips=\"0\" NumberOfPolys=\"{npoly}\">",
            surface.points.len()
        )?;
        writeln!(w, "      <PointData>")?;
        write_fields(w, &fields.point, &opts)?;
        write_int_fields(w, &fields.point_int, &opts)?;
        write_i64_fields(w, &fields.point_i64, &opts)?;
        writeln!(w, "      </PointData>")?;
        writeln!(w, "      <CellData>")?;
        write_fields(w, &fields.cell, &opts)?;
        write_int_fields(w, &fields.cell_int, &opts)?;
        writeln!(w, "      </CellData>")?;
        write_points(w, &surface.points, &opts)?;
        writeln!(w, "      <{block}>")?;
        let conn: Vec<u8> = surface
            .facets
            .iter()
            .flat_map(|&v| (v as i64).to_le_bytes())
            .collect();
        write_array(w, "connectivity", "Int64", 1, &conn, &opts)?;
        let offsets: Vec<u8> = (1..=nf)
            .flat_map(|f| ((f * D) as i64).to_le_bytes())
            .collect();
        write_array(w, "offsets", "Int64", 1, &offsets, &opts)?;
        writeln!(w, "      </{block}>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Reads a VTP surface: `Lines` (polylines, split into segments) give a 2D surface and need
/// z = 0 everywhere; `Polys` (triangles only) give a 3D one. Vertices, strips, or lines and
/// polygons together are refused.
pub fn read_vtp(path: &Path) -> Result<AnySurface> {
    let mut f = read_xml(path)?;
    (|| {
        if f.kind != "PolyData" {
            return Err(format!("expected VTK PolyData, found type \"{}\"", f.kind));
        }
        let np = f.count("NumberOfPoints")?;
        let nl = f.count("NumberOfLines")?;
        let npoly = f.count("NumberOfPolys")?;
        for what in ["NumberOfVerts", "NumberOfStrips"] {
            if f.count(what)? > 0 {
                return Err(format!("{what} > 0: only lines or triangles are supported"));
            }
        }
        if nl > 0 && npoly > 0 {
            return Err(format!(
                "the file has {nl} lines and {npoly} polygons: a surface is either lines (2D) or triangles (3D)"
            ));
        }
        let points = take_points(&mut f, np)?;
        let (block, n, kind) = if nl > 0 {
            ("Lines", nl, SurfaceKind::Lines)
        } else {
            ("Polys", npoly, SurfaceKind::Triangles)
        };
        let (conn, offsets) = if n == 0 {
            (Vec::new(), Vec::new())
        } else {
            let mut get = |name: &str| {
                f.take(block, Some(name))
                    .ok_or_else(|| format!("the <{block}> block has no '{name}' array"))
                    .and_then(|a| a.values.into_i64(name))
            };
            (get("connectivity")?, get("offsets")?)
        };
        if offsets.len() != n {
            return Err(format!(
                "the Piece announces {n} {block} but there are {} offsets",
                offsets.len()
            ));
        }
        build_surface(points, &conn, &offsets, kind)
    })()
    .map_err(|m| Error::bad_file(path, m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    #[test]
    fn round_trip_2d_and_3d() {
        let dir = tempfile::tempdir().unwrap();
        let sq = Surface::<2>::from_loops(&[vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0),
        ]])
        .unwrap();
        let f = dir.path().join("s.vtp");
        write_vtp(&f, &sq, &Fields::default().point("d", vec![1.0; 6], 2)).unwrap();
        let AnySurface::D2(r) = read_vtp(&f).unwrap() else {
            panic!("2D expected")
        };
        assert_eq!(r, sq);
        let p = vec![
            Point::<3>::new(0.0, 0.0, 0.0),
            Point::<3>::new(1.0, 0.0, 0.0),
            Point::<3>::new(0.0, 1.0, 0.0),
            Point::<3>::new(0.0, 0.0, 1.0),
        ];
        let tet = Surface::<3>::new(p, vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]).unwrap();
        assert!(tet.is_closed_and_oriented());
        write_vtp(&f, &tet, &Fields::default()).unwrap();
        let AnySurface::D3(r) = read_vtp(&f).unwrap() else {
            panic!("3D expected")
        };
        assert_eq!(r, tet);
    }

    #[test]
    fn ids_parents_and_generation_are_read_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let sq = Surface::<2>::from_loops(&[vec![
            Point::<2>::new(0.0, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0),
        ]])
        .unwrap();
        let f = dir.path().join("ids.vtp");
        let big = (1i64 << 53) + 1;
        let fields = Fields::default()
            .point_i64("vertex_id", vec![7, big, -1], 1)
            .point_i64("parent_ids", vec![-1, -1, 3, 4, -1, -1], 2)
            .field_int("generation", 2)
            .at_time(1.5);
        write_vtp(&f, &sq, &fields).unwrap();
        let read = |section, name| super::super::read_int_array(&f, section, name).unwrap();
        assert_eq!(read("PointData", "vertex_id"), Some((vec![7, big, -1], 1)));
        let parents = read("PointData", "parent_ids");
        assert_eq!(parents, Some((vec![-1, -1, 3, 4, -1, -1], 2)));
        assert_eq!(read("FieldData", "generation"), Some((vec![2], 1)));
        assert_eq!(read("PointData", "absent"), None);
        let time = super::super::read_float_array(&f, "FieldData", "TimeValue").unwrap();
        assert_eq!(time, Some((vec![1.5], 1)));
        // One tuple too few is refused before writing.
        let short = Fields::default().point_i64("vertex_id", vec![1, 2], 1);
        assert!(write_vtp(&dir.path().join("short.vtp"), &sq, &short).is_err());
    }
}
