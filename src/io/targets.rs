//! Point tables: CSV files `id,x,y[,z]` with a header, one row per mesh vertex (the targets of
//! prescribed vertices for `ventrack warp`).

use super::FormatError;
use crate::Result;
use std::path::Path;

/// A table of vertex positions read from CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct PointTable {
    /// Coordinates per row (2 or 3).
    pub dim: usize,
    /// Mesh vertex index per row.
    pub ids: Vec<usize>,
    /// Coordinates, `dim` per row.
    pub coords: Vec<f64>,
}

/// Reads a CSV point table `id,x,y[,z]`: a header line whose first column is `id`, then one
/// row per vertex. Values may be NaN (they are parsed, so the caller can name the vertex);
/// anything that is not a number is an error naming the file and the line.
pub fn read_point_table(path: &Path) -> Result<PointTable> {
    let text = super::input::read_input_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(FormatError::TableEmpty.in_file(path));
    };
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
    if cols.first().map(String::as_str) != Some("id") || !(cols.len() == 3 || cols.len() == 4) {
        return Err(FormatError::TableHeader {
            found: header.trim().to_string(),
        }
        .in_file(path));
    }
    let dim = cols.len() - 1;
    let mut ids = Vec::new();
    let mut coords = Vec::new();
    for (ln, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != dim + 1 {
            return Err(FormatError::TableFields {
                line: ln + 1,
                found: f.len(),
                expected: dim + 1,
            }
            .in_file(path));
        }
        let id: usize = f[0].parse().map_err(|_| {
            FormatError::TableIndex {
                line: ln + 1,
                text: f[0].to_string(),
            }
            .in_file(path)
        })?;
        ids.push(id);
        for v in &f[1..] {
            let x: f64 = v.parse().map_err(|_| {
                FormatError::TableNumber {
                    line: ln + 1,
                    text: v.to_string(),
                }
                .in_file(path)
            })?;
            coords.push(x);
        }
    }
    if ids.is_empty() {
        return Err(FormatError::TableNoRows.in_file(path));
    }
    Ok(PointTable { dim, ids, coords })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_tables_and_names_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        std::fs::write(&p, "id,x,y\n3,0.5,1\n7,nan,2e-3\n").unwrap();
        let t = read_point_table(&p).unwrap();
        assert_eq!((t.dim, t.ids.clone()), (2, vec![3, 7]));
        assert!(t.coords[2].is_nan() && t.coords[3] == 2e-3);
        std::fs::write(&p, "id,x,y,z\n1,0,0\n").unwrap();
        let e = read_point_table(&p).unwrap_err();
        assert!(e.to_string().contains("line 2: 3 fields"), "{e}");
        std::fs::write(&p, "x,y\n1,2\n").unwrap();
        assert_eq!(read_point_table(&p).unwrap_err().exit_code(), 2);
        std::fs::write(&p, "id,x,y\n-1,0,0\n").unwrap();
        assert!(read_point_table(&p)
            .unwrap_err()
            .to_string()
            .contains("not a vertex index"));
    }
}
