//! Tab-separated tables as BIDS writes them (`participants.tsv`, `sub-<label>_sessions.tsv`):
//! a header row naming the columns, then one row per record; `n/a` for a missing value.

use super::{write_atomic, FormatError};
use crate::{Error, Result};
use std::path::Path;

/// A TSV table: its column names and its rows (every row as wide as the header).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// The rows, cell by cell.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// Parses TSV text: blank lines are skipped; a row of another width than the header is an
    /// error naming its line.
    pub fn parse(text: &str) -> std::result::Result<Self, FormatError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, head)) = lines.next() else {
            return Err(FormatError::EmptyTable);
        };
        let header: Vec<String> = head.split('\t').map(|c| c.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (i, line) in lines {
            let row: Vec<String> = line.split('\t').map(|c| c.trim().to_string()).collect();
            if row.len() != header.len() {
                return Err(FormatError::TableRowWidth {
                    line: i + 1,
                    found: row.len(),
                    expected: header.len(),
                });
            }
            rows.push(row);
        }
        Ok(Table { header, rows })
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The cell of `row` in column `name`, `None` when the column is absent or the cell `n/a`.
    pub fn get(&self, row: usize, name: &str) -> Option<&str> {
        let c = self.column(name)?;
        let v = self.rows.get(row)?.get(c)?.as_str();
        (v != "n/a" && !v.is_empty()).then_some(v)
    }

    /// The table as TSV text.
    pub fn to_text(&self) -> String {
        let mut s = self.header.join("\t");
        s.push('\n');
        for r in &self.rows {
            s.push_str(&r.join("\t"));
            s.push('\n');
        }
        s
    }
}

/// Reads a TSV file; a file that is not UTF-8 text or breaks the layout is bad input naming it.
pub fn read_tsv(path: &Path) -> Result<Table> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Error::from(FormatError::TableNotText).in_file(path))?;
    Table::parse(&text).map_err(|e| Error::from(e).in_file(path))
}

/// Writes a TSV file atomically.
pub fn write_tsv(path: &Path, table: &Table) -> Result<()> {
    let text = table.to_text();
    write_atomic(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_bids_sessions_and_round_trips() {
        let t = Table::parse("session_id\tacq_time\nses-01\t2020-01-02T10:00:00\n\nses-02\tn/a\n")
            .unwrap();
        assert_eq!(t.header, ["session_id", "acq_time"]);
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.get(0, "acq_time"), Some("2020-01-02T10:00:00"));
        assert_eq!(t.get(1, "acq_time"), None);
        assert_eq!(t.get(0, "age"), None);
        assert_eq!(Table::parse(&t.to_text()).unwrap(), t);
    }

    #[test]
    fn a_short_row_names_its_line() {
        let e = Table::parse("a\tb\n1\t2\n3\n").unwrap_err();
        assert_eq!(
            e,
            FormatError::TableRowWidth {
                line: 3,
                found: 1,
                expected: 2
            }
        );
        assert!(e.to_string().contains("line 3"), "{e}");
        assert_eq!(Table::parse("\n\n").unwrap_err(), FormatError::EmptyTable);
    }
}
