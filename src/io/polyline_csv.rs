//! Closed 2D polylines as CSV: a header `loop,x,y` (or `id,loop,x,y`, as `ventrack boundary`
//! writes, the `id` column ignored), then one row per point in loop order. Rows
//! of one loop are consecutive and share the loop label (any integer); each loop is closed
//! implicitly (the last point joins the first). Blank lines and lines starting with `#` are
//! ignored. Outer boundaries run counter-clockwise and holes clockwise, as in
//! [`Surface<2>`](crate::geometry::Surface).

use super::{write_atomic, FormatError};
use crate::geometry::{Point, Surface};
use crate::{Error, Result};
use std::path::Path;

/// Parses polyline CSV text; `path` only names the source in errors.
pub fn parse_polyline_csv(text: &str, path: &Path) -> Result<Surface<2>> {
    let mut loops: Vec<Vec<Point<2>>> = Vec::new();
    let mut labels: Vec<i64> = Vec::new();
    let mut header = false;
    // Columns before `loop` (an `id` column) are skipped.
    let mut skip = 0;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let all: Vec<&str> = line.split(',').map(str::trim).collect();
        if !header {
            skip = usize::from(all == ["id", "loop", "x", "y"]);
            if all[skip..] != ["loop", "x", "y"] {
                return Err(FormatError::CsvHeader {
                    line: i + 1,
                    found: line.to_string(),
                }
                .in_file(path));
            }
            header = true;
            continue;
        }
        if all.len() != 3 + skip {
            return Err(FormatError::CsvFields {
                line: i + 1,
                found: all.len(),
            }
            .in_file(path));
        }
        let fields = &all[skip..];
        let label: i64 = fields[0].parse().map_err(|_| {
            FormatError::CsvLabel {
                line: i + 1,
                label: fields[0].to_string(),
            }
            .in_file(path)
        })?;
        let mut xy = [0.0; 2];
        for k in 0..2 {
            xy[k] = fields[k + 1]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    FormatError::CsvNumber {
                        line: i + 1,
                        text: fields[k + 1].to_string(),
                    }
                    .in_file(path)
                })?;
        }
        if labels.last() != Some(&label) {
            if labels.contains(&label) {
                return Err(FormatError::CsvLoopSplit { line: i + 1, label }.in_file(path));
            }
            labels.push(label);
            loops.push(Vec::new());
        }
        // Proven: a loop was pushed just above when the label changed.
        loops
            .last_mut()
            .expect("a current loop")
            .push(Point::<2>::new(xy[0], xy[1]));
    }
    if !header {
        return Err(FormatError::CsvEmpty.in_file(path));
    }
    if loops.is_empty() {
        return Err(FormatError::CsvNoPoints.in_file(path));
    }
    for (k, l) in loops.iter().enumerate() {
        if l.len() < 3 {
            return Err(FormatError::CsvShortLoop {
                label: labels[k],
                points: l.len(),
            }
            .in_file(path));
        }
    }
    Surface::from_loops(&loops).map_err(|e| Error::bad_file(path, e.to_string()))
}

/// Reads a polyline CSV file.
pub fn read_polyline_csv(path: &Path) -> Result<Surface<2>> {
    let text = super::input::read_input_text(path)?;
    parse_polyline_csv(&text, path)
}

/// The CSV text of the loops of a 2D surface (loop labels 0, 1, ...). `None` when the surface is
/// not made of closed loops.
pub fn polyline_csv(surface: &Surface<2>) -> Option<String> {
    let mut s = String::from("loop,x,y\n");
    for (k, l) in surface.loops()?.iter().enumerate() {
        for &p in l {
            let q = surface.points[p as usize];
            s.push_str(&format!("{k},{:?},{:?}\n", q[0], q[1]));
        }
    }
    Some(s)
}

/// Writes the loops of a 2D surface as polyline CSV (through [`write_atomic`]).
pub fn write_polyline_csv(path: &Path, surface: &Surface<2>) -> Result<()> {
    let text = polyline_csv(surface).ok_or(FormatError::NotLoops)?;
    write_atomic(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors() {
        let s = crate::meshing::shapes::disk_with_elliptical_hole(0.3);
        let text = polyline_csv(&s).unwrap();
        let back = parse_polyline_csv(&text, Path::new("b.csv")).unwrap();
        assert_eq!(back, s);
        let p = Path::new("b.csv");
        for (bad, what) in [
            ("", "empty file"),
            ("x,y\n0,0\n", "header"),
            ("loop,x,y\n0,0,0\n0,1,0\n", "at least 3"),
            ("loop,x,y\n0,0,0\n0,1,nan\n0,1,1\n", "line 3"),
            (
                "loop,x,y\n0,0,0\n0,1,0\n0,1,1\n1,5,5\n0,2,2\n",
                "not consecutive",
            ),
            ("loop,x,y\n0,0,0,1\n", "3 fields"),
        ] {
            let e = parse_polyline_csv(bad, p).unwrap_err().to_string();
            assert!(e.starts_with("b.csv") && e.contains(what), "{e}");
        }
    }
}
