//! Resuming an interrupted run (`ventrack run --resume`). After every complete time the output
//! folder writes a checkpoint, `resume/time_T.toml`: the mesh, its first-scan positions, the
//! tracked boundary, the generation and the persistent vertex ids with their parents (exactly, as little-endian bytes in base64), the record
//! so far, the folder's file lists and volume rows, the length of `log.txt`, and the run's
//! version, resolved settings and input checksums.
//!
//! A time is complete when its checkpoint was renamed into place and then listed in the
//! folder's manifest: every file the run wrote up to that time is listed before it (the
//! manifest keeps the order of first writes). To resume, the folder's last listed checkpoint
//! is read, the settings and inputs are compared with the new invocation's, and the folder is
//! cut back to the manifest up to that line (the files of the interrupted time removed, the
//! log cut to its length then), so that the resumed run writes the same files as an
//! uninterrupted one. A run that finishes removes its checkpoints.

use std::path::Path;

use base64::Engine as _;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::sink::{Checkpoint, Restart};
use crate::adapt::boundary::{VertexIds, NO_ID};
use crate::geometry::{Mesh, Point, Surface};
use crate::io::record::{InputChecksum, Provenance, Record, VolumeRow};
use crate::{Error, Result};

/// The folder of the checkpoints inside a run's folder.
pub const DIR: &str = "resume";

/// The version of the checkpoint format.
const FORMAT: u32 = 2;

/// Test-only: where a run stops as if interrupted (SIGINT), so that an interruption and its
/// resume are testable without timing (`ventrack run --stop-after step:N|time:N`, a hidden
/// flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopAfter {
    /// Right after the files of this accepted step (1, 2, ...) are written.
    Step(usize),
    /// Right after this time (0 is the first scan) is complete.
    Time(usize),
}

impl std::str::FromStr for StopAfter {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("expected step:N or time:N, found '{s}'");
        let (kind, n) = s.split_once(':').ok_or_else(bad)?;
        let n: usize = n.parse().map_err(|_| bad())?;
        match kind {
            "step" => Ok(StopAfter::Step(n)),
            "time" => Ok(StopAfter::Time(n)),
            _ => Err(bad()),
        }
    }
}

/// The output folder's file lists, (time, file) pairs as its `.pvd` files show them.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Lists {
    /// `series.pvd`: the improved steps.
    pub series: Vec<(f64, String)>,
    /// `deformed.pvd`: the steps straight out of FEMWARP.
    pub deformed: Vec<(f64, String)>,
    /// `times.pvd`: the mesh at every scan time.
    pub at_times: Vec<(f64, String)>,
    /// `boundary.pvd`: the tracked boundary at every scan time.
    pub boundaries: Vec<(f64, String)>,
}

/// What the output folder adds to a [`Checkpoint`] in its file.
pub struct FolderState<'a> {
    /// The run's provenance (version, settings and inputs), if any.
    pub provenance: Option<&'a Provenance>,
    /// The file lists.
    pub lists: &'a Lists,
    /// The volume rows so far.
    pub volumes: &'a [VolumeRow],
    /// The length of `log.txt`.
    pub log_bytes: u64,
    /// The manifest's lines before the checkpoint file.
    pub manifest_lines: usize,
}

/// One checkpoint file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Saved {
    format: u32,
    /// The program and its version.
    pub version: String,
    /// The time (0 is the first scan).
    pub index: usize,
    dim: usize,
    /// The resolved settings without `output` (the folder itself), as JSON.
    pub settings: String,
    /// The scenario file and the scans, with their checksums.
    pub inputs: Vec<InputChecksum>,
    /// The length of `log.txt` at this time.
    pub log_bytes: u64,
    /// The manifest's lines before this file's own.
    pub manifest_lines: usize,
    generation: usize,
    steps: usize,
    /// The next free vertex id.
    next_id: u64,
    /// The generation's first boundary edge range.
    edge_range: [f64; 2],
    /// The file lists.
    pub lists: Lists,
    /// The volume rows so far.
    pub volumes: Vec<VolumeRow>,
    arrays: Arrays,
    /// The record so far.
    pub record: Record,
}

/// The mesh state, as base64 of little-endian bytes (f64 points, u32 indices, i32 regions, u64
/// vertex ids, and the inserted vertices' parents as u64 triples: id, parent, parent).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Arrays {
    points: String,
    cells: String,
    regions: String,
    boundary_id: String,
    initial_points: String,
    boundary_points: String,
    facets: String,
    vertex_of: String,
    vertex_id: String,
    parents: String,
}

/// The name of the checkpoint of time `t`, relative to the run's folder.
pub fn file_name(t: usize) -> String {
    format!("{DIR}/time_{t:03}.toml")
}

/// The time of a checkpoint's name relative to the folder, if it is one.
fn index_of(name: &str) -> Option<usize> {
    let t = name.strip_prefix(DIR)?.strip_prefix("/time_")?;
    t.strip_suffix(".toml")?.parse().ok()
}

/// The resolved settings of `p` without `output` (the folder a resume names), as JSON.
pub fn settings_key(p: &Provenance) -> Result<String> {
    let mut s = p.settings.clone();
    if let Value::Object(m) = &mut s {
        m.remove("output");
    }
    serde_json::to_string(&s).map_err(|e| Error::Failed(format!("the resolved settings: {e}")))
}

impl Saved {
    /// The checkpoint file of `c` with the folder's own state.
    pub fn of<const D: usize>(c: &Checkpoint<'_, D>, f: &FolderState<'_>) -> Result<Self> {
        let (version, settings, inputs) = match f.provenance {
            Some(p) => (p.version.clone(), settings_key(p)?, p.inputs.clone()),
            None => (String::new(), String::new(), Vec::new()),
        };
        let m = c.mesh;
        Ok(Saved {
            format: FORMAT,
            version,
            index: c.index,
            dim: D,
            settings,
            inputs,
            log_bytes: f.log_bytes,
            manifest_lines: f.manifest_lines,
            generation: c.generation,
            steps: c.steps,
            next_id: c.ids.next,
            edge_range: c.edge_range,
            lists: f.lists.clone(),
            volumes: f.volumes.to_vec(),
            arrays: Arrays {
                points: points_b64(&m.points),
                cells: b64(m.cells.iter().flat_map(|v| v.to_le_bytes())),
                regions: b64(m.regions.iter().flat_map(|v| v.to_le_bytes())),
                boundary_id: b64(m.boundary_id.iter().flat_map(|v| v.to_le_bytes())),
                initial_points: points_b64(c.initial_points),
                boundary_points: points_b64(&c.boundary.points),
                facets: b64(c.boundary.facets.iter().flat_map(|v| v.to_le_bytes())),
                vertex_of: b64(c.vertex_of.iter().flat_map(|v| v.to_le_bytes())),
                vertex_id: b64(c.ids.id.iter().flat_map(|v| v.to_le_bytes())),
                parents: b64((c.ids.parents.iter())
                    .flat_map(|(id, [a, b])| [*id, *a, *b])
                    .flat_map(u64::to_le_bytes)),
            },
            record: c.record.clone(),
        })
    }

    /// Reads and checks the checkpoint `file`.
    pub fn read(file: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(file).map_err(|e| Error::io(file, e))?;
        let saved: Saved = toml::from_str(&text)
            .map_err(|e| bad(file, &format!("not a checkpoint: {}", e.message())))?;
        if saved.format != FORMAT {
            let msg = format!("checkpoint format {}, expected {FORMAT}", saved.format);
            return Err(bad(file, &msg));
        }
        if saved.record.times.len() != saved.index + 1 {
            let msg = format!(
                "record: {} times for the checkpoint of time {}",
                saved.record.times.len(),
                saved.index
            );
            return Err(bad(file, &msg));
        }
        Ok(saved)
    }

    /// The state to resume from, its arrays checked against each other (`file` names it in a
    /// message).
    pub fn restart<const D: usize>(&self, file: &Path) -> Result<Restart<D>> {
        if self.dim != D {
            let msg = format!("a {}D run's checkpoint, this run is {D}D", self.dim);
            return Err(bad(file, &msg));
        }
        let a = &self.arrays;
        let points = points_of::<D>(file, "points", &a.points)?;
        let n = points.len() as u64;
        let cells = u32s(file, "cells", &a.cells, D + 1, n)?;
        let n_cells = cells.len() / (D + 1);
        let regions = i32s(file, "regions", &a.regions)?;
        let boundary_id = u32s(file, "boundary_id", &a.boundary_id, 1, u64::MAX)?;
        let initial_points = points_of::<D>(file, "initial_points", &a.initial_points)?;
        let boundary = points_of::<D>(file, "boundary_points", &a.boundary_points)?;
        let facets = u32s(file, "facets", &a.facets, D, boundary.len() as u64)?;
        let vertex_of = u32s(file, "vertex_of", &a.vertex_of, 1, n)?;
        let ids = self.vertex_ids(file)?;
        let lengths = [
            ("vertex_id", ids.id.len(), points.len()),
            ("regions", regions.len(), n_cells),
            ("boundary_id", boundary_id.len(), points.len()),
            ("initial_points", initial_points.len(), points.len()),
            ("vertex_of", vertex_of.len(), boundary.len()),
        ];
        if let Some((what, found, want)) = lengths.into_iter().find(|(_, f, w)| f != w) {
            return Err(bad(
                file,
                &format!("{what}: {found} values, expected {want}"),
            ));
        }
        Ok(Restart {
            index: self.index,
            mesh: Mesh {
                points,
                cells,
                regions,
                boundary_id,
            },
            initial_points,
            boundary: Surface {
                points: boundary,
                facets,
            },
            vertex_of,
            generation: self.generation,
            steps: self.steps,
            ids,
            edge_range: self.edge_range,
            record: self.record.clone(),
        })
    }

    /// The persistent vertex ids and parents, every id below the next free one.
    fn vertex_ids(&self, file: &Path) -> Result<VertexIds> {
        let a = &self.arrays;
        let id = u64s(file, "vertex_id", &a.vertex_id, 1)?;
        let triples = u64s(file, "parents", &a.parents, 3)?;
        let next = self.next_id;
        let above = |i: &u64| *i != NO_ID && *i >= next;
        if let Some(i) = id.iter().chain(&triples).find(|i| above(i)) {
            let msg = format!("a vertex id {i} at or above the next free id {next}");
            return Err(bad(file, &msg));
        }
        let parents = (triples.chunks_exact(3))
            .map(|t| (t[0], [t[1], t[2]]))
            .collect();
        Ok(VertexIds { id, parents, next })
    }
}

/// The checkpoints of the complete times of the run folder `out`, every time from the first,
/// and how many manifest lines to keep (up to the last checkpoint's own). Refused (bad input)
/// when there is no folder, no manifest or no complete time.
pub fn load(out: &Path) -> Result<(Vec<Saved>, usize)> {
    let shown = out.display();
    if !out.is_dir() {
        return Err(Error::BadInput(format!(
            "{shown}: nothing to resume: no such folder (run without --resume)"
        )));
    }
    let lines = crate::io::manifest_lines(out)?.ok_or_else(|| {
        Error::BadInput(format!(
            "{shown}: nothing to resume: not the folder of a ventrack run (no {})",
            crate::io::MANIFEST
        ))
    })?;
    let Some((line, last)) = lines
        .iter()
        .enumerate()
        .rev()
        .find_map(|(i, l)| index_of(l).map(|t| (i, t)))
    else {
        return Err(Error::BadInput(format!(
            "{shown}: nothing to resume: the run completed no time (no {DIR}/time_*.toml in \
             its manifest); run it again with --force"
        )));
    };
    if !out.join(file_name(last)).exists() {
        return Err(Error::BadInput(format!(
            "{shown}: nothing to resume: the run finished (a finished run keeps no checkpoint); \
             run it again with --force"
        )));
    }
    let mut saved = Vec::with_capacity(last + 1);
    for t in 0..=last {
        let name = file_name(t);
        let file = out.join(&name);
        if !lines[..=line].contains(&name) {
            return Err(bad(&file, "not listed in the folder's manifest"));
        }
        let s = Saved::read(&file)?;
        if s.index != t {
            return Err(bad(&file, &format!("the checkpoint of time {}", s.index)));
        }
        saved.push(s);
    }
    if saved[last].manifest_lines != line {
        let msg = format!(
            "written after {} manifest lines, listed at line {}",
            saved[last].manifest_lines,
            line + 1
        );
        return Err(bad(&out.join(file_name(last)), &msg));
    }
    Ok((saved, line + 1))
}

/// Refuses to resume into `out` (its last checkpoint `last`) a run of another program
/// version or other resolved settings than `p`'s. The scans' checksums are compared when
/// they are read ([`same_inputs`]); the scenario file's own is not, its settings are.
pub fn same_run(out: &Path, last: &Saved, p: Option<&Provenance>) -> Result<()> {
    let Some(p) = p else {
        return Err(Error::BadInput(format!(
            "{}: cannot resume without this run's settings to compare with the folder's",
            out.display()
        )));
    };
    let retry = "resume with the scenario and settings that wrote it, or run again with --force";
    if last.settings.is_empty() {
        return Err(Error::BadInput(format!(
            "{}: the folder recorded no settings to compare with; {retry}",
            out.display()
        )));
    }
    if p.version != last.version {
        return Err(Error::BadInput(format!(
            "{}: written by {}, this is {}; {retry}",
            out.display(),
            last.version,
            p.version
        )));
    }
    let now = settings_key(p)?;
    if now == last.settings {
        return Ok(());
    }
    let was: Value = serde_json::from_str(&last.settings).unwrap_or(Value::Null);
    let is: Value = serde_json::from_str(&now).unwrap_or(Value::Null);
    let (field, a, b) = first_difference(&was, &is, "")
        .unwrap_or_else(|| ("settings".into(), "other".into(), "these".into()));
    Err(Error::BadInput(format!(
        "{}: written by another scenario or other settings: {field} was {a}, now {b}; {retry}",
        out.display()
    )))
}

/// Refuses to resume when a scan the folder recorded (by the name it was read from) has other
/// bytes now: checked when the folder is opened, before any scan is segmented, so that a changed
/// scan is said at once and not after minutes of work.
pub fn scans_unchanged(out: &Path, then: &[InputChecksum]) -> Result<()> {
    let now = then
        .iter()
        .map(|c| super::checksum(Path::new(&c.file)))
        .collect::<Result<Vec<_>>>()?;
    same_inputs(out, then, &now)
}

/// Refuses to resume when a scan's size or checksum differs from the one the folder recorded
/// (`now` and `then`: the scenario file, then the scans).
pub fn same_inputs(out: &Path, then: &[InputChecksum], now: &[InputChecksum]) -> Result<()> {
    let key = |c: &InputChecksum| (c.bytes, c.crc32.clone());
    if then.len() != now.len() {
        return Err(Error::BadInput(format!(
            "{}: written from {} inputs, this run has {}; run it again with --force",
            out.display(),
            then.len(),
            now.len()
        )));
    }
    let changed = then.iter().zip(now).skip(1).find(|(a, b)| key(a) != key(b));
    match changed {
        None => Ok(()),
        Some((a, b)) => Err(Error::BadInput(format!(
            "{}: the input {} changed since the folder was written ({} bytes, CRC-32 {}; now \
             {} bytes, CRC-32 {}); run it again with --force",
            out.display(),
            b.file,
            a.bytes,
            a.crc32,
            b.bytes,
            b.crc32
        ))),
    }
}

/// The first field where two settings differ, with both values (shortened).
fn first_difference(a: &Value, b: &Value, at: &str) -> Option<(String, String, String)> {
    let join = |k: &str| {
        if at.is_empty() {
            k.to_string()
        } else {
            format!("{at}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(p), Some(q)) => first_difference(p, q, &join(k)),
                (p, q) => Some((join(k), shown(p), shown(q))),
            })
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => (x.iter().zip(y))
            .enumerate()
            .find_map(|(i, (p, q))| first_difference(p, q, &format!("{at}[{i}]"))),
        _ if a == b => None,
        _ => Some((at.to_string(), shown(Some(a)), shown(Some(b)))),
    }
}

/// A settings value for a message: at most 60 characters.
fn shown(v: Option<&Value>) -> String {
    let s = v.map_or("(absent)".to_string(), Value::to_string);
    match s.char_indices().nth(60) {
        Some((i, _)) => format!("{}...", &s[..i]),
        None => s,
    }
}

fn bad(file: &Path, msg: &str) -> Error {
    Error::BadInput(format!("{}: {msg}", file.display()))
}

fn b64(bytes: impl Iterator<Item = u8>) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes.collect::<Vec<u8>>())
}

fn points_b64<const D: usize>(points: &[Point<D>]) -> String {
    b64(points
        .iter()
        .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()).collect::<Vec<u8>>()))
}

/// The bytes of field `what`, in whole values of `width` bytes.
fn bytes_of(file: &Path, what: &str, s: &str, width: usize) -> Result<Vec<u8>> {
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(s)
        .map_err(|e| bad(file, &format!("arrays.{what}: not base64 ({e})")))?;
    if bytes.len() % width != 0 {
        let msg = format!("arrays.{what}: {} bytes, not whole values", bytes.len());
        return Err(bad(file, &msg));
    }
    Ok(bytes)
}

fn points_of<const D: usize>(file: &Path, what: &str, s: &str) -> Result<Vec<Point<D>>> {
    let bytes = bytes_of(file, what, s, 8 * D)?;
    Ok(bytes
        .chunks_exact(8 * D)
        .map(|p| {
            Point::<D>::from_fn(|i, _| {
                let mut b = [0u8; 8];
                b.copy_from_slice(&p[8 * i..8 * i + 8]);
                f64::from_le_bytes(b)
            })
        })
        .collect())
}

/// Indices of field `what` in groups of `group`, each below `bound`.
fn u32s(file: &Path, what: &str, s: &str, group: usize, bound: u64) -> Result<Vec<u32>> {
    let bytes = bytes_of(file, what, s, 4 * group)?;
    let v: Vec<u32> = bytes
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    match v.iter().position(|&i| u64::from(i) >= bound) {
        None => Ok(v),
        Some(at) => {
            let msg = format!(
                "arrays.{what}[{at}] = {} is out of range (< {bound})",
                v[at]
            );
            Err(bad(file, &msg))
        }
    }
}

/// 64-bit values of field `what` in groups of `group`.
fn u64s(file: &Path, what: &str, s: &str, group: usize) -> Result<Vec<u64>> {
    let bytes = bytes_of(file, what, s, 8 * group)?;
    Ok(bytes
        .chunks_exact(8)
        .map(|b| {
            let mut w = [0u8; 8];
            w.copy_from_slice(b);
            u64::from_le_bytes(w)
        })
        .collect())
}

fn i32s(file: &Path, what: &str, s: &str) -> Result<Vec<i32>> {
    let bytes = bytes_of(file, what, s, 4)?;
    Ok(bytes
        .chunks_exact(4)
        .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_points_parse_and_checkpoint_names_round_trip() {
        assert_eq!("step:3".parse(), Ok(StopAfter::Step(3)));
        assert_eq!("time:0".parse(), Ok(StopAfter::Time(0)));
        assert!("steps:3".parse::<StopAfter>().is_err());
        assert!("time:x".parse::<StopAfter>().is_err());
        assert_eq!(index_of(&file_name(12)), Some(12));
        assert_eq!(index_of("resume/other.toml"), None);
        assert_eq!(index_of("steps/time_001.toml"), None);
    }

    #[test]
    fn the_first_differing_setting_is_named() {
        let a = serde_json::json!({"mesh": {"size": 3.0}, "scans": [{"time": 0}, {"time": 3}]});
        let b = serde_json::json!({"mesh": {"size": 3.0}, "scans": [{"time": 0}, {"time": 4}]});
        let d = first_difference(&a, &b, "").unwrap();
        assert_eq!(d, ("scans[1].time".into(), "3".into(), "4".into()));
        assert_eq!(first_difference(&a, &a, ""), None);
    }
}
