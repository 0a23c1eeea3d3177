//! The output folder of `ventrack run`: a [`Sink`] that writes every result as it comes, each
//! file atomically, so a run that fails part way keeps the times it finished.
//!
//! `series.pvd` (improved steps, real times), `deformed.pvd` (FEMWARP alone), `times.pvd` (the
//! step files of the scan times, no copies), `steps/*.vtu` (zlib-compressed), `scans.pvd` with
//! `scans/scan_T.vti` (image, masks, level sets) and their NIfTI copies `scans/*_T.nii.gz`
//! (RAS+), `boundary.pvd` with `boundary_T.vtp` (movement, signed normal displacement,
//! displacement since the first scan, persistent `vertex_id` and `parent_ids`),
//! `volumes.csv`, `quality.csv`, `quality.json`, `report.md`, `log.txt` and `figures/*.png`;
//! after every complete time a checkpoint `resume/time_T.toml`, from which `--resume`
//! continues an interrupted run (see [`super::resume`]).

use std::any::Any;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};

use super::measures::{signed_normal_displacement, ventricle_measures};
use super::resume::{self, FolderState, Lists, Saved, StopAfter};
use super::sink::{Checkpoint, Reached, Restart, Sink, Start, Step};
use super::{Scan, Segmented, TrackError};
use crate::adapt::boundary::VertexIds;
use crate::geometry::{Dim, Dimension, Mesh, Point, Surface};
use crate::image::{mask_measure, Volume};
use crate::io::record::{write_record, InputChecksum, Provenance, Record, VolumeRow};
use crate::io::{self, Fields, NiftiCopy, VtiArray, WorldFrame};
use crate::quality::cell_qualities;
use crate::report::profile::{self, Stage};
use crate::report::ScanView;
use crate::{Error, Result};

/// How a run's output folder behaves.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Replace an existing output folder.
    pub force: bool,
    /// No progress output (the log file is still written).
    pub quiet: bool,
    /// Version, command line and settings for the report (the folder adds the scans'
    /// checksums); none from library callers that do not say.
    pub provenance: Option<Provenance>,
    /// Continue the interrupted run of the existing folder after its last complete time;
    /// refused when the folder was written with other settings or inputs.
    pub resume: bool,
    /// Test-only: stop as if interrupted at this point (see [`StopAfter`]).
    pub stop_after: Option<StopAfter>,
}

/// A folder opened to resume: its checkpoints, used once the scans are segmented.
struct Pending {
    saved: Vec<Saved>,
    /// Manifest lines to keep: up to the last checkpoint's own.
    keep: usize,
}

/// What the folder keeps of each scan for the volume table.
#[derive(Debug, Clone, Copy)]
struct ScanSize {
    segmented: f64,
    truth: Option<f64>,
}

/// The output folder sink.
pub struct OutputFolder {
    out: PathBuf,
    name: String,
    description: String,
    log: Log,
    lists: Lists,
    provenance: Option<Provenance>,
    sizes: Vec<ScanSize>,
    /// Every scan's image (after registration) and world frame, for the figures over it.
    images: Vec<(Volume, WorldFrame)>,
    volumes: Vec<VolumeRow>,
    /// The first time's boundary (a `Surface<D>`), for the displacement since the first.
    first: Option<Box<dyn Any>>,
    /// The checkpoints to resume from, until the run asks for them.
    pending: Option<Pending>,
    stop_after: Option<StopAfter>,
    /// Every scan's seeds and what the leak test left out, for the report.
    segmentation: Vec<String>,
}

impl OutputFolder {
    /// Makes the folder `out` (refused when it exists, unless `force`) and opens its log; with
    /// `resume`, opens the existing folder of an interrupted run instead, after checking that
    /// it holds a complete time written with the same settings (nothing is changed in it
    /// until the run asks for its checkpoints, [`Sink::resume`]).
    pub fn create(out: &Path, name: &str, description: &str, opts: &RunOptions) -> Result<Self> {
        let pending = if opts.resume {
            let (saved, keep) = resume::load(out)?;
            if let Some(last) = saved.last() {
                resume::same_run(out, last, opts.provenance.as_ref())?;
                resume::scans_unchanged(out, &last.inputs)?;
            }
            Some(Pending { saved, keep })
        } else {
            Self::make(out, opts)?;
            None
        };
        let last = pending.as_ref().and_then(|p| p.saved.last());
        Ok(OutputFolder {
            out: out.to_path_buf(),
            name: name.to_string(),
            description: description.to_string(),
            log: match pending {
                Some(_) => Log::replaying(opts.quiet),
                None => Log::new(out, opts.quiet)?,
            },
            lists: last.map(|s| s.lists.clone()).unwrap_or_default(),
            provenance: opts.provenance.clone(),
            sizes: Vec::new(),
            images: Vec::new(),
            volumes: last.map(|s| s.volumes.clone()).unwrap_or_default(),
            first: None,
            pending,
            stop_after: opts.stop_after,
            segmentation: Vec::new(),
        })
    }

    /// Makes the folder of a new run and its sub-folders.
    fn make(out: &Path, opts: &RunOptions) -> Result<()> {
        if out.exists() && !opts.force {
            return Err(TrackError::OutputExists {
                path: out.to_path_buf(),
            }
            .into());
        }
        io::open_output_folder(out, opts.force, &["log.txt"])?;
        for sub in ["steps", "scans", "figures", resume::DIR] {
            let d = out.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        }
        Ok(())
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.out
    }

    /// The mesh file (relative to the folder) at every scan time reached so far, with its
    /// time: the initial mesh, then the improved mesh of each time's last step.
    pub fn time_meshes(&self) -> &[(f64, String)] {
        &self.lists.at_times
    }

    fn write_series(&self) -> Result<()> {
        let l = &self.lists;
        io::write_pvd(&self.out.join("series.pvd"), &l.series)?;
        io::write_pvd(&self.out.join("deformed.pvd"), &l.deformed)?;
        io::write_pvd(&self.out.join("times.pvd"), &l.at_times)?;
        io::write_pvd(&self.out.join("boundary.pvd"), &l.boundaries)
    }

    fn write_record(&self, record: &Record) -> Result<()> {
        let rec = Record {
            name: self.name.clone(),
            description: self.description.clone(),
            volumes: self.volumes.clone(),
            provenance: self.provenance.clone(),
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
        (ids, generation): (&VertexIds, usize),
    ) -> Result<()>
    where
        Dim<D>: Dimension<D>,
    {
        let fields = step_fields(mesh, initial, time);
        io::write_vtu(
            &self.out.join(name),
            mesh,
            &with_ids(fields, ids, 0..mesh.n_points(), generation),
        )
    }

    /// The boundary of time `t` with its motion arrays, listed in `boundary.pvd`.
    fn write_boundary<const D: usize>(
        &mut self,
        t: usize,
        time: f64,
        boundary: &Surface<D>,
        fields: Fields,
    ) -> Result<()>
    where
        Dim<D>: Dimension<D>,
    {
        let name = format!("boundary_{t:03}.vtp");
        io::write_vtp(&self.out.join(&name), boundary, &fields.at_time(time))?;
        self.lists.boundaries.push((time, name));
        self.write_series()
    }

    /// The scan of time `t` as the figures draw it.
    fn scan_view(&self, t: usize) -> Option<ScanView<'_>> {
        self.images.get(t).map(|(image, frame)| ScanView {
            image,
            frame: *frame,
        })
    }

    /// The volume row of time `t` from its tracked boundary, and the volume figure so far.
    fn add_volumes<const D: usize>(&mut self, t: usize, time: f64, b: &Surface<D>) -> Result<()>
    where
        Dim<D>: Dimension<D> + Figures<D>,
    {
        let ventricles = ventricle_measures(b);
        let total: f64 = ventricles.iter().sum();
        let size = self.sizes.get(t).copied();
        let (evans, fohr) = <Dim<D> as Figures<D>>::horn_ratios(b);
        if let Some((image, frame)) = self.images.get(t) {
            let path = self
                .out
                .join(format!("figures/boundary_on_scan_{t:03}.png"));
            let title = format!("tracked boundary on scan {t} (t = {time})");
            let scan = ScanView {
                image,
                frame: *frame,
            };
            let first = self.first_boundary::<D>();
            <Dim<D> as Figures<D>>::overlay(&path, &title, scan, b, first)?;
        }
        self.volumes.push(VolumeRow {
            index: t,
            time,
            total,
            ventricles,
            segmented: size.map_or(f64::NAN, |s| s.segmented),
            truth: size.and_then(|s| s.truth),
            total_ml: (D == 3).then_some(total / 1000.0),
            evans_index: evans,
            frontal_occipital_horn_ratio: fohr,
        });
        self.plot_volumes(D)
    }

    /// The first time's boundary, once the initial mesh is written.
    fn first_boundary<const D: usize>(&self) -> Option<&Surface<D>> {
        self.first.as_ref().and_then(|b| b.downcast_ref())
    }

    /// The volume figure of the rows so far.
    fn plot_volumes(&self, dim: usize) -> Result<()> {
        crate::report::volume_plot(
            &self.out.join("figures/volumes.png"),
            &format!("{}: ventricles over time", self.name),
            dim,
            &self.volumes,
        )
    }

    /// The checkpoints of the folder opened to resume, once: the folder is cut back to its
    /// last complete time (the files of the interrupted one removed, the log cut) and its
    /// series, tables and volume figure are written as they were at that time.
    fn take_pending<const D: usize>(&mut self) -> Result<Vec<Restart<D>>>
    where
        Dim<D>: Dimension<D>,
    {
        let Some(p) = self.pending.take() else {
            return Ok(Vec::new());
        };
        let restarts = (p.saved.iter().enumerate())
            .map(|(t, s)| s.restart::<D>(&self.out.join(resume::file_name(t))))
            .collect::<Result<Vec<_>>>()?;
        let (Some(last), Some(first)) = (p.saved.last(), restarts.first()) else {
            return Ok(Vec::new());
        };
        io::reopen_output_folder(&self.out, p.keep)?;
        self.log.reopen(&self.out.join("log.txt"), last.log_bytes)?;
        self.first = Some(Box::new(first.boundary.clone()));
        self.write_series()?;
        self.write_record(&last.record)?;
        self.plot_volumes(D)?;
        self.log.notice(&format!(
            "resuming {} after time {} ({} steps done)",
            self.out.display(),
            last.index,
            last.record.steps.len()
        ));
        Ok(restarts)
    }

    /// Writes the checkpoint of a complete time (the last file of that time).
    fn write_checkpoint<const D: usize>(&mut self, c: &Checkpoint<'_, D>) -> Result<()> {
        let manifest_lines = io::manifest_lines(&self.out)?.map_or(0, |l| l.len());
        let state = FolderState {
            provenance: self.provenance.as_ref(),
            lists: &self.lists,
            volumes: &self.volumes,
            log_bytes: self.log.bytes(),
            manifest_lines,
        };
        let text = toml::to_string(&Saved::of(c, &state)?)
            .map_err(|e| Error::Failed(format!("the checkpoint of time {}: {e}", c.index)))?;
        let path = self.out.join(resume::file_name(c.index));
        io::write_atomic(&path, |w| w.write_all(text.as_bytes()))?;
        if self.stop_after == Some(StopAfter::Time(c.index)) {
            io::interrupt();
        }
        Ok(())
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

    fn segmentation(&mut self, line: &str) {
        self.log.line(line);
        self.segmentation.push(line.to_string());
    }

    fn scans(&mut self, scans: &[Scan<D>], segmented: &[Segmented]) -> Result<()> {
        let _clock = profile::enter(Stage::Write);
        // A resumed run's folder has them already (written before its first complete time).
        let resuming = self.pending.is_some();
        let mut series = Vec::new();
        for (t, (scan, d)) in scans.iter().zip(segmented).enumerate() {
            let name = format!("scans/scan_{t:03}.vti");
            let frame = io::world_frame_of(Path::new(&scan.name));
            if !resuming {
                write_scan(&self.out.join(&name), d)?;
                write_scan_nifti(&self.out.join("scans"), t, d, frame)?;
            }
            series.push((scan.time, name));
            self.sizes.push(ScanSize {
                segmented: mask_measure(&d.ventricles),
                truth: scan.truth.as_ref().map(mask_measure),
            });
            self.images.push((d.image.clone(), frame));
        }
        if let Some(p) = &mut self.provenance {
            for scan in scans {
                p.inputs.push(checksum(Path::new(&scan.name))?);
            }
        }
        if let Some(pending) = &self.pending {
            let then = pending.saved.last().map_or(&[][..], |s| &s.inputs[..]);
            let now = self.provenance.as_ref().map_or(&[][..], |p| &p.inputs[..]);
            return resume::same_inputs(&self.out, then, now);
        }
        io::write_pvd(&self.out.join("scans.pvd"), &series)
    }

    fn initial(&mut self, s: &Start<'_, D>) -> Result<()> {
        let _clock = profile::enter(Stage::Write);
        let name = "steps/step_0000.vtu".to_string();
        self.write_mesh(&name, s.mesh, &s.mesh.points, s.time, (s.ids, 0))?;
        self.lists.series.push((s.time, name.clone()));
        self.lists.deformed.push((s.time, name.clone()));
        self.lists.at_times.push((s.time, name));
        let zeros = vec![0.0; s.boundary.points.len()];
        let still = vec![0.0; 3 * s.boundary.points.len()];
        let fields = boundary_fields(&zeros, &zeros, &zeros, still);
        let fields = with_ids(fields, s.ids, s.vertex_of.iter().map(|&v| v as usize), 0);
        self.write_boundary(0, s.time, s.boundary, fields)?;
        self.first = Some(Box::new(s.boundary.clone()));
        self.add_volumes(0, s.time, s.boundary)?;
        let title = format!("initial mesh (t = {})", s.time);
        let path = self.out.join("figures/mesh_000.png");
        let first = self.first_boundary::<D>();
        <Dim<D> as Figures<D>>::mesh(&path, &title, s.mesh, self.scan_view(0), first)
    }

    fn step(&mut self, s: &Step<'_, D>) -> Result<()> {
        let _clock = profile::enter(Stage::Write);
        let g = s.number;
        let raw_name = format!("steps/deformed_{g:04}.vtu");
        let name = format!("steps/step_{g:04}.vtu");
        let tags = (s.ids, s.generation);
        self.write_mesh(&raw_name, s.deformed, s.initial_points, s.time, tags)?;
        self.write_mesh(&name, s.improved, s.initial_points, s.time, tags)?;
        self.lists.deformed.push((s.time, raw_name));
        self.lists.series.push((s.time, name));
        self.write_series()?;
        if self.stop_after == Some(StopAfter::Step(g)) {
            io::interrupt();
        }
        Ok(())
    }

    fn time(&mut self, r: &Reached<'_, D>) -> Result<()> {
        let _clock = profile::enter(Stage::Write);
        let t = r.index;
        // The mesh at a scan time is the last improved step's: list that file, no copy.
        let close = |a: f64| (a - r.time).abs() <= 1e-9 * r.time.abs().max(1.0);
        match self
            .lists
            .series
            .last()
            .filter(|(st, _)| close(*st))
            .cloned()
        {
            Some((_, name)) => self.lists.at_times.push((r.time, name)),
            _ => {
                let name = format!("steps/time_{t:03}.vtu");
                let tags = (r.ids, r.generation);
                self.write_mesh(&name, r.mesh, r.initial_points, r.time, tags)?;
                self.lists.at_times.push((r.time, name));
            }
        }
        let signed = signed_normal_displacement(r.previous, r.boundary)
            .unwrap_or_else(|| vec![0.0; r.boundary.points.len()]);
        let first = self
            .first_boundary::<D>()
            .and_then(|f| signed_normal_displacement(f, r.boundary))
            .unwrap_or_else(|| vec![0.0; r.boundary.points.len()]);
        let since = (r.boundary.points.iter().zip(r.vertex_of))
            .map(|(p, &v)| p - r.initial_points[v as usize]);
        let fields = boundary_fields(r.movement, &signed, &first, xyz(since));
        let on = r.vertex_of.iter().map(|&v| v as usize);
        let fields = with_ids(fields, r.ids, on, r.generation);
        self.write_boundary(t, r.time, r.boundary, fields)?;
        self.add_volumes(t, r.time, r.boundary)?;
        <Dim<D> as Figures<D>>::movement(
            &self
                .out
                .join(format!("figures/movement_{:03}_{t:03}.png", t - 1)),
            &format!("time {} -> {t}", t - 1),
            r.previous,
            r.boundary,
            &signed,
        )?;
        <Dim<D> as Figures<D>>::mesh(
            &self.out.join(format!("figures/mesh_{t:03}.png")),
            &format!("mesh at t = {}, improved", r.time),
            r.mesh,
            self.scan_view(t),
            self.first_boundary::<D>(),
        )
    }

    fn record(&mut self, record: &Record) -> Result<()> {
        let _clock = profile::enter(Stage::Write);
        self.write_record(record)
    }

    fn checkpoint(&mut self, c: &Checkpoint<'_, D>) -> Result<()> {
        let _clock = profile::enter(Stage::Write);
        self.write_checkpoint(c)
    }

    fn resume(&mut self) -> Result<Vec<Restart<D>>> {
        self.take_pending()
    }

    fn finish(&mut self, record: &Record) -> Result<()> {
        let _clock = profile::enter(Stage::Write);
        if record.failure.is_none() {
            histograms(&self.out.join("figures/quality_histograms.png"), record)?;
        }
        // The report of whatever was done, also after a failure.
        self.write_record(record)?;
        let lines: Vec<String> = self.segmentation.iter().map(|l| format!("- {l}")).collect();
        let section = format!("## Segmentation\n\n{}\n", lines.join("\n"));
        profile::append(&self.out.join("report.md"), &section)?;
        if record.failure.is_none() {
            remove_checkpoints(&self.out, record.times.len())?;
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

/// Removes the checkpoints of a run that finished: they serve only to resume an interrupted
/// one, and in 3D they would double the folder's size.
fn remove_checkpoints(out: &Path, times: usize) -> Result<()> {
    for t in 0..times {
        let path = out.join(resume::file_name(t));
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(Error::io(&path, e)),
            _ => {}
        }
    }
    // Left in place if it holds anything else.
    let _ = std::fs::remove_dir(out.join(resume::DIR));
    Ok(())
}

/// The point arrays of a boundary file: the distance each vertex moved since the previous time,
/// its signed normal displacement (outward positive) since the previous and the first time,
/// and its displacement since the first scan (`xyz`, three components; for an inserted vertex
/// from its position interpolated between its parents').
fn boundary_fields(movement: &[f64], signed: &[f64], since_first: &[f64], xyz: Vec<f64>) -> Fields {
    Fields::default()
        .point("movement", movement.to_vec(), 1)
        .point("normal_displacement", signed.to_vec(), 1)
        .point("normal_displacement_since_first", since_first.to_vec(), 1)
        .point("displacement_since_first", xyz, 3)
}

/// `fields` with the persistent `vertex_id` (-1 off the boundary) and `parent_ids` (-1, -1 for
/// a vertex that was not inserted) of the mesh vertices `vertices` (the file's points, in
/// order), and the mesh `generation` as field data.
fn with_ids(
    fields: Fields,
    ids: &VertexIds,
    vertices: impl Iterator<Item = usize>,
    generation: usize,
) -> Fields {
    let (id, parents) = ids.arrays(vertices);
    fields
        .point_i64("vertex_id", id, 1)
        .point_i64("parent_ids", parents, 2)
        .field_int("generation", generation as i64)
}

/// Vectors as three components each (z = 0 in 2D).
fn xyz<const D: usize>(v: impl Iterator<Item = Point<D>>) -> Vec<f64> {
    v.flat_map(|p| (0..3).map(move |c| if c < D { p[c] } else { 0.0 }))
        .collect()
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

/// The masks (8-bit labels) and level sets (float32) of time `t` as NIfTI copies in RAS+, for
/// ITK-SNAP, FSLeyes and 3D Slicer; a 2D scan as a one-slice volume.
fn write_scan_nifti(dir: &Path, t: usize, d: &Segmented, frame: WorldFrame) -> Result<()> {
    let list: [(&str, &Volume, bool); 4] = [
        ("ventricles", &d.ventricles, true),
        ("outer", &d.outer, true),
        ("level_set", &d.phi, false),
        ("domain_level_set", &d.domain, false),
    ];
    for (what, vol, labels) in list {
        let copy = NiftiCopy {
            frame,
            labels,
            one_slice_volume: true,
        };
        io::write_nifti_with(&dir.join(format!("{what}_{t:03}.nii.gz")), vol, &copy)?;
    }
    Ok(())
}

/// The size and CRC-32 of an input file, or of a folder's files in name order.
pub fn checksum(path: &Path) -> Result<InputChecksum> {
    let mut files = if path.is_dir() {
        let rd = std::fs::read_dir(path).map_err(|e| Error::io(path, e))?;
        let mut v: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file())
            .collect();
        v.sort();
        v
    } else {
        vec![path.to_path_buf()]
    };
    files.dedup();
    let mut crc = flate2::Crc::new();
    let mut bytes = 0u64;
    for f in &files {
        let data = std::fs::read(f).map_err(|e| Error::io(f, e))?;
        bytes += data.len() as u64;
        crc.update(&data);
    }
    Ok(InputChecksum {
        file: path.display().to_string(),
        bytes,
        crc32: format!("{:08x}", crc.sum()),
    })
}

/// Point and cell arrays of one step: displacement from the initial mesh, quality, and the
/// inverted flag as an integer (0 or 1).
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
        .cell_int(
            "inverted",
            q.iter().map(|c| i32::from(c.inverted)).collect(),
            1,
        )
        .at_time(time)
}

/// The quality histograms: the initial mesh, then at every later time FEMWARP's last step
/// and the improved mesh on one axis.
fn histograms(path: &Path, rec: &Record) -> Result<()> {
    use crate::report::HistogramPanel as Panel;
    let initial = rec.initial.as_ref().map(|q| {
        let p: Panel = ("initial mesh".into(), vec![("initial".into(), q.histogram)]);
        p
    });
    let panels: Vec<Panel> = initial
        .into_iter()
        .chain(rec.times.iter().skip(1).map(|r| {
            let mut v = Vec::new();
            if let Some(dq) = &r.deformed {
                v.push(("FEMWARP, last step".to_string(), dq.histogram));
            }
            v.push(("improved".to_string(), r.quality.histogram));
            (format!("t = {}", r.time), v)
        }))
        .collect();
    crate::report::quality_histograms(path, &panels)
}

/// The figures and measures that differ by dimension.
pub trait Figures<const D: usize> {
    /// A picture of the mesh coloured by quality, over the scan when given (2D: the mesh; 3D:
    /// three orthogonal cuts through a ventricle over the scan's slices). The 3D planes are
    /// placed by the first time's boundary `first` when given, so that they stay put and the
    /// times compare.
    fn mesh(
        path: &Path,
        title: &str,
        mesh: &Mesh<D>,
        scan: Option<ScanView<'_>>,
        first: Option<&Surface<D>>,
    ) -> Result<()>;
    /// The boundary movement from one time to the next (in 3D projected on the x-y plane),
    /// with the signed normal displacement of each vertex.
    fn movement(
        path: &Path,
        title: &str,
        from: &Surface<D>,
        to: &Surface<D>,
        signed: &[f64],
    ) -> Result<()>;
    /// The tracked boundary over the scan (in 3D cut by the same three planes as the mesh).
    fn overlay(
        path: &Path,
        title: &str,
        scan: ScanView<'_>,
        boundary: &Surface<D>,
        first: Option<&Surface<D>>,
    ) -> Result<()>;
    /// Evans' index and the frontal-occipital horn ratio of an axial slice (2D only).
    fn horn_ratios(_boundary: &Surface<D>) -> (Option<f64>, Option<f64>) {
        (None, None)
    }
}

/// Each cell's inverse mean ratio for the figures, an inverted cell as infinity (the worst
/// colour).
fn figure_qualities<const D: usize>(mesh: &Mesh<D>) -> Vec<f64>
where
    Dim<D>: Dimension<D>,
{
    cell_qualities(mesh)
        .iter()
        .map(|c| if c.inverted { f64::INFINITY } else { c.q })
        .collect()
}

impl Figures<2> for Dim<2> {
    fn mesh(
        path: &Path,
        title: &str,
        mesh: &Mesh<2>,
        scan: Option<ScanView<'_>>,
        _: Option<&Surface<2>>,
    ) -> Result<()> {
        let frame = scan.map(|s| s.frame).unwrap_or_default();
        crate::report::mesh_figure(path, title, mesh, &figure_qualities(mesh), frame)
    }

    fn movement(
        path: &Path,
        title: &str,
        from: &Surface<2>,
        to: &Surface<2>,
        signed: &[f64],
    ) -> Result<()> {
        crate::report::boundary_movement(path, title, &from.points, &to.points, signed)
    }

    fn overlay(
        path: &Path,
        title: &str,
        scan: ScanView<'_>,
        boundary: &Surface<2>,
        _: Option<&Surface<2>>,
    ) -> Result<()> {
        crate::report::boundary_over_scan(path, title, scan, boundary)
    }

    fn horn_ratios(boundary: &Surface<2>) -> (Option<f64>, Option<f64>) {
        match super::measures::horn_ratios(boundary) {
            Some((e, f)) => (Some(e), Some(f)),
            None => (None, None),
        }
    }
}

impl Figures<3> for Dim<3> {
    fn mesh(
        path: &Path,
        title: &str,
        mesh: &Mesh<3>,
        scan: Option<ScanView<'_>>,
        first: Option<&Surface<3>>,
    ) -> Result<()> {
        let q = figure_qualities(mesh);
        crate::report::mesh_cuts_figure(path, title, mesh, &q, scan, first)
    }

    fn overlay(
        path: &Path,
        title: &str,
        scan: ScanView<'_>,
        boundary: &Surface<3>,
        first: Option<&Surface<3>>,
    ) -> Result<()> {
        crate::report::boundary_cuts_figure(path, title, scan, boundary, first)
    }

    fn movement(
        path: &Path,
        title: &str,
        from: &Surface<3>,
        to: &Surface<3>,
        signed: &[f64],
    ) -> Result<()> {
        let title = format!("{title} (x-y projection)");
        let (a, b) = (from.project_xy(), to.project_xy());
        crate::report::boundary_movement(path, &title, &a.points, &b.points, signed)
    }
}

/// The run's log: `log.txt` in the output folder, and the progress line unless quiet. A
/// resumed run's log is muted until the run reaches where the interrupted one stopped (its
/// lines up to there are in the file already).
struct Log {
    file: Option<std::fs::File>,
    bar: ProgressBar,
    quiet: bool,
    muted: bool,
}

impl Log {
    fn new(out: &Path, quiet: bool) -> Result<Self> {
        let path = out.join("log.txt");
        let file = std::fs::File::create(&path).map_err(|e| Error::io(&path, e))?;
        Ok(Log {
            file: Some(file),
            bar: Self::bar(quiet),
            quiet,
            muted: false,
        })
    }

    /// The log of a resumed run, muted until [`Log::reopen`].
    fn replaying(quiet: bool) -> Self {
        Log {
            file: None,
            bar: Self::bar(quiet),
            quiet,
            muted: true,
        }
    }

    /// Cuts the log file `path` to its first `bytes` and appends to it from now on.
    fn reopen(&mut self, path: &Path, bytes: u64) -> Result<()> {
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        file.set_len(bytes).map_err(|e| Error::io(path, e))?;
        self.file = Some(file);
        self.muted = false;
        Ok(())
    }

    /// The length of the log file so far.
    fn bytes(&self) -> u64 {
        let meta = self.file.as_ref().and_then(|f| f.metadata().ok());
        meta.map_or(0, |m| m.len())
    }

    /// A message for the user that is not part of the log file.
    fn notice(&self, msg: &str) {
        if self.quiet {
            return;
        }
        if self.bar.is_hidden() {
            eprintln!("{msg}");
        } else {
            self.bar.println(msg);
        }
    }

    fn bar(quiet: bool) -> ProgressBar {
        if quiet {
            ProgressBar::hidden()
        } else {
            let b = ProgressBar::new_spinner();
            b.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            b
        }
    }

    /// A decision or result: to the log file and above the progress line.
    fn line(&mut self, msg: &str) {
        if self.muted {
            return;
        }
        if let Some(f) = &mut self.file {
            // The log is a record for the user; a failed write must not stop the run.
            let _ = writeln!(f, "{msg}");
        }
        // Not a terminal (a pipe or a log file): plain lines.
        self.notice(msg);
    }
}

impl Drop for Log {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
