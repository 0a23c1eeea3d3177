//! The time a run spends in each stage (read, register, filter, segment, level set, mesh,
//! correspondence, warp, improve, write), for `report.md` and the benchmarks.
//!
//! The stages run on one thread and hand over to each other at a few places, some deep inside
//! closures (the improvement runs inside the step control), so the clock is per thread rather
//! than threaded through every call: [`switch`] starts a stage (ending the one running),
//! [`enter`] starts one until its guard drops (the write inside a warp, say) and then goes back
//! to the stage it interrupted. Nothing is timed until [`start`]; [`take`] ends the run's
//! profile. Times are wall-clock seconds, so they are never part of what the reproducibility
//! tests compare (`report.md` keeps them in its last section, [`SECTION`]).

use std::cell::RefCell;
use std::time::Instant;

/// The heading of `report.md`'s last section, the time per stage: a run's only content that
/// differs between two runs of the same inputs (the reproducibility test cuts it off).
pub const SECTION: &str = "## Time per stage";

/// A stage of a run, in pipeline order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Reading and checking the scans.
    Read,
    /// Rigid registration to the first scan.
    Register,
    /// The mean filter.
    Filter,
    /// Threshold, leak test, seeds and components.
    Segment,
    /// Signed distances and the constant-speed evolution.
    LevelSet,
    /// Initial meshes and remeshes.
    Mesh,
    /// Carrying the boundary vertices to the next time.
    Correspondence,
    /// FEMWARP with its step control and the boundary adaptation.
    Warp,
    /// Mesh quality improvement.
    Improve,
    /// Writing the output files and figures.
    Write,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 10] = [
        Stage::Read,
        Stage::Register,
        Stage::Filter,
        Stage::Segment,
        Stage::LevelSet,
        Stage::Mesh,
        Stage::Correspondence,
        Stage::Warp,
        Stage::Improve,
        Stage::Write,
    ];

    /// Its name in the report.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Read => "read",
            Stage::Register => "register",
            Stage::Filter => "filter",
            Stage::Segment => "segment",
            Stage::LevelSet => "level set",
            Stage::Mesh => "mesh",
            Stage::Correspondence => "correspondence",
            Stage::Warp => "warp",
            Stage::Improve => "improve",
            Stage::Write => "write",
        }
    }
}

/// Seconds per stage of one run, in [`Stage::ALL`]'s order, and the wall-clock total.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Profile {
    /// Seconds spent in each stage.
    pub seconds: [f64; 10],
    /// Seconds from [`start`] to [`take`].
    pub total: f64,
}

impl Profile {
    /// The seconds of `stage`.
    pub fn of(&self, stage: Stage) -> f64 {
        self.seconds[stage as usize]
    }
}

struct Clock {
    began: Instant,
    running: Option<(Stage, Instant)>,
    seconds: [f64; 10],
}

thread_local! {
    static CLOCK: RefCell<Option<Clock>> = const { RefCell::new(None) };
}

/// Starts timing a run on this thread (dropping any profile not taken).
pub fn start() {
    CLOCK.with(|c| {
        *c.borrow_mut() = Some(Clock {
            began: Instant::now(),
            running: None,
            seconds: [0.0; 10],
        })
    });
}

/// Starts `stage`, ending the one running; returns the stage it ended. Does nothing (and
/// returns `None`) when no run is timed.
pub fn switch(stage: Stage) -> Option<Stage> {
    set(Some(stage))
}

fn set(stage: Option<Stage>) -> Option<Stage> {
    CLOCK.with(|c| {
        let mut c = c.borrow_mut();
        let clock = c.as_mut()?;
        let now = Instant::now();
        let ended = clock.running.take().map(|(s, at)| {
            clock.seconds[s as usize] += (now - at).as_secs_f64();
            s
        });
        clock.running = stage.map(|s| (s, now));
        ended
    })
}

/// Runs `stage` until the guard drops, then goes back to the stage it interrupted.
#[must_use = "the stage ends when the guard drops"]
pub fn enter(stage: Stage) -> Guard {
    Guard(switch(stage))
}

/// Ends the stage [`enter`] started and resumes the one before it.
pub struct Guard(Option<Stage>);

impl Drop for Guard {
    fn drop(&mut self) {
        set(self.0);
    }
}

/// Ends the timed run and returns its profile (`None` when none was started).
pub fn take() -> Option<Profile> {
    set(None);
    CLOCK.with(|c| {
        c.borrow_mut().take().map(|clock| Profile {
            seconds: clock.seconds,
            total: clock.began.elapsed().as_secs_f64(),
        })
    })
}

/// The [`SECTION`] of `report.md`: the seconds of each stage, its share of the run, and the
/// rest (what no stage covers: the command line, the summary).
pub fn markdown(p: &Profile) -> String {
    use std::fmt::Write;
    let mut md = format!(
        "{SECTION}\n\nWall-clock seconds of this run (they vary from run to run; the rest of the \
         report does not).\n\n| stage | seconds | share |\n|---|---:|---:|\n"
    );
    let share = |s: f64| {
        if p.total > 0.0 {
            100.0 * s / p.total
        } else {
            0.0
        }
    };
    for stage in Stage::ALL {
        let s = p.of(stage);
        let _ = writeln!(md, "| {} | {s:.3} | {:.1}% |", stage.name(), share(s));
    }
    let rest = (p.total - p.seconds.iter().sum::<f64>()).max(0.0);
    let _ = writeln!(md, "| other | {rest:.3} | {:.1}% |", share(rest));
    let _ = writeln!(md, "| **total** | {:.3} | 100% |", p.total);
    md
}

/// Appends `section` (Markdown, starting with its heading) to the report at `path`.
pub fn append(path: &std::path::Path, section: &str) -> crate::Result<()> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| crate::Error::io(path, e))?;
    writeln!(f, "\n{section}").map_err(|e| crate::Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_hand_over_and_a_guard_resumes_the_interrupted_one() {
        assert!(take().is_none());
        assert_eq!(switch(Stage::Read), None, "nothing is timed before start");
        start();
        assert_eq!(switch(Stage::Warp), None);
        {
            let _g = enter(Stage::Improve);
            assert_eq!(switch(Stage::Improve), Some(Stage::Improve));
        }
        // The guard went back to the warp.
        assert_eq!(switch(Stage::Mesh), Some(Stage::Warp));
        let p = take().unwrap();
        assert!(p.seconds.iter().all(|&s| s >= 0.0));
        assert!(p.seconds.iter().sum::<f64>() <= p.total);
        assert_eq!(p.of(Stage::Read), 0.0);
        assert!(take().is_none());
        assert_eq!(Stage::ALL.map(|s| s as usize), std::array::from_fn(|i| i));
        let md = markdown(&p);
        assert!(md.starts_with(SECTION), "{md}");
        for stage in Stage::ALL {
            assert!(md.contains(&format!("| {} |", stage.name())), "{md}");
        }
    }
}
