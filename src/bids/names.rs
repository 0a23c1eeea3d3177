//! Derivative file names: BIDS entities first (`sub-<label>[_ses-<label>]_desc-ventricles`),
//! then the suffix and extension; BIDS has suffixes for masks (`_mask.nii.gz`) but none for
//! meshes, boundaries or series, so those take ventrack's own (`_mesh.vtu`, `_boundary.vtp`,
//! `_series.pvd`, `_volumes.tsv`, `_report.md`, `_quality.json`, `_scenario.toml`).

use std::path::{Path, PathBuf};

/// The `desc` entity of every ventrack derivative.
pub const DESC: &str = "ventricles";

/// `dir/sub-<sub>_desc-ventricles_<what>`.
pub fn subject_file(dir: &Path, sub: &str, what: &str) -> PathBuf {
    dir.join(format!("sub-{sub}_desc-{DESC}_{what}"))
}

/// `dir/sub-<sub>_ses-<ses>_desc-ventricles_<what>`.
pub fn session_file(dir: &Path, sub: &str, ses: &str, what: &str) -> PathBuf {
    dir.join(format!("sub-{sub}_ses-{ses}_desc-{DESC}_{what}"))
}

/// True when `name` is `key-value` entities (letters and digits; `sub` first) joined by `_`,
/// then `_<suffix>` and an extension: the BIDS entity rules a derivative name follows.
pub fn is_bids_name(name: &str) -> bool {
    let Some((stem, _ext)) = name.split_once('.') else {
        return false;
    };
    let parts: Vec<&str> = stem.split('_').collect();
    let Some((suffix, entities)) = parts.split_last() else {
        return false;
    };
    let alnum = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric());
    alnum(suffix)
        && entities.first().is_some_and(|e| e.starts_with("sub-"))
        && entities
            .iter()
            .all(|e| e.split_once('-').is_some_and(|(k, v)| alnum(k) && alnum(v)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_the_entities_and_follow_the_rules() {
        let p = session_file(Path::new("anat"), "01", "02", "mask.nii.gz");
        assert_eq!(
            p,
            Path::new("anat/sub-01_ses-02_desc-ventricles_mask.nii.gz")
        );
        let name = p.file_name().unwrap().to_str().unwrap();
        assert!(is_bids_name(name));
        let s = subject_file(Path::new("d"), "01", "series.pvd");
        assert!(is_bids_name(s.file_name().unwrap().to_str().unwrap()));
        for bad in [
            "series.pvd",
            "sub-01_desc-x_y-z.vtu",
            "ses-01_sub-01_mask.nii",
            "sub-0_1_mask.nii",
            "sub-01_mask",
        ] {
            assert!(!is_bids_name(bad), "{bad}");
        }
    }
}
