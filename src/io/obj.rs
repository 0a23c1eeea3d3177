//! Wavefront OBJ surfaces, read with tobj: triangles (`f`) give a 3D surface, lines (`l`) a 2D
//! one (z = 0 everywhere). Written by hand (`v`, then `f` or `l`, 1-based).

use super::grid::{build_surface, SurfaceKind};
use super::{write_atomic, AnySurface};
use crate::geometry::{Dim, Dimension, Surface};
use crate::{Error, Result};
use std::path::Path;

/// Reads an OBJ file; every object's faces are merged into one surface.
pub fn read_obj(path: &Path) -> Result<AnySurface> {
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: false,
        ignore_points: true,
        ignore_lines: false,
    };
    let (file, _) = super::input::open_input(path)?;
    let mut reader = std::io::BufReader::new(file);
    // Materials are irrelevant for geometry: ignore `mtllib`.
    let (models, _) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| Error::bad_file(path, format!("malformed OBJ: {e}")))?;
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut conn: Vec<i64> = Vec::new();
    let mut offsets: Vec<i64> = Vec::new();
    let mut arity = None;
    for m in &models {
        let mesh = &m.mesh;
        let base = points.len() as i64;
        points.extend(mesh.positions.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
        let arities: Vec<u32> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.clone()
        };
        let mut at = 0usize;
        for a in arities {
            if *arity.get_or_insert(a) != a {
                return Err(Error::bad_file(
                    path,
                    "mixed faces and lines: a surface is either lines (2D) or triangles (3D)",
                ));
            }
            let face = mesh
                .indices
                .get(at..at + a as usize)
                .ok_or_else(|| Error::bad_file(path, "malformed OBJ: face indices end early"))?;
            conn.extend(face.iter().map(|&v| base + v as i64));
            at += a as usize;
            offsets.push(conn.len() as i64);
        }
    }
    let kind = match arity {
        Some(2) => SurfaceKind::Lines,
        _ => SurfaceKind::Triangles,
    };
    build_surface(points, &conn, &offsets, kind).map_err(|m| Error::bad_file(path, m))
}

/// Writes a surface as OBJ: `l` segments in 2D (z = 0), `f` triangles in 3D.
pub fn write_obj<const D: usize>(path: &Path, surface: &Surface<D>) -> Result<()>
where
    Dim<D>: Dimension<D>,
{
    write_atomic(path, |w| {
        writeln!(w, "# ventrack surface")?;
        for p in &surface.points {
            let z = crate::geometry::to_xyz(p)[2];
            writeln!(w, "v {:?} {:?} {:?}", p[0], p[1], z)?;
        }
        use crate::geometry::FacetShape::{Segment, Triangle};
        let key = match <Dim<D>>::FACET_SHAPE {
            Segment => "l",
            Triangle => "f",
        };
        for f in surface.facets.chunks_exact(D) {
            write!(w, "{key}")?;
            for v in f {
                write!(w, " {}", v + 1)?;
            }
            writeln!(w)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Point;

    /// Facet corners as coordinates: tobj renumbers vertices in order of first use.
    fn corners<const D: usize>(s: &Surface<D>) -> Vec<Point<D>> {
        s.facets.iter().map(|&v| s.points[v as usize]).collect()
    }

    #[test]
    fn round_trip_and_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("s.obj");
        let sq = Surface::<2>::from_loops(&[vec![
            Point::<2>::new(0.1, 0.0),
            Point::<2>::new(1.0, 0.0),
            Point::<2>::new(1.0, 1.0 / 3.0),
        ]])
        .unwrap();
        write_obj(&f, &sq).unwrap();
        let AnySurface::D2(r) = read_obj(&f).unwrap() else {
            panic!("2D expected")
        };
        assert_eq!(corners(&r), corners(&sq));
        let p = vec![
            Point::<3>::new(0.0, 0.0, 0.0),
            Point::<3>::new(1.0, 0.0, 0.0),
            Point::<3>::new(0.0, 1.0, 0.0),
            Point::<3>::new(0.0, 0.0, 0.7),
        ];
        let tet = Surface::<3>::new(p, vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]).unwrap();
        write_obj(&f, &tet).unwrap();
        let AnySurface::D3(r) = read_obj(&f).unwrap() else {
            panic!("3D expected")
        };
        assert_eq!(corners(&r), corners(&tet));
        assert!(r.is_closed_and_oriented());
        for (text, expect) in [
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "OBJ"),
            ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "non-finite"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nl 1 2\n", "mixed"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n", "repeats"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "OBJ"),
            ("v 0 0 0\nv 1 0 0\nv 0 1", "OBJ"),
            (
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n",
                "only triangles",
            ),
            ("v 0 0\n", "OBJ"),
            ("", "empty"),
        ] {
            std::fs::write(&f, text).unwrap();
            let e = read_obj(&f).unwrap_err();
            let m = e.to_string();
            assert!(m.contains("s.obj") && m.contains(expect), "{text:?}: {m}");
            assert_eq!(e.exit_code(), 2);
        }
    }
}
