//! Opening input files: a folder where a file is expected, a file that cannot be read, one
//! larger than the memory budget and text that is not UTF-8 are the input's fault (exit 2,
//! naming the file), unlike a failure to write an output (exit 1).

use std::fs::File;
use std::io::Read;
use std::path::Path;

use super::FormatError;
use crate::{budget, Error, Result};

/// The input's I/O error as bad input: the file and the system's reason.
pub(crate) fn unreadable(path: &Path, e: &std::io::Error) -> Error {
    let reason = match e.kind() {
        std::io::ErrorKind::NotFound => "no such file or folder".to_string(),
        _ => e.to_string(),
    };
    FormatError::Unreadable { reason }.in_file(path)
}

/// The size of the input file `path`, refusing a folder or anything else that is not a file.
pub(crate) fn input_len(path: &Path) -> Result<u64> {
    let meta = std::fs::metadata(path).map_err(|e| unreadable(path, &e))?;
    if meta.is_dir() {
        return Err(FormatError::NotAFile {
            found: "a folder".into(),
        }
        .in_file(path));
    }
    if !meta.is_file() {
        return Err(FormatError::NotAFile {
            found: "not a regular file".into(),
        }
        .in_file(path));
    }
    Ok(meta.len())
}

/// Opens an input file, after [`input_len`]'s checks and the budget's for its size.
pub(crate) fn open_input(path: &Path) -> Result<(File, u64)> {
    let len = input_len(path)?;
    budget::check(|| format!("{}: the file", path.display()), len.into(), 1)?;
    let f = File::open(path).map_err(|e| unreadable(path, &e))?;
    Ok((f, len))
}

/// The bytes of an input file.
pub(crate) fn read_input(path: &Path) -> Result<Vec<u8>> {
    let (mut f, len) = open_input(path)?;
    let mut bytes = Vec::new();
    bytes
        .try_reserve_exact(len as usize)
        .map_err(|_| budget_error(path, len.into()))?;
    f.read_to_end(&mut bytes)
        .map_err(|e| unreadable(path, &e))?;
    Ok(bytes)
}

/// The text of an input file, refusing bytes that are not UTF-8 with the line they are on.
pub(crate) fn read_input_text(path: &Path) -> Result<String> {
    input_text(path, read_input(path)?)
}

/// `bytes` as UTF-8 text, or bad input naming the line of the first byte that is not.
pub(crate) fn input_text(path: &Path, bytes: Vec<u8>) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        FormatError::NotUtf8 { line }.in_file(path)
    })
}

/// Decompresses gzip `bytes`, refusing more than the budget allows (a small file can expand a
/// thousandfold).
pub(crate) fn gunzip_input(path: &Path, bytes: &[u8]) -> Result<Vec<u8>> {
    let limit = budget::max_memory();
    let mut out = Vec::new();
    flate2::read::MultiGzDecoder::new(bytes)
        .take(limit.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| Error::bad_file(path, format!("gzip: {e}")))?;
    if out.len() as u64 > limit {
        return Err(budget_error(path, out.len() as u128));
    }
    Ok(out)
}

fn budget_error(path: &Path, bytes: u128) -> Error {
    budget::BudgetError {
        what: format!("{}: the file's content", path.display()),
        bytes,
        limit: budget::max_memory(),
    }
    .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_or_a_missing_file_is_bad_input_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_input(dir.path()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("folder"), "{e}");
        let e = read_input(&dir.path().join("nothing.vtu")).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("nothing.vtu"), "{e}");
    }

    #[test]
    fn text_that_is_not_utf8_names_its_line() {
        let e =
            input_text(Path::new("a.csv"), b"loop,x,y\n0,1,2\n0,\xff,1\n".to_vec()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(
            e.to_string().contains("a.csv") && e.to_string().contains("line 3"),
            "{e}"
        );
    }
}
