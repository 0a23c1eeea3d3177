//! The step table of a warp (`quality.csv`, `quality.md`): one row per accepted FEMWARP step
//! with the step's figures and the mesh quality before and after the per-step hook, under the
//! column names of `ventrack run`'s `quality.csv` where they mean the same (`time_index`,
//! `solve_iterations`, `deformed_*` straight out of FEMWARP, `improved_*` after the hook).

use crate::quality::StepRecord;
use crate::warp::StepInfo;

/// The step table as CSV: one row per step with the quality statistics before and after the
/// hook.
pub fn step_table_csv(records: &[StepRecord]) -> String {
    let mut s = String::from(
        "step,time_index,from,to,fraction,halvings,inverted_full_step,solve_iterations,\
         deformed_inverted,deformed_min,deformed_avg,deformed_rms,deformed_max,deformed_std,\
         improved_inverted,improved_min,improved_avg,improved_rms,improved_max,improved_std\n",
    );
    for r in records {
        let StepInfo {
            step,
            target,
            from,
            to,
            fraction,
            halvings,
            inverted_full_step: full,
            solve,
        } = r.info;
        let cg = solve.iterations;
        s.push_str(&format!(
            "{step},{target},{from},{to},{fraction:e},{halvings},{full},{cg},"
        ));
        for (q, end) in [(&r.before, ","), (&r.after, "\n")] {
            s.push_str(&format!(
                "{},{:e},{:e},{:e},{:e},{:e}{end}",
                q.inverted, q.min, q.avg, q.rms, q.max, q.std
            ));
        }
    }
    s
}

/// The step table as Markdown (inverse mean ratio min / avg / rms / max / std before and after
/// the hook).
pub fn step_table_markdown(records: &[StepRecord]) -> String {
    let mut s = String::from(
        "| step | target | schedule position | fraction | halvings | inverted (full step) | \
         inverted before | before: min / avg / rms / max / std | after: min / avg / rms / max / std |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for r in records {
        let i = &r.info;
        let before = r.before.table_row().replace(" | ", " / ");
        let after = r.after.table_row().replace(" | ", " / ");
        s.push_str(&format!(
            "| {} | {} | {:.6} | {:.6} | {} | {} | {} | {before} | {after} |\n",
            i.step, i.target, i.to, i.fraction, i.halvings, i.inverted_full_step, r.before.inverted
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::QualityStats;
    use crate::warp::SolveInfo;

    #[test]
    fn one_row_per_step_in_both_tables() {
        let q = QualityStats::from_qualities(&[crate::quality::CellQuality {
            q: 1.5,
            inverted: false,
        }]);
        let info = StepInfo {
            step: 1,
            target: 1,
            from: 0.0,
            to: 0.5,
            fraction: 0.5,
            halvings: 1,
            inverted_full_step: 3,
            solve: SolveInfo {
                iterations: 7,
                residual: 0.0,
            },
        };
        let r = StepRecord {
            info,
            before: q.clone(),
            after: q,
        };
        let csv = step_table_csv(std::slice::from_ref(&r));
        assert_eq!(
            csv.lines().nth(1),
            Some(
                "1,1,0,0.5,5e-1,1,3,7,0,1.5e0,1.5e0,1.5e0,1.5e0,0e0,0,1.5e0,1.5e0,1.5e0,1.5e0,0e0"
            )
        );
        let md = step_table_markdown(&[r]);
        assert_eq!(
            md.lines().nth(2),
            Some(
                "| 1 | 1 | 0.500000 | 0.500000 | 1 | 3 | 0 | 1.50000 / 1.50000 / 1.50000 / 1.5000 \
                 / 0.00000 | 1.50000 / 1.50000 / 1.50000 / 1.5000 / 0.00000 |"
            )
        );
    }
}
