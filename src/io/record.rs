//! The tables of a tracking run: `quality.csv` (one row per accepted FEMWARP step),
//! `quality.json` (the whole record) and `report.md` (the paper's tables, the times and the
//! distance to the truth). The pipeline fills a [`Record`]; this module only formats it.

use super::write_atomic;
use crate::quality::QualityStats;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// One accepted FEMWARP step.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StepRow {
    /// Step number over the whole run (1, 2, ...).
    pub step: usize,
    /// The scan time being approached (1-based index).
    pub time_index: usize,
    /// The step's time, interpolated between the scans.
    pub time: f64,
    /// Fraction of the remaining way taken: `(1/2)^halvings`.
    pub fraction: f64,
    /// Halvings needed.
    pub halvings: u32,
    /// Inverted cells after the untried full step.
    pub inverted_full_step: usize,
    /// Iterations of the interior solve (0 for the direct solver).
    pub solve_iterations: usize,
    /// Quality straight out of FEMWARP.
    pub deformed: QualityStats,
    /// Quality after the improvement.
    pub improved: QualityStats,
    /// Feasible Newton's iterations.
    pub newton_iterations: usize,
    /// Newton's objective before.
    pub objective_before: Option<f64>,
    /// Newton's objective after.
    pub objective_after: Option<f64>,
    /// The pattern search's worst q before and after.
    pub pattern_search: Option<(f64, f64)>,
}

/// One scan time.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TimeRow {
    /// Index of the time (0 is the first scan).
    pub index: usize,
    /// The scan's time.
    pub time: f64,
    /// The scan's name (its file).
    pub file: String,
    /// The ventricle threshold used.
    pub threshold: f64,
    /// Ventricle area or volume of the segmentation.
    pub ventricles_segmented: f64,
    /// Ventricle area or volume inside the zero level set.
    pub ventricles_level_set: f64,
    /// Iterations of the constant-speed evolution to this time.
    pub evolution_iterations: Option<usize>,
    /// Largest distance of a carried vertex to the zero level set (voxels).
    pub carried_max_residual_voxels: Option<f64>,
    /// How much less even the carried spacing became.
    pub carried_spacing_ratio: Option<f64>,
    /// The boundary adaptation after the warp to this time: splits and collapses (none when
    /// it changed nothing).
    #[serde(default)]
    pub adapted: Option<[usize; 2]>,
    /// Accepted FEMWARP steps to this time.
    pub steps: usize,
    /// Area or volume of the mesh.
    pub mesh_measure: f64,
    /// Quality of the mesh at this time (after improvement).
    pub quality: QualityStats,
    /// Quality of the last step straight out of FEMWARP.
    pub deformed: Option<QualityStats>,
    /// The tracked boundary against the true one, when known.
    pub truth: Option<TruthDistance>,
    /// What the registration did.
    pub registration: Option<String>,
    /// The mesh generation at this time: 0 for the initial mesh, one more at every remesh.
    pub generation: usize,
    /// The ventricle components at this time, with their identity over time.
    pub components: Vec<ComponentRow>,
}

/// One ventricle component at one time.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ComponentRow {
    /// Its id, kept from scan to scan by overlap (a new id where a part appears or splits off).
    pub id: u32,
    /// The ids of the previous time's components it overlaps (empty at the first time, and
    /// for a part that appeared).
    pub parents: Vec<u32>,
    /// Its area or volume in the level set the mesh follows.
    pub level_set: f64,
    /// Its area or volume inside the tracked mesh boundary.
    pub mesh: Option<f64>,
}

/// The tracked ventricle boundary against the true one.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct TruthDistance {
    /// Mean distance of the tracked ventricle vertices to the true boundary (mm).
    pub mean_mm: f64,
    /// Hausdorff distance (mm): the larger of the farthest tracked vertex from the true
    /// boundary and the farthest true-boundary point from the tracked vertices.
    pub hausdorff_mm: f64,
    /// The same in pixels (voxels) of the smallest spacing.
    pub mean_px: f64,
    /// Hausdorff distance in pixels.
    pub hausdorff_px: f64,
}

/// The ventricles' size at one scan time, from the tracked mesh, beside the segmentation's and
/// the truth's, with the clinical measures read off the tracked boundary.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct VolumeRow {
    /// Index of the time (0 is the first scan).
    pub index: usize,
    /// The scan's time.
    pub time: f64,
    /// Area (mm^2, 2D) or volume (mm^3, 3D) of each ventricle of the tracked mesh (each hole
    /// the tracked boundary encloses), in the same order at every time.
    pub ventricles: Vec<f64>,
    /// Their sum.
    pub total: f64,
    /// The segmentation's ventricle area or volume (voxel count times voxel size).
    pub segmented: f64,
    /// The true mask's, when known (phantoms).
    pub truth: Option<f64>,
    /// The total in mL (3D only: mm^3 / 1000).
    pub total_ml: Option<f64>,
    /// Evans' index (2D axial slices): widest frontal-horn span over the widest span of the
    /// outline.
    pub evans_index: Option<f64>,
    /// Frontal-occipital horn ratio (2D axial slices): the frontal and occipital horn spans'
    /// mean over the outline's widest span.
    pub frontal_occipital_horn_ratio: Option<f64>,
}

/// One input file and its checksum.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InputChecksum {
    /// The file (as given).
    pub file: String,
    /// Its size in bytes (all files of a folder together).
    pub bytes: u64,
    /// CRC-32 of its bytes (of a folder: of its files in name order), in hex.
    pub crc32: String,
}

/// What makes a run reproducible: the program, the command, the settings with every default
/// filled in, and the inputs. These are the only fields two runs of the same inputs may
/// differ in.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Provenance {
    /// `ventrack` and its version.
    pub version: String,
    /// The command line, one argument per entry.
    pub command_line: Vec<String>,
    /// The resolved settings (the scenario with every default filled in).
    pub settings: serde_json::Value,
    /// The input files and their checksums.
    pub inputs: Vec<InputChecksum>,
}

/// Everything `report.md` and `quality.json` show.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Record {
    /// The scenario's name.
    pub name: String,
    /// What it shows.
    pub description: String,
    /// 2 or 3.
    pub dim: usize,
    /// How the initial mesh was made, with its size.
    pub initial_mesh: String,
    /// Quality of the initial mesh.
    pub initial: Option<QualityStats>,
    /// Every time reached.
    pub times: Vec<TimeRow>,
    /// Every accepted step.
    pub steps: Vec<StepRow>,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    /// The ventricles' size at every time reached (filled by the output folder).
    pub volumes: Vec<VolumeRow>,
    /// Version, command line, settings and inputs (filled by the output folder).
    pub provenance: Option<Provenance>,
}

/// Writes `quality.csv`, `volumes.csv`, `quality.json` and `report.md` into `out`.
pub fn write_record(out: &Path, rec: &Record) -> Result<()> {
    write_text(&out.join("quality.csv"), &quality_csv(rec))?;
    write_text(&out.join("volumes.csv"), &volumes_csv(rec))?;
    let json = serde_json::to_string_pretty(rec)
        .map_err(|e| Error::Failed(format!("quality.json: {e}")))?;
    write_text(&out.join("quality.json"), &json)?;
    write_text(&out.join("report.md"), &report_markdown(rec))
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))
}

/// The step table as CSV.
pub fn quality_csv(rec: &Record) -> String {
    let mut csv = String::from(
        "step,time_index,time,fraction,halvings,inverted_full_step,solve_iterations,\
         deformed_min,deformed_avg,deformed_rms,deformed_max,deformed_std,improved_min,\
         improved_avg,improved_rms,improved_max,improved_std,newton_iterations,\
         objective_before,objective_after,ps_worst_before,ps_worst_after\n",
    );
    let opt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    for r in &rec.steps {
        let (a, b) = (&r.deformed, &r.improved);
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.step,
            r.time_index,
            r.time,
            r.fraction,
            r.halvings,
            r.inverted_full_step,
            r.solve_iterations,
            a.min,
            a.avg,
            a.rms,
            a.max,
            a.std,
            b.min,
            b.avg,
            b.rms,
            b.max,
            b.std,
            r.newton_iterations,
            opt(r.objective_before),
            opt(r.objective_after),
            opt(r.pattern_search.map(|p| p.0)),
            opt(r.pattern_search.map(|p| p.1)),
        );
    }
    csv
}

/// `report.md`: the times, the paper's quality tables, the steps and the list of files.
pub fn report_markdown(rec: &Record) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# {}\n", rec.name);
    if !rec.description.is_empty() {
        let _ = writeln!(md, "{}\n", rec.description);
    }
    if let Some(f) = &rec.failure {
        let _ = writeln!(
            md,
            "**The run failed:** {f}\n\nEverything below was completed before the failure.\n"
        );
    }
    let _ = writeln!(md, "{}D. {}\n", rec.dim, rec.initial_mesh);
    volumes_table(&mut md, rec);
    times_table(&mut md, rec);
    quality_table(&mut md, rec);
    steps_table(&mut md, rec);
    md.push_str(FILES);
    provenance_section(&mut md, rec);
    md
}

/// The volume table as CSV: one row per time, one column per ventricle.
pub fn volumes_csv(rec: &Record) -> String {
    let n = rec
        .volumes
        .iter()
        .map(|r| r.ventricles.len())
        .max()
        .unwrap_or(0);
    let unit = if rec.dim == 2 { "mm2" } else { "mm3" };
    let mut csv = String::from("index,time");
    for k in 1..=n {
        let _ = write!(csv, ",ventricle_{k}_{unit}");
    }
    let _ = writeln!(
        csv,
        ",total_{unit},segmented_{unit},truth_{unit},total_ml,evans_index,\
         frontal_occipital_horn_ratio"
    );
    let opt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
    for r in &rec.volumes {
        let _ = write!(csv, "{},{}", r.index, r.time);
        for k in 0..n {
            let _ = write!(csv, ",{}", opt(r.ventricles.get(k).copied()));
        }
        let _ = writeln!(
            csv,
            ",{},{},{},{},{},{}",
            r.total,
            r.segmented,
            opt(r.truth),
            opt(r.total_ml),
            opt(r.evans_index),
            opt(r.frontal_occipital_horn_ratio)
        );
    }
    csv
}

fn volumes_table(md: &mut String, rec: &Record) {
    if rec.volumes.is_empty() {
        return;
    }
    let unit = if rec.dim == 2 { "mm^2" } else { "mm^3" };
    let _ = writeln!(
        md,
        "## Ventricles\n\nFrom the tracked mesh (the exact area or volume of every hole its \
         boundary encloses), beside the segmentation's and the truth's.\n\n| # | time | each \
         ({unit}) | tracked ({unit}) | segmented ({unit}) | truth ({unit}) | tracked vs truth \
         | mL | Evans' index | FOHR |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    let opt =
        |x: Option<f64>, p: usize| x.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into());
    for r in &rec.volumes {
        let each: Vec<String> = r.ventricles.iter().map(|v| format!("{v:.1}")).collect();
        let diff = r
            .truth
            .filter(|&t| t > 0.0)
            .map(|t| format!("{:+.1}%", 100.0 * (r.total - t) / t))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} | {:.1} | {} | {diff} | {} | {} | {} |",
            r.index,
            r.time,
            each.join(" / "),
            r.total,
            r.segmented,
            opt(r.truth, 1),
            opt(r.total_ml, 3),
            opt(r.evans_index, 3),
            opt(r.frontal_occipital_horn_ratio, 3)
        );
    }
    md.push('\n');
}

fn provenance_section(md: &mut String, rec: &Record) {
    let Some(p) = &rec.provenance else {
        return;
    };
    let _ = writeln!(
        md,
        "\n## Reproducibility\n\n- program: {}\n- command: `{}`",
        p.version,
        p.command_line.join(" ")
    );
    for i in &p.inputs {
        let _ = writeln!(
            md,
            "- input `{}`: {} bytes, CRC-32 {}",
            i.file, i.bytes, i.crc32
        );
    }
    let settings = serde_json::to_string_pretty(&p.settings).unwrap_or_default();
    let _ = writeln!(
        md,
        "\nThe resolved settings (every default filled in):\n\n```json\n{settings}\n```"
    );
}

fn times_table(md: &mut String, rec: &Record) {
    let unit = if rec.dim == 2 { "mm^2" } else { "mm^3" };
    let _ = writeln!(
        md,
        "## Times\n\n| # | time | threshold | ventricles, segmented ({unit}) | ventricles, level \
         set ({unit}) | evolution iterations | carried: residual (voxels) / spacing ratio | \
         steps | distance to truth: mean / Hausdorff, mm (pixels) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in &rec.times {
        let mut carried = match (r.carried_max_residual_voxels, r.carried_spacing_ratio) {
            (Some(a), Some(b)) => format!("{a:.4} / {b:.3}"),
            _ => "-".into(),
        };
        if let Some([s, c]) = r.adapted {
            carried += &format!("; adapted: {s} splits, {c} collapses");
        }
        let truth = match r.truth {
            Some(t) => format!(
                "{:.3} / {:.3} ({:.2} / {:.2})",
                t.mean_mm, t.hausdorff_mm, t.mean_px, t.hausdorff_px
            ),
            None => "-".into(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.1} | {:.1} | {} | {} | {} | {} |",
            r.index,
            r.time,
            r.threshold,
            r.ventricles_segmented,
            r.ventricles_level_set,
            r.evolution_iterations
                .map(|i| i.to_string())
                .unwrap_or_else(|| "-".into()),
            carried,
            r.steps,
            truth
        );
    }
}

fn stats_cells(q: &QualityStats) -> String {
    format!(
        "{:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {}",
        q.min, q.avg, q.rms, q.max, q.std, q.inverted
    )
}

fn quality_table(md: &mut String, rec: &Record) {
    let _ = writeln!(
        md,
        "\n## Mesh quality (inverse mean ratio; 1 is ideal)\n\nAt each time: the mesh straight \
         out of FEMWARP at its last step and after the improvement (feasible Newton, then the \
         worst-cell pattern search where the worst cell is above the threshold). Inverted \
         cells are counted and left out of the figures.\n\n| time | mesh | min | avg | rms | \
         max | std | inverted |\n|---|---|---|---|---|---|---|---|"
    );
    for r in &rec.times {
        if let Some(dq) = &r.deformed {
            let _ = writeln!(md, "| {} | FEMWARP | {} |", r.time, stats_cells(dq));
            let _ = writeln!(
                md,
                "| {} | improved | {} |",
                r.time,
                stats_cells(&r.quality)
            );
        } else {
            let _ = writeln!(md, "| {} | initial | {} |", r.time, stats_cells(&r.quality));
        }
    }
    let inverted: usize = rec
        .steps
        .iter()
        .map(|r| r.deformed.inverted + r.improved.inverted)
        .sum();
    if let Some(last) = rec.times.last().filter(|_| rec.times.len() > 1) {
        let _ = writeln!(
            md,
            "\nInverted cells over all {} written steps: {inverted}. This run ends at avg {:.4}, \
             worst {:.4}. For comparison, the paper's 2D runs end at avg 1.14, worst 3.86 \
             (Table 1), worst 4.34 after the pattern search (Table 3) and worst 8.93 after it \
             (Table 4).",
            rec.steps.len(),
            last.quality.avg,
            last.quality.max
        );
    }
}

fn steps_table(md: &mut String, rec: &Record) {
    let _ = writeln!(
        md,
        "\n## Steps\n\n| step | time | fraction | halvings | worst q, FEMWARP | worst q, \
         Newton + PS | avg q, FEMWARP | avg q, improved | Newton iterations |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    for r in &rec.steps {
        let _ = writeln!(
            md,
            "| {} | {:.4} | {:.4e} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} |",
            r.step,
            r.time,
            r.fraction,
            r.halvings,
            r.deformed.max,
            r.improved.max,
            r.deformed.avg,
            r.improved.avg,
            r.newton_iterations
        );
    }
}

const FILES: &str = "\n## Files\n\n- `series.pvd`: every step after improvement (real times); \
`deformed.pvd`: the same steps straight out of FEMWARP; `times.pvd`: the mesh at each \
scan time (the step files it reached, not copies). VTU files are zlib-compressed. Point \
arrays `displacement` (from the initial mesh), `boundary_id`; cell arrays \
`inverse_mean_ratio`, `inverted` (Int32, 0 or 1), `region`.\n- `scans.pvd`: images, masks \
and level sets; `scans/*.nii.gz`: the masks and level sets as NIfTI (RAS+).\n- \
`boundary.pvd` with `boundary_T.vtp`: the tracked boundary vertices (same index at every \
time) with `movement`, `normal_displacement` (from the previous time, outward positive) and \
`normal_displacement_since_first`.\n- `volumes.csv`: the ventricles' size at every time. \
`quality.csv`, `quality.json`: the step table.\n- `figures/`: volumes over time, quality \
histograms, boundary movement, meshes (2D).\n- `log.txt`: the decisions of the run.\n";
