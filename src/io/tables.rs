//! The step table of a warp (`steps.csv`, `steps.md`): one row per accepted FEMWARP step with
//! the step's figures and the mesh quality before and after the per-step hook.

use crate::quality::StepRecord;

/// The step table as CSV: one row per step with the quality statistics before and after the
/// hook.
pub fn step_table_csv(records: &[StepRecord]) -> String {
    let mut s = String::from(
        "step,target,from,to,fraction,halvings,inverted_full_step,cg_iterations,\
         inverted_before,min_before,avg_before,rms_before,max_before,std_before,\
         inverted_after,min_after,avg_after,rms_after,max_after,std_after\n",
    );
    for r in records {
        let i = &r.info;
        s.push_str(&format!(
            "{},{},{},{},{:e},{},{},{},",
            i.step,
            i.target,
            i.from,
            i.to,
            i.fraction,
            i.halvings,
            i.inverted_full_step,
            i.solve.iterations
        ));
        for (q, last) in [(&r.before, false), (&r.after, true)] {
            s.push_str(&format!(
                "{},{:e},{:e},{:e},{:e},{:e}{}",
                q.inverted,
                q.min,
                q.avg,
                q.rms,
                q.max,
                q.std,
                if last { "\n" } else { "," }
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
        s.push_str(&format!(
            "| {} | {} | {:.6} | {:.6} | {} | {} | {} | {} | {} |\n",
            i.step,
            i.target,
            i.to,
            i.fraction,
            i.halvings,
            i.inverted_full_step,
            r.before.inverted,
            r.before.table_row().replace(" | ", " / "),
            r.after.table_row().replace(" | ", " / ")
        ));
    }
    s
}
