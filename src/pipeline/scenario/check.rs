//! Scenario values checked by range before anything is read or allocated, each refusal naming
//! the field and the line it is on. Counts and sizes that a run allocates from (vertices,
//! steps, filter sizes) are bounded here by fixed limits, and by the image in
//! [`prepare`](crate::pipeline::prepare) once its size is known.

use std::collections::BTreeMap;
use std::fmt::Display;

use serde::Deserialize;
use toml::Spanned;

use super::Scenario;
use crate::pipeline::TrackError;

/// Largest absolute scan time: far beyond any unit's use, and small enough that differences
/// and interpolated times stay finite.
pub const MAX_TIME: f64 = 1e12;
/// Largest filter size (and never larger than the image).
pub const MAX_FILTER: usize = 4096;
/// Largest count of kept components, vertices per loop, iterations without progress.
pub const MAX_COUNT: usize = 100_000;
/// Largest number of intermediate targets per time.
pub const MAX_STEPS: usize = 10_000;
/// Largest number of halvings of one step: `(1/2)^52` is the last fraction a double tells
/// from 0 relative to 1.
pub const MAX_HALVINGS: u32 = 52;
/// Largest minimum angle (degrees) for which Delaunay refinement terminates (spade's
/// refinement guarantees termination up to 30 degrees, not above).
pub const MAX_MIN_ANGLE: f64 = 30.0;

type Keys = BTreeMap<String, Spanned<toml::Value>>;

/// Where the checked fields are in the file (a second, lenient parse of the same text).
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Spans {
    output: Option<Spanned<toml::Value>>,
    scans: Vec<Keys>,
    boundary: Keys,
    mesh: Keys,
    warp: Keys,
    improve: Keys,
}

/// The line of each field given in the file, by its name (`mesh.size`, `scans[1].time`).
#[derive(Debug, Clone, Default)]
pub(crate) struct Lines(BTreeMap<String, usize>);

impl Lines {
    /// The lines of the fields of `text` (empty if it does not parse).
    pub(crate) fn of(text: &str) -> Lines {
        let Ok(spans) = toml::from_str::<Spans>(text) else {
            return Lines::default();
        };
        let line = |s: &Spanned<toml::Value>| text[..s.span().start].matches('\n').count() + 1;
        let mut m = BTreeMap::new();
        if let Some(o) = &spans.output {
            m.insert("output".to_string(), line(o));
        }
        for (i, keys) in spans.scans.iter().enumerate() {
            for (k, v) in keys {
                m.insert(format!("scans[{i}].{k}"), line(v));
            }
        }
        let sections = [
            ("boundary", &spans.boundary),
            ("mesh", &spans.mesh),
            ("warp", &spans.warp),
            ("improve", &spans.improve),
        ];
        for (section, keys) in sections {
            for (k, v) in keys {
                m.insert(format!("{section}.{k}"), line(v));
            }
        }
        Lines(m)
    }

    /// The line of `field`, when the file gives it.
    pub(crate) fn get(&self, field: &str) -> Option<usize> {
        self.0.get(field).copied()
    }

    /// The refusal of `field`'s value `found`, which breaks `rule`.
    pub(crate) fn refuse(
        &self,
        field: &str,
        rule: impl Into<String>,
        found: impl Display,
    ) -> TrackError {
        TrackError::ScenarioValue {
            field: field.to_string(),
            line: self.get(field),
            rule: rule.into(),
            found: found.to_string(),
        }
    }
}

/// Collects the first broken rule.
struct Rules<'a> {
    lines: &'a Lines,
    broken: Option<TrackError>,
}

impl Rules<'_> {
    fn rule(&mut self, ok: bool, field: &str, rule: &str, found: impl Display) {
        if !ok && self.broken.is_none() {
            self.broken = Some(self.lines.refuse(field, rule, found));
        }
    }
}

fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// Every range rule of a scenario's values.
pub(super) fn check(s: &Scenario, lines: &Lines) -> Result<(), TrackError> {
    let mut r = Rules {
        lines,
        broken: None,
    };
    check_scans(s, &mut r);
    check_sections(s, &mut r);
    check_leak(s, &mut r);
    r.broken.map_or(Ok(()), Err)
}

fn check_scans(s: &Scenario, r: &mut Rules) {
    for (i, sc) in s.scans.iter().enumerate() {
        let f = |k: &str| format!("scans[{i}].{k}");
        let time_ok = sc.time.is_finite() && sc.time.abs() <= MAX_TIME;
        r.rule(
            time_ok,
            &f("time"),
            "a finite number within +-1e12",
            sc.time,
        );
        if let Some(prev) = i.checked_sub(1).map(|p| s.scans[p].time) {
            let rule =
                format!("greater than the previous scan's time {prev}: scan times must increase");
            r.rule(sc.time > prev || !time_ok, &f("time"), &rule, sc.time);
        }
        if let Some(k) = sc.filter {
            let rule = "a filter size from 1 to 4096, not larger than the image";
            r.rule((1..=MAX_FILTER).contains(&k), &f("filter"), rule, k);
        }
        r.rule(
            (1..=MAX_COUNT).contains(&sc.keep),
            &f("keep"),
            "from 1 to 100000",
            sc.keep,
        );
        if let Some(v) = &sc.spacing {
            let ok = (2..=3).contains(&v.len()) && v.iter().all(|&x| positive(x) && x <= 1e6);
            let rule = "2 or 3 positive, finite voxel sizes (at most 1e6)";
            r.rule(ok, &f("spacing"), rule, format!("{v:?}"));
        }
        for seed in &sc.seeds {
            let rule = "voxel indices [i, j] or [i, j, k]";
            r.rule(
                (2..=3).contains(&seed.len()),
                &f("seeds"),
                rule,
                format!("{seed:?}"),
            );
        }
        for (k, t) in [
            ("threshold", sc.threshold),
            ("brain_threshold", sc.brain_threshold),
        ] {
            if let Some(t) = t {
                r.rule(t.is_finite(), &f(k), "a finite number", t);
            }
        }
    }
}

fn check_sections(s: &Scenario, r: &mut Rules) {
    let (b, m, w, q) = (&s.boundary, &s.mesh, &s.warp, &s.improve);
    let count = |n: usize, lo: usize, hi: usize| (lo..=hi).contains(&n);
    if let Some(h) = b.spacing {
        r.rule(positive(h), "boundary.spacing", "positive and finite", h);
    }
    let [lo, hi] = b.spacing_bounds;
    let ok = positive(lo) && hi.is_finite() && 2.0 * lo <= hi;
    let rule = "[low, high] with 0 < low and 2 low <= high";
    r.rule(ok, "boundary.spacing_bounds", rule, format!("[{lo}, {hi}]"));
    let p = b.patience;
    r.rule(
        count(p, 1, MAX_COUNT),
        "boundary.patience",
        "from 1 to 100000",
        p,
    );
    let t = b.tolerance;
    r.rule(
        positive(t),
        "boundary.tolerance",
        "positive and finite (voxels)",
        t,
    );
    let ratio = b.max_spacing_ratio;
    let ok = ratio.is_finite() && ratio >= 1.0;
    r.rule(
        ok,
        "boundary.max_spacing_ratio",
        "finite and at least 1",
        ratio,
    );
    let bm = b.box_margin;
    r.rule(
        bm <= MAX_COUNT,
        "boundary.box_margin",
        "at most 100000 voxels",
        bm,
    );
    let a = m.min_angle;
    let angle = "in (0, 30] degrees, where Delaunay refinement terminates";
    r.rule(a > 0.0 && a <= MAX_MIN_ANGLE, "mesh.min_angle", angle, a);
    if let Some(h) = m.size {
        r.rule(positive(h), "mesh.size", "positive and finite", h);
    }
    if let Some(g) = m.grade {
        r.rule(
            g.is_finite() && g >= 0.0,
            "mesh.grade",
            "finite and at least 0",
            g,
        );
    }
    r.rule(
        count(w.steps, 1, MAX_STEPS),
        "warp.steps",
        "from 1 to 10000",
        w.steps,
    );
    let ms = w.max_steps;
    r.rule(
        count(ms, 1, MAX_COUNT),
        "warp.max_steps",
        "from 1 to 100000",
        ms,
    );
    let mh = w.max_halvings;
    r.rule(mh <= MAX_HALVINGS, "warp.max_halvings", "at most 52", mh);
    let rtol = w.solver.rtol;
    let ok = positive(rtol) && rtol < 1.0;
    r.rule(ok, "warp.solver.rtol", "in (0, 1)", rtol);
    r.rule(positive(q.tol), "improve.tol", "positive and finite", q.tol);
    let ps = q.ps_threshold;
    r.rule(
        ps.is_finite(),
        "improve.ps_threshold",
        "a finite number",
        ps,
    );
}

/// The `[leak]` section: a positive fraction, a neck from 1 to 100 voxels, an erosion of at
/// most 100 voxels.
fn check_leak(s: &Scenario, r: &mut Rules) {
    let l = &s.leak;
    r.rule(
        positive(l.fraction),
        "leak.fraction",
        "positive and finite",
        l.fraction,
    );
    let ok = l.neck.is_finite() && (1.0..=100.0).contains(&l.neck);
    r.rule(ok, "leak.neck", "from 1 to 100 voxels", l.neck);
    let e = l.brain_erosion;
    r.rule(e <= 100, "leak.brain_erosion", "at most 100 voxels", e);
}
