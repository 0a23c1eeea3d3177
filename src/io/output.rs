//! Output safety: an output never lands on an input, `--force` removes only what ventrack
//! wrote, and temporary files do not outlive a run.
//!
//! - [`check_output_file`] / [`check_output_folder`] compare canonical paths (symbolic links,
//!   `..` and relative forms resolved; a path that does not exist yet through its nearest
//!   existing ancestor): an output file is never an input, and an output folder never is or
//!   holds one.
//! - [`open_output_folder`] makes a run's folder with a manifest, `.ventrack-manifest`, to
//!   which every file that [`write_atomic`](super::write_atomic) puts in the folder is added
//!   as it is written. `--force` on an existing folder removes the files its manifest lists
//!   (and no other), so results of an earlier, longer run do not stay mixed with the new
//!   ones; a folder without a manifest that holds files is refused even with `--force`.
//! - Temporary files (`NAME.tmpPID`, see [`write_atomic`](super::write_atomic)) left by a
//!   killed run are removed when a folder is opened again, and a SIGINT or SIGTERM removes
//!   this process's own before it exits (status 130).
//! - [`reopen_output_folder`] brings the folder of an interrupted run back to a prefix of its
//!   manifest (what it held after its last complete time) so that the run can continue.

use std::collections::BTreeSet;
use std::fs::OpenOptions;
use std::io::Write as _;
use std::path::{Component, Path, PathBuf};
use std::sync::{Mutex, Once};

use crate::{Error, Result};

/// The manifest of an output folder: one relative path a line.
pub const MANIFEST: &str = ".ventrack-manifest";

/// The canonical form of `p`, which need not exist: its nearest existing ancestor
/// canonicalised, the rest appended (`..` in the rest dropping the part before it).
pub fn canonical(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    let mut head: Vec<Component> = abs.components().collect();
    let mut tail = Vec::new();
    let mut base = loop {
        let path: PathBuf = head.iter().collect();
        if let Ok(c) = path.canonicalize() {
            break c;
        }
        match head.pop() {
            Some(c) => tail.push(c.as_os_str().to_os_string()),
            None => break path,
        }
    };
    for part in tail.iter().rev() {
        match Path::new(part).components().next() {
            Some(Component::ParentDir) => {
                base.pop();
            }
            Some(Component::CurDir) => {}
            _ => base.push(part),
        }
    }
    base
}

/// Refuses an output file that is one of the inputs.
pub fn check_output_file(out: &Path, inputs: &[&Path]) -> Result<()> {
    let o = canonical(out);
    if let Some(i) = inputs.iter().find(|i| canonical(i) == o) {
        return Err(Error::BadInput(format!(
            "{}: the output would overwrite the input {}",
            out.display(),
            i.display()
        )));
    }
    Ok(())
}

/// Refuses an output folder that is an input or holds one (its files could be replaced).
pub fn check_output_folder(out: &Path, inputs: &[&Path]) -> Result<()> {
    let o = canonical(out);
    if let Some(i) = inputs.iter().find(|i| canonical(i).starts_with(&o)) {
        return Err(Error::BadInput(format!(
            "{}: the output folder holds the input {}; write the results elsewhere",
            out.display(),
            i.display()
        )));
    }
    Ok(())
}

/// The folders watched: their canonical path and the names already in their manifest.
static WATCHED: Mutex<Vec<(PathBuf, BTreeSet<PathBuf>)>> = Mutex::new(Vec::new());

/// Makes the output folder `out` of a run: refused when it exists unless `force`; with
/// `force`, the files of its manifest are removed first (see the module notes). The new
/// manifest lists `log_files` (written without [`write_atomic`](super::write_atomic)) and
/// then every file written into the folder; the folder's temporary files are removed on
/// SIGINT and SIGTERM.
pub fn open_output_folder(out: &Path, force: bool, log_files: &[&str]) -> Result<()> {
    if out.exists() {
        if !out.is_dir() {
            return Err(Error::BadInput(format!(
                "{}: the output folder is a file",
                out.display()
            )));
        }
        remove_previous(out, force)?;
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let manifest = out.join(MANIFEST);
    let mut text = String::new();
    for f in log_files {
        text.push_str(f);
        text.push('\n');
    }
    std::fs::write(&manifest, text).map_err(|e| Error::io(&manifest, e))?;
    let names = log_files.iter().map(PathBuf::from).collect();
    let dir = canonical(out);
    if let Ok(mut w) = WATCHED.lock() {
        w.retain(|(d, _)| d != &dir);
        w.push((dir, names));
    }
    install_interrupt_handler();
    Ok(())
}

/// The lines of the manifest of `out`, in the order the files were first written; none when
/// the folder has no manifest.
pub fn manifest_lines(out: &Path) -> Result<Option<Vec<String>>> {
    let manifest = out.join(MANIFEST);
    match std::fs::read(&manifest) {
        Ok(bytes) => {
            let text = String::from_utf8(bytes)
                .map_err(|_| Error::BadInput(format!("{}: not UTF-8 text", manifest.display())))?;
            Ok(Some(text.lines().map(str::to_string).collect()))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(&manifest, e)),
    }
}

/// Brings the run folder `out` back to the first `keep` lines of its manifest, to continue
/// the run that wrote them: the files listed after them (written after that point, and not
/// before it) and stale temporary files are removed, the manifest is cut to those lines, and
/// the folder is watched again as [`open_output_folder`] does.
pub fn reopen_output_folder(out: &Path, keep: usize) -> Result<()> {
    let lines = manifest_lines(out)?.unwrap_or_default();
    let keep = keep.min(lines.len());
    let kept: BTreeSet<PathBuf> = lines[..keep]
        .iter()
        .filter_map(|l| safe_relative(l))
        .collect();
    remove_stale_temporaries(out);
    for rel in lines[keep..].iter().filter_map(|l| safe_relative(l)) {
        let p = out.join(&rel);
        if !kept.contains(&rel) && p.is_file() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    let manifest = out.join(MANIFEST);
    let text: String = lines[..keep].iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(&manifest, text).map_err(|e| Error::io(&manifest, e))?;
    let dir = canonical(out);
    if let Ok(mut w) = WATCHED.lock() {
        w.retain(|(d, _)| d != &dir);
        w.push((dir, kept));
    }
    install_interrupt_handler();
    Ok(())
}

/// With `force`, removes what the manifest of `out` lists; without, refuses the folder.
fn remove_previous(out: &Path, force: bool) -> Result<()> {
    if !force {
        return Err(Error::BadInput(format!(
            "{}: the output folder exists; pass --force to replace it",
            out.display()
        )));
    }
    remove_stale_temporaries(out);
    let manifest = out.join(MANIFEST);
    let Ok(text) = std::fs::read_to_string(&manifest) else {
        let holds_files = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some());
        if !holds_files {
            return Ok(());
        }
        return Err(Error::BadInput(format!(
            "{}: not a ventrack output folder (no {MANIFEST}), so --force will not empty it: \
             remove it yourself or choose another",
            out.display()
        )));
    };
    for rel in text.lines().filter_map(safe_relative) {
        let p = out.join(&rel);
        if p.is_file() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        }
        // Sub-folders that ventrack made are removed once empty.
        if let Some(parent) = rel.parent().filter(|p| !p.as_os_str().is_empty()) {
            let _ = std::fs::remove_dir(out.join(parent));
        }
    }
    std::fs::remove_file(&manifest).map_err(|e| Error::io(&manifest, e))
}

/// A manifest line as a path inside the folder: relative, without `..`.
fn safe_relative(line: &str) -> Option<PathBuf> {
    let p = PathBuf::from(line.trim_end_matches('\r'));
    let inside = p
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    (inside && !line.is_empty()).then_some(p)
}

/// Records that `path` was written (called by `write_atomic`): added to the manifest of the
/// watched folder that holds it, if any.
pub(crate) fn wrote(path: &Path) {
    let Ok(mut w) = WATCHED.lock() else {
        return;
    };
    if w.is_empty() {
        return;
    }
    let p = canonical(path);
    for (dir, names) in w.iter_mut() {
        let Ok(rel) = p.strip_prefix(&*dir) else {
            continue;
        };
        if rel.as_os_str() == MANIFEST || !names.insert(rel.to_path_buf()) {
            return;
        }
        let line = format!("{}\n", rel.display());
        // The manifest only narrows what --force removes; a failed append must not stop a run.
        if let Ok(mut f) = OpenOptions::new().append(true).open(dir.join(MANIFEST)) {
            let _ = f.write_all(line.as_bytes());
        }
        return;
    }
}

/// Whether `name` is a temporary name of `write_atomic`: `NAME.tmp` and digits (of any
/// process when `pid` is `None`).
fn is_temporary(name: &str, pid: Option<u32>) -> bool {
    let Some(at) = name.rfind(".tmp") else {
        return false;
    };
    let digits = &name[at + 4..];
    let numeric = !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit());
    numeric && pid.is_none_or(|p| digits == p.to_string())
}

/// Removes temporary files (of `pid`, or of any process) in `dir` and its sub-folders.
fn remove_temporaries(dir: &Path, pid: Option<u32>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let Ok(kind) = e.file_type() else { continue };
        if kind.is_dir() {
            remove_temporaries(&p, pid);
        } else if kind.is_file() && is_temporary(&e.file_name().to_string_lossy(), pid) {
            let _ = std::fs::remove_file(&p);
        }
    }
}

/// Removes the temporary files that killed runs left in `dir` (any process's: a folder is
/// written by one run at a time).
pub fn remove_stale_temporaries(dir: &Path) {
    remove_temporaries(dir, None);
}

/// On SIGINT or SIGTERM: remove this process's temporary files in the watched folders, then
/// exit with status 130. Installed once; a second handler (a library caller's own) wins.
fn install_interrupt_handler() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| interrupt());
    });
}

/// What SIGINT and SIGTERM do: remove this process's temporary files in the watched folders
/// and exit with status 130. Also called by the test-only stop of a run (`run --stop-after`).
pub fn interrupt() -> ! {
    let pid = std::process::id();
    let dirs: Vec<PathBuf> = WATCHED
        .lock()
        .map(|w| w.iter().map(|(d, _)| d.clone()).collect())
        .unwrap_or_default();
    for d in dirs {
        remove_temporaries(&d, Some(pid));
    }
    eprintln!("interrupted: temporary files removed; the files written so far are kept");
    std::process::exit(130);
}

/// Watches `dir` (an output folder of a command other than `run`): its stale temporary files
/// are removed now and this process's own on SIGINT or SIGTERM.
pub fn watch_output_folder(dir: &Path) {
    remove_stale_temporaries(dir);
    let d = canonical(dir);
    if let Ok(mut w) = WATCHED.lock() {
        if !w.iter().any(|(x, _)| x == &d) {
            w.push((d.clone(), BTreeSet::new()));
        }
    }
    install_interrupt_handler();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_paths_see_through_dots_and_missing_parts() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::create_dir(d.join("a")).unwrap();
        std::fs::write(d.join("a/m.vtu"), b"x").unwrap();
        assert_eq!(
            canonical(&d.join("a/./../a/m.vtu")),
            canonical(&d.join("a/m.vtu"))
        );
        assert_eq!(canonical(&d.join("new/x/../y")), canonical(d).join("new/y"));
        let input = d.join("a/m.vtu");
        assert!(check_output_folder(&d.join("a"), &[&input]).is_err());
        assert!(check_output_folder(&d.join("a/../a/"), &[&input]).is_err());
        assert!(check_output_folder(&d.join("b"), &[&input]).is_ok());
        assert!(check_output_file(&d.join("a/../a/m.vtu"), &[&input]).is_err());
    }

    #[test]
    fn temporary_names_are_told_apart() {
        assert!(is_temporary("step_0001.vtu.tmp1234", None));
        assert!(is_temporary("step_0001.vtu.tmp1234", Some(1234)));
        assert!(!is_temporary("step_0001.vtu.tmp1234", Some(99)));
        assert!(!is_temporary("notes.tmp", None));
        assert!(!is_temporary("report.md", None));
        assert_eq!(safe_relative("../x"), None);
        assert_eq!(safe_relative("/etc/passwd"), None);
        assert_eq!(
            safe_relative("steps/a.vtu"),
            Some(PathBuf::from("steps/a.vtu"))
        );
    }
}
