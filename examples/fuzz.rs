//! Long fuzzing runs of the readers, outside CI: `cargo run --release --example fuzz --
//! TARGET SECONDS [SEED]` (TARGET: nifti, niftigz, png, tiff, dicom, vti, vtu, vtp, legacy,
//! obj, polylinecsv, pointtable, scenario, or all). Prints the executions, the accepted cases,
//! the panics (their inputs kept in `fuzz-panics/`), the slowest case and the peak memory.
//!
//! `fuzz case TARGET SEED N FILE` writes the bytes of case N of that run to FILE (to reproduce
//! a slow case); `fuzz seeds DIR` writes every target's seed files to `DIR/TARGET/` (the seed
//! corpus of the cargo-fuzz targets in `fuzz/`).

#[path = "../tests/fuzz/harness.rs"]
mod harness;

use harness::{Length, Target};
use std::time::Duration;

/// The process's peak resident memory (VmHWM), in MiB.
fn peak_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// `case TARGET SEED N FILE`: writes one case's bytes.
fn write_case(args: &[String]) -> Result<(), String> {
    let [t, seed, n, out] = args else {
        return Err("usage: fuzz case TARGET SEED N FILE".into());
    };
    let t = Target::named(t).ok_or(format!("unknown target '{t}'"))?;
    let num = |s: &str| {
        s.parse::<u64>()
            .map_err(|_| format!("'{s}' is not a number"))
    };
    let work = tempfile::tempdir().map_err(|e| e.to_string())?;
    let bytes = harness::case(t, num(seed)?, num(n)?, work.path());
    std::fs::write(out, &bytes).map_err(|e| format!("{out}: {e}"))
}

/// `seeds DIR`: writes the seeds of every target to `DIR/TARGET/seed_N`.
fn write_seeds(args: &[String]) -> Result<(), String> {
    let [dir] = args else {
        return Err("usage: fuzz seeds DIR".into());
    };
    let work = tempfile::tempdir().map_err(|e| e.to_string())?;
    for t in Target::ALL {
        let to = std::path::Path::new(dir).join(format!("{t:?}").to_lowercase());
        std::fs::create_dir_all(&to).map_err(|e| format!("{}: {e}", to.display()))?;
        for (n, b) in harness::fuzz_seeds(t, work.path()).iter().enumerate() {
            let f = to.join(format!("seed_{n}"));
            std::fs::write(&f, b).map_err(|e| format!("{}: {e}", f.display()))?;
        }
    }
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let tool = match args.get(1).map(String::as_str) {
        Some("case") => Some(write_case(&args[2..])),
        Some("seeds") => Some(write_seeds(&args[2..])),
        _ => None,
    };
    if let Some(done) = tool {
        if let Err(e) = done {
            eprintln!("{e}");
            std::process::exit(2);
        }
        return;
    }
    let usage = "usage: fuzz TARGET SECONDS [SEED]";
    let (Some(name), Some(secs)) = (args.get(1), args.get(2).and_then(|s| s.parse::<f64>().ok()))
    else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let seed = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let targets: Vec<Target> = if name == "all" {
        Target::ALL.to_vec()
    } else if let Some(t) = Target::named(name) {
        vec![t]
    } else {
        eprintln!("unknown target '{name}'; {usage}");
        std::process::exit(2);
    };
    let work = tempfile::tempdir().expect("a work folder");
    let keep = std::path::PathBuf::from("fuzz-panics");
    let mut failed = false;
    for t in targets {
        let r = harness::run(
            t,
            seed,
            Length::Time(Duration::from_secs_f64(secs)),
            work.path(),
            &keep,
        );
        println!(
            "{t:?}: {} executions, {} accepted, {} panics, slowest {:.3} s (case {}), peak {:.0} MiB",
            r.executions,
            r.accepted,
            r.panics.len(),
            r.slowest.0.as_secs_f64(),
            r.slowest.1,
            peak_mib()
        );
        failed |= !r.panics.is_empty();
    }
    std::process::exit(i32::from(failed));
}
