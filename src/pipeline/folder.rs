//! The output folder of `ventrack run`: a [`Sink`] that writes every result as it comes, each
//! file atomically, so a run that fails part way keeps the times it finished.
//!
//! `series.pvd` (improved steps, real times), `deformed.pvd` (FEMWARP alone), `times.pvd` (the
//! mesh at each scan time), `steps/*.vtu`, `scans.pvd` with `scans/scan_T.vti` (image, masks,
//! level sets), `boundary_T.vtp`, `quality.csv`, `quality.json`, `report.md`, `log.txt` and
//! `figures/*.png`.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};

use super::sink::{Reached, Sink, Start, Step};
use super::{Scan, Segmented, TrackError};
use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};
use crate::io::record::{write_record, Record};
use crate::io::{self, Fields, VtiArray};
use crate::quality::cell_qualities;
use crate::{Error, Result};

/// How a run's output folder behaves.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Replace an existing output folder.
    pub force: bool,
    /// No progress output (the log file is still written).
    pub quiet: bool,
}

/// The output folder sink.
pub struct OutputFolder {
    out: PathBuf,
    name: String,
    description: String,
    log: Log,
    series: Vec<(f64, String)>,
    deformed: Vec<(f64, String)>,
    at_times: Vec<(f64, String)>,
}

impl OutputFolder {
    /// Makes the folder `out` (refused when it exists, unless `force`) and opens its log.
    pub fn create(out: &Path, name: &str, description: &str, opts: &RunOptions) -> Result<Self> {
        if out.exists() && !opts.force {
            return Err(TrackError::OutputExists {
                path: out.to_path_buf(),
            }
            .into());
        }
        io::open_output_folder(out, opts.force, &["log.txt"])?;
        for sub in ["steps", "scans", "figures"] {
            let d = out.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        }
        Ok(OutputFolder {
            out: out.to_path_buf(),
            name: name.to_string(),
            description: description.to_string(),
            log: Log::new(out, opts.quiet)?,
            series: Vec::new(),
            deformed: Vec::new(),
            at_times: Vec::new(),
        })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.out
    }

    fn write_series(&self) -> Result<()> {
        io::write_pvd(&self.out.join("series.pvd"), &self.series)?;
        io::write_pvd(&self.out.join("deformed.pvd"), &self.deformed)?;
        io::write_pvd(&self.out.join("times.pvd"), &self.at_times)
    }

    fn write_record(&self, record: &Record) -> Result<()> {
        let rec = Record {
            name: self.name.clone(),
            description: self.description.clone(),
            ..record.clone()
        };
        write_record(&self.out, &rec)
    }

    fn write_mesh<const D: usize>(
        &self,
        name: &str,
        mesh: &Mesh<D>,
        initial: &[Point<D>],
        time: f64,
    ) -> Result<()>
    where
        Dim<D>: Dimension<D>,
    {
        io::write_vtu(
            &self.out.join(name),
            mesh,
            &step_fields(mesh, initial, time),
        )
    }
}

impl<const D: usize> Sink<D> for OutputFolder
where
    Dim<D>: Dimension<D> + Figures<D>,
{
    fn note(&mut self, line: &str) {
        self.log.line(line);
    }

    fn stage(&mut self, what: &str) {
        self.log.bar.set_message(what.to_string());
    }

    fn scans(&mut self, scans: &[Scan<D>], segmented: &[Segmented]) -> Result<()> {
        let mut series = Vec::new();
        for (t, (scan, d)) in scans.iter().zip(segmented).enumerate() {
            let name = format!("scans/scan_{t:03}.vti");
            write_scan(&self.out.join(&name), d)?;
            series.push((scan.time, name));
        }
        io::write_pvd(&self.out.join("scans.pvd"), &series)
    }

    fn initial(&mut self, s: &Start<'_, D>) -> Result<()> {
        let name = "steps/step_0000.vtu".to_string();
        self.write_mesh(&name, s.mesh, &s.mesh.points, s.time)?;
        self.series.push((s.time, name.clone()));
        self.deformed.push((s.time, name.clone()));
        self.at_times.push((s.time, name));
        self.write_series()?;
        io::write_vtp(
            &self.out.join("boundary_000.vtp"),
            s.boundary,
            &Fields::default(),
        )?;
        let title = format!("initial mesh (t = {})", s.time);
        <Dim<D> as Figures<D>>::mesh(&self.out.join("figures/mesh_000.png"), &title, s.mesh)
    }

    fn step(&mut self, s: &Step<'_, D>) -> Result<()> {
        let g = s.number;
        let raw_name = format!("steps/deformed_{g:04}.vtu");
        let name = format!("steps/step_{g:04}.vtu");
        self.write_mesh(&raw_name, s.deformed, s.initial_points, s.time)?;
        self.write_mesh(&name, s.improved, s.initial_points, s.time)?;
        self.deformed.push((s.time, raw_name));
        self.series.push((s.time, name));
        self.write_series()
    }

    fn time(&mut self, r: &Reached<'_, D>) -> Result<()> {
        let t = r.index;
        let name = format!("time_{t:03}.vtu");
        self.write_mesh(&name, r.mesh, r.initial_points, r.time)?;
        self.at_times.push((r.time, name));
        self.write_series()?;
        io::write_vtp(
            &self.out.join(format!("boundary_{t:03}.vtp")),
            r.boundary,
            &Fields::default().point("movement", r.movement.to_vec(), 1),
        )?;
        <Dim<D> as Figures<D>>::movement(
            &self
                .out
                .join(format!("figures/movement_{:03}_{t:03}.png", t - 1)),
            &format!("time {} -> {t}", t - 1),
            r.previous,
            r.boundary,
        )?;
        <Dim<D> as Figures<D>>::mesh(
            &self.out.join(format!("figures/mesh_{t:03}.png")),
            &format!("mesh at t = {}, improved", r.time),
            r.mesh,
        )
    }

    fn record(&mut self, record: &Record) -> Result<()> {
        self.write_record(record)
    }

    fn finish(&mut self, record: &Record) -> Result<()> {
        if record.failure.is_none() {
            histograms(&self.out.join("figures/quality_histograms.png"), record)?;
        }
        // The report of whatever was done, also after a failure.
        self.write_record(record)?;
        if record.failure.is_none() {
            self.log.line(&format!(
                "done: {} steps; open {} in ParaView, read {}",
                record.steps.len(),
                self.out.join("series.pvd").display(),
                self.out.join("report.md").display()
            ));
        }
        Ok(())
    }
}

/// The image, masks and level sets of one time as `.vti`.
fn write_scan(path: &Path, d: &Segmented) -> Result<()> {
    let array = |name, values| VtiArray {
        name,
        components: 1,
        values,
    };
    io::write_vti_arrays(
        path,
        &d.image,
        &[
            array("image", &d.image.data),
            array("ventricles", &d.ventricles.data),
            array("outer", &d.outer.data),
            array("level_set", &d.phi.data),
            array("domain_level_set", &d.domain.data),
        ],
    )
}

/// Point and cell arrays of one step: displacement from the initial mesh, quality.
fn step_fields<const D: usize>(mesh: &Mesh<D>, initial: &[Point<D>], time: f64) -> Fields
where
    Dim<D>: Dimension<D>,
{
    let mut disp = Vec::with_capacity(3 * mesh.n_points());
    for (p, q) in mesh.points.iter().zip(initial) {
        for c in 0..3 {
            disp.push(if c < D { p[c] - q[c] } else { 0.0 });
        }
    }
    let q = cell_qualities(mesh);
    Fields::default()
        .point("displacement", disp, 3)
        .cell("inverse_mean_ratio", q.iter().map(|c| c.q).collect(), 1)
        .cell(
            "inverted",
            q.iter().map(|c| f64::from(u8::from(c.inverted))).collect(),
            1,
        )
        .at_time(time)
}

/// The quality histograms of the initial mesh and of every later time (FEMWARP's last step
/// and improved).
fn histograms(path: &Path, rec: &Record) -> Result<()> {
    let initial = rec
        .initial
        .as_ref()
        .map(|q| ("initial mesh".to_string(), q.histogram));
    let panels: Vec<(String, [usize; 11])> = initial
        .into_iter()
        .chain(rec.times.iter().skip(1).flat_map(|r| {
            let mut v = Vec::new();
            if let Some(dq) = &r.deformed {
                v.push((format!("t = {}: FEMWARP (last step)", r.time), dq.histogram));
            }
            v.push((format!("t = {}: improved", r.time), r.quality.histogram));
            v
        }))
        .collect();
    crate::report::quality_histograms(path, &panels)
}

/// The figures that differ by dimension.
pub trait Figures<const D: usize> {
    /// A picture of the mesh coloured by quality (2D; a 3D mesh is looked at in ParaView).
    fn mesh(path: &Path, title: &str, mesh: &Mesh<D>) -> Result<()>;
    /// The boundary movement from one time to the next (in 3D projected on the x-y plane).
    fn movement(path: &Path, title: &str, from: &Surface<D>, to: &Surface<D>) -> Result<()>;
}

impl Figures<2> for Dim<2> {
    fn mesh(path: &Path, title: &str, mesh: &Mesh<2>) -> Result<()> {
        let q: Vec<f64> = cell_qualities(mesh).iter().map(|c| c.q).collect();
        crate::report::mesh_figure(path, title, mesh, &q)
    }

    fn movement(path: &Path, title: &str, from: &Surface<2>, to: &Surface<2>) -> Result<()> {
        crate::report::boundary_movement(path, title, &from.points, &to.points)
    }
}

impl Figures<3> for Dim<3> {
    fn mesh(_: &Path, _: &str, _: &Mesh<3>) -> Result<()> {
        Ok(())
    }

    fn movement(path: &Path, title: &str, from: &Surface<3>, to: &Surface<3>) -> Result<()> {
        let xy = |s: &Surface<3>| -> Vec<Point<2>> {
            s.points
                .iter()
                .map(|p| Point::<2>::new(p[0], p[1]))
                .collect()
        };
        let title = format!("{title} (x-y projection)");
        crate::report::boundary_movement(path, &title, &xy(from), &xy(to))
    }
}

/// The run's log: `log.txt` in the output folder, and the progress line unless quiet.
struct Log {
    file: std::fs::File,
    bar: ProgressBar,
    quiet: bool,
}

impl Log {
    fn new(out: &Path, quiet: bool) -> Result<Self> {
        let path = out.join("log.txt");
        let file = std::fs::File::create(&path).map_err(|e| Error::io(&path, e))?;
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            let b = ProgressBar::new_spinner();
            b.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            b
        };
        Ok(Log { file, bar, quiet })
    }

    /// A decision or result: to the log file and above the progress line.
    fn line(&mut self, msg: &str) {
        // The log is a record for the user; a failed write must not stop the run.
        let _ = writeln!(self.file, "{msg}");
        if self.quiet {
            return;
        }
        if self.bar.is_hidden() {
            // Not a terminal (a pipe or a log file): plain lines.
            eprintln!("{msg}");
        } else {
            self.bar.println(msg);
        }
    }
}

impl Drop for Log {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
