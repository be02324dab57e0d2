//! What a study will cost before it runs: the estimate that `validate` and `design`
//! print, from this machine class's benchmark, and the counts `validate --json` gives.

use crate::Plan;

/// Cost of one step of one sample on this machine class: a straight line through
/// BENCHMARKS.md's `lanes/4` figures at 20 and 200 elements (Table 1 with axial vibration
/// on, four samples in lanes, as a study runs them), 3.1 ns per element-step plus 50 ns
/// per step. (Alone, or with a PI drive, a sample costs about 1.8 times as much; under
/// the RGD law, with its own 64-71 ns per step, a little more.)
pub const NS_PER_ELEMENT_STEP: f64 = 3.1;
/// The part of [`NS_PER_ELEMENT_STEP`]'s line that every step pays, ns.
pub const NS_PER_STEP: f64 = 50.0;

/// The estimated wall time of `plan` on `threads`, s: the least and the most. Each grid
/// point may simulate its own duration, step or elements; a run that searches for its
/// steady state takes at least three windows and at most its cap; a boundary line from
/// its scan and probes to its whole tree.
pub fn estimate_s(plan: &Plan, threads: usize) -> (f64, f64) {
    let (mut least, mut most) = (0.0, 0.0);
    for g in 0..plan.grid_points {
        if let Ok((model, sim)) = plan.sample(g * plan.replicates) {
            let per_step = f64::from(sim.elements_for(&model)) * NS_PER_ELEMENT_STEP + NS_PER_STEP;
            let cost = |steps: f64| steps * plan.replicates as f64 * per_step * 1e-9;
            most += cost(sim.steps() as f64);
            least += cost(match sim.window() {
                stickslip_dynamics::Window::Search(s) => {
                    (3.0 * s.window_s / sim.dt_s).min(sim.steps() as f64)
                }
                stickslip_dynamics::Window::Fixed { .. } => sim.steps() as f64,
            });
        }
    }
    let (mut least, mut most) = (least / threads as f64, most / threads as f64);
    if let Some(b) = &plan.boundary {
        let (fewest, all) = b.runs_per_line();
        let scan = b.scan.len() as f64;
        (least, most) = (least * fewest as f64 / scan, most * all as f64 / scan);
    }
    (least, most)
}

/// What `validate --json` prints and the Python package's `validate` returns: the
/// study's counts, its kind, and the estimate on `threads` threads.
pub fn validation(plan: &Plan, threads: usize) -> serde_json::Value {
    let steps = plan.steps_per_sample();
    // Estimated only where the grid can be walked at once (`validate` of 10^12 points answers).
    let estimate = (plan.grid_points <= crate::MAX_CHECKED_POINTS && plan.calibration.is_none())
        .then(|| estimate_s(plan, threads))
        .map(|(least, most)| serde_json::json!({ "least_s": least, "most_s": most, "threads": threads }));
    let search = matches!(plan.study.simulation.window(), stickslip_dynamics::Window::Search(_));
    let mut out = serde_json::json!({
        "study": plan.study.name,
        "valid": true,
        "kind": if plan.calibration.is_some() { "calibration" } else if plan.boundary.is_some() { "boundary" } else { "samples" },
        "samples": plan.samples(),
        "grid_points": plan.grid_points,
        "replicates": plan.replicates,
        "steps_per_sample": steps,
        "steady_state_search": search,
        "estimate": estimate,
    });
    if let Some(b) = &plan.boundary {
        let (least, all) = b.runs_per_line();
        out["lines"] = b.lines.into();
        out["runs"] = serde_json::json!({ "least": least * b.lines, "most": all * b.lines });
        out["grid_points"] = (b.lines / b.replicates).into();
        out["samples"] = serde_json::Value::Null;
    }
    if let Some(c) = &plan.calibration {
        let (particles, most) = c.budget();
        out["particles"] = particles.into();
        out["max_runs"] = most.into();
        out["parameters"] = c.params.iter().map(|p| p.path.clone()).collect::<Vec<_>>().into();
        out["models"] = c.models.iter().map(|m| m.label.clone()).collect::<Vec<_>>().into();
        out["samples"] = serde_json::Value::Null;
    }
    out
}
