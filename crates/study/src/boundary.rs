//! The boundary finder (docs/study.md sections 1 and 2): along one axis, a scan of
//! evenly spaced points, then a bisection of every change of regime between
//! neighbours, for every grid point and replicate (a *line*).
//!
//! The scan is an ordinary grid: the plan appends the boundary axis to the grid as its
//! last axis, so the scan's samples are the plan's samples 0..S and summary.parquet is
//! the scan's probability map. Bisection runs have indices from S on, one per node of a
//! complete binary tree over each scan interval: node j (from 0) at depth d (from 1)
//! of interval k sits at x_k + (x_{k+1} - x_k) (2j + 1) / 2^d. Which nodes run depends on
//! the regimes found, but a node's index and value depend only on the study, so every
//! run is a pure function of its index, as in any study: journaled, resumed and
//! sharded (by line) the same way.

use std::collections::HashMap;

use polars::prelude::*;

use crate::columns::{self, STATISTICS, STICK_SLIP, stat};
use crate::design::Plan;
use crate::error::StudyError;
use crate::spec;
use crate::summary::Stats;
use crate::tables::{index_column, param_column, read_indices, runs_strings};

/// The most bisection depths (a bracket 2^-40 of the scan spacing is far below any
/// physical tolerance).
const MAX_DEPTH: u32 = 40;

/// The boundary finder of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryPlan {
    /// The scan points, `from` to `to` inclusive.
    pub scan: Vec<f64>,
    /// The widest bracket reported.
    pub tolerance: f64,
    /// Bisections per bracket: the smallest d with spacing / 2^d <= tolerance.
    pub depth: u32,
    /// Samples of the scan (the plan's samples).
    pub scan_samples: u64,
    /// Lines: grid points of the study's own grid (without the boundary axis) times
    /// replicates.
    pub lines: u64,
    /// Replicates per grid point.
    pub replicates: u64,
}

/// Where a bisection run sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Node {
    /// The line's grid point of the study's own grid.
    pub grid_point: u64,
    /// The line's replicate.
    pub replicate: u64,
    /// The scan interval, between scan points k and k + 1.
    pub interval: u64,
    /// Depth, from 1.
    pub depth: u32,
    /// Position at that depth, from 0 to 2^(depth - 1) - 1.
    pub position: u64,
}

impl BoundaryPlan {
    /// Checks the `boundary` section; `grid_points` and `replicates` are those of the
    /// study's own grid and random design.
    pub fn new(spec: &spec::Boundary, grid_points: u64, replicates: u64) -> Result<BoundaryPlan, StudyError> {
        let bad = |field: &str, message: String| StudyError::invalid(format!("boundary.{field}"), message);
        if !spec.from.is_finite() || !spec.to.is_finite() || spec.to <= spec.from {
            return Err(bad(
                "to",
                format!("must be a finite number above from ({}), got {}", spec.from, spec.to),
            ));
        }
        if spec.scan < 2 {
            return Err(bad("scan", format!("must be at least 2 (from and to), got {}", spec.scan)));
        }
        if spec.scan > 1_000_000 {
            return Err(bad("scan", format!("at most 1000000 points, got {}", spec.scan)));
        }
        if !(spec.tolerance.is_finite() && spec.tolerance > 0.0) {
            return Err(bad("tolerance", format!("must be a positive number, got {}", spec.tolerance)));
        }
        let n = spec.scan - 1;
        let scan: Vec<f64> =
            (0..spec.scan).map(|k| spec.from + (spec.to - spec.from) * k as f64 / n as f64).collect();
        let spacing = (spec.to - spec.from) / n as f64;
        let mut depth = 0;
        while spacing / 2f64.powi(depth as i32) > spec.tolerance {
            depth += 1;
            if depth > MAX_DEPTH {
                return Err(bad(
                    "tolerance",
                    format!(
                        "{} is below 2^-{MAX_DEPTH} of the scan spacing {spacing}: give a wider one",
                        spec.tolerance
                    ),
                ));
            }
        }
        let lines = grid_points
            .checked_mul(replicates)
            .ok_or_else(|| bad("scan", "the study has more lines than can be counted".into()))?;
        let scan_samples = lines
            .checked_mul(spec.scan)
            .ok_or_else(|| bad("scan", "the scan has more runs than can be counted".into()))?;
        let tree = (1u64 << depth) - 1;
        let space =
            lines.checked_mul(n).and_then(|v| v.checked_mul(tree)).and_then(|v| v.checked_add(scan_samples));
        if space.is_none() {
            return Err(bad(
                "tolerance",
                "the bisections have more runs than can be counted: a wider tolerance".into(),
            ));
        }
        Ok(BoundaryPlan { scan, tolerance: spec.tolerance, depth, scan_samples, lines, replicates })
    }

    fn tree(&self) -> u64 {
        (1u64 << self.depth) - 1
    }

    fn intervals(&self) -> u64 {
        self.scan.len() as u64 - 1
    }

    /// The line of sample `i` (scan or bisection): grid point * replicates + replicate.
    pub fn line(&self, i: u64) -> u64 {
        if i < self.scan_samples {
            let scan = self.scan.len() as u64;
            let (g, r) = (i / self.replicates, i % self.replicates);
            (g / scan) * self.replicates + r
        } else {
            let node = self.node(i);
            node.grid_point * self.replicates + node.replicate
        }
    }

    /// The sample index of a scan run.
    pub fn scan_index(&self, grid_point: u64, replicate: u64, k: u64) -> u64 {
        (grid_point * self.scan.len() as u64 + k) * self.replicates + replicate
    }

    /// The sample index of a bisection node.
    pub fn index(&self, node: &Node) -> u64 {
        let line = node.grid_point * self.replicates + node.replicate;
        let heap = (1u64 << (node.depth - 1)) - 1 + node.position;
        self.scan_samples + (line * self.intervals() + node.interval) * self.tree() + heap
    }

    /// The node of bisection sample `i` (i >= the scan's samples).
    pub fn node(&self, i: u64) -> Node {
        let rest = i - self.scan_samples;
        let (cell, heap) = (rest / self.tree(), rest % self.tree());
        let (line, interval) = (cell / self.intervals(), cell % self.intervals());
        let depth = 64 - (heap + 1).leading_zeros();
        Node {
            grid_point: line / self.replicates,
            replicate: line % self.replicates,
            interval,
            depth,
            position: heap + 1 - (1u64 << (depth - 1)),
        }
    }

    /// The value of the boundary axis at a node.
    pub fn value(&self, node: &Node) -> f64 {
        let (a, b) = (self.scan[node.interval as usize], self.scan[node.interval as usize + 1]);
        a + (b - a) * (2 * node.position + 1) as f64 / (1u64 << node.depth) as f64
    }

    /// The runs a grid at the same tolerance would take: (to - from) / tolerance + 1
    /// points per line.
    pub fn grid_equivalent(&self, lines: u64) -> u64 {
        let span = self.scan[self.scan.len() - 1] - self.scan[0];
        ((span / self.tolerance).ceil() as u64 + 1).saturating_mul(lines)
    }
}

/// One transition found on a line.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// The line's grid point of the study's own grid.
    pub grid_point: u64,
    /// The line's replicate.
    pub replicate: u64,
    /// The regime below.
    pub from: String,
    /// The regime above.
    pub to: String,
    /// The bracket's lower end, whose run has regime `from`.
    pub lower: f64,
    /// The bracket's upper end, whose run has regime `to`.
    pub upper: f64,
    /// Whether the bisection ran to the tolerance (a failed run inside the bracket
    /// stops it).
    pub converged: bool,
}

/// The regimes known so far, by sample (`failed` for a failed run).
pub type Known = HashMap<u64, String>;

/// What one bracket's bisection has found so far: the runs it has asked for, the
/// bracket, and whether it needs another run.
struct Walk {
    runs: Vec<u64>,
    transition: Transition,
    next: Option<u64>,
}

fn walk(
    b: &BoundaryPlan,
    grid_point: u64,
    replicate: u64,
    k: u64,
    from: &str,
    to: &str,
    known: &Known,
) -> Walk {
    let (mut lower, mut upper) = (b.scan[k as usize], b.scan[k as usize + 1]);
    let mut to = to.to_string();
    let mut runs = Vec::new();
    let mut position = 0;
    let mut converged = true;
    let mut next = None;
    for depth in 1..=b.depth {
        let node = Node { grid_point, replicate, interval: k, depth, position };
        let i = b.index(&node);
        runs.push(i);
        match known.get(&i).map(String::as_str) {
            None => {
                next = Some(i);
                break;
            }
            Some(columns::FAILED) => {
                converged = false;
                break;
            }
            Some(regime) if regime == from => {
                lower = b.value(&node);
                position = 2 * position + 1;
            }
            Some(regime) => {
                upper = b.value(&node);
                to = regime.to_string();
                position *= 2;
            }
        }
    }
    let transition =
        Transition { grid_point, replicate, from: from.to_string(), to, lower, upper, converged };
    Walk { runs, transition, next }
}

/// What a line's runs say: its scan regimes, its transitions, and the runs it still
/// needs (`next`) or has asked for (`runs`).
pub struct Line {
    /// The scan's regimes, `None` where not yet known.
    pub scan: Vec<Option<String>>,
    /// Every run the line has asked for so far (scan and bisection).
    pub runs: Vec<u64>,
    /// The runs it needs next.
    pub next: Vec<u64>,
    /// Its transitions, in increasing order of the axis (complete once `next` is empty).
    pub transitions: Vec<Transition>,
}

/// The state of line (`grid_point`, `replicate`) given the regimes `known`.
pub fn line(b: &BoundaryPlan, grid_point: u64, replicate: u64, known: &Known) -> Line {
    let scan: Vec<Option<String>> = (0..b.scan.len() as u64)
        .map(|k| known.get(&b.scan_index(grid_point, replicate, k)).cloned())
        .collect();
    let mut runs: Vec<u64> =
        (0..b.scan.len() as u64).map(|k| b.scan_index(grid_point, replicate, k)).collect();
    let mut next: Vec<u64> = runs.iter().copied().filter(|i| !known.contains_key(i)).collect();
    let mut transitions = Vec::new();
    if next.is_empty() {
        for k in 0..b.intervals() {
            let (Some(lo), Some(hi)) = (&scan[k as usize], &scan[k as usize + 1]) else { continue };
            if lo == hi || lo == columns::FAILED || hi == columns::FAILED {
                continue;
            }
            let w = walk(b, grid_point, replicate, k, lo, hi, known);
            runs.extend(&w.runs);
            next.extend(w.next);
            transitions.push(w.transition);
        }
    }
    Line { scan, runs, next, transitions }
}

/// The runs the lines of `lines` still need, given `known`.
pub fn wanted(b: &BoundaryPlan, lines: impl Iterator<Item = u64>, known: &Known) -> Vec<u64> {
    gather(b, lines, known, |line| line.next)
}

/// Every run the lines of `lines` ask for, given `known` (once nothing is wanted, the
/// runs a complete study has).
pub fn asked(b: &BoundaryPlan, lines: impl Iterator<Item = u64>, known: &Known) -> Vec<u64> {
    gather(b, lines, known, |line| line.runs)
}

/// The runs `pick` takes from each line, sorted.
fn gather(
    b: &BoundaryPlan,
    lines: impl Iterator<Item = u64>,
    known: &Known,
    pick: fn(Line) -> Vec<u64>,
) -> Vec<u64> {
    let mut out: Vec<u64> =
        lines.flat_map(|l| pick(line(b, l / b.replicates, l % b.replicates, known))).collect();
    out.sort_unstable();
    out
}

/// The regimes of runs.parquet's rows, by sample.
pub fn known(runs: &DataFrame) -> PolarsResult<Known> {
    let sample = read_indices(runs, columns::SAMPLE)?;
    let regime = runs_strings(runs, columns::REGIME)?;
    Ok(sample
        .into_iter()
        .zip(regime)
        .map(|(s, r)| (s, r.unwrap_or_else(|| columns::FAILED.to_string())))
        .collect())
}

/// The study's own grid: the plan's grid without the boundary axis (its last).
fn own_grid(plan: &Plan) -> &[(crate::params::Param, Vec<f64>)] {
    &plan.grid[..plan.grid.len() - 1]
}

/// boundary.parquet and boundary_summary.parquet of a complete boundary study.
pub fn frames(plan: &Plan, b: &BoundaryPlan, runs: &DataFrame) -> PolarsResult<(DataFrame, DataFrame)> {
    let known = known(runs)?;
    let grid_points = b.lines / b.replicates;
    let lines: Vec<Line> =
        (0..b.lines).map(|l| line(b, l / b.replicates, l % b.replicates, &known)).collect();

    // boundary.parquet: one row per transition.
    let found: Vec<(u64, &Transition)> =
        lines.iter().flat_map(|l| l.transitions.iter().enumerate().map(|(t, x)| (t as u64, x))).collect();
    let mut out = vec![
        index_column(columns::GRID_POINT, found.iter().map(|(_, t)| t.grid_point)),
        index_column(columns::REPLICATE, found.iter().map(|(_, t)| t.replicate)),
    ];
    // The line's parameters: its scan runs' values (Plan::values), the boundary axis
    // (the grid's last axis) left out.
    let axis = own_grid(plan).len();
    let values: Vec<Vec<f64>> =
        found.iter().map(|(_, t)| plan.values(b.scan_index(t.grid_point, t.replicate, 0))).collect();
    for (j, param) in plan.params().into_iter().enumerate().filter(|&(j, _)| j != axis) {
        out.push(param_column(param, values.iter().map(|v| v[j]).collect()));
    }
    out.push(index_column(columns::TRANSITION, found.iter().map(|(k, _)| *k)));
    out.push(Column::new(
        columns::FROM_REGIME.into(),
        found.iter().map(|(_, t)| t.from.as_str()).collect::<Vec<_>>(),
    ));
    out.push(Column::new(
        columns::TO_REGIME.into(),
        found.iter().map(|(_, t)| t.to.as_str()).collect::<Vec<_>>(),
    ));
    out.push(Column::new(columns::LOWER.into(), found.iter().map(|(_, t)| t.lower).collect::<Vec<_>>()));
    out.push(Column::new(columns::UPPER.into(), found.iter().map(|(_, t)| t.upper).collect::<Vec<_>>()));
    out.push(Column::new(
        columns::CRITICAL.into(),
        found.iter().map(|(_, t)| 0.5 * (t.lower + t.upper)).collect::<Vec<_>>(),
    ));
    out.push(Column::new(
        columns::CONVERGED.into(),
        found.iter().map(|(_, t)| t.converged).collect::<Vec<_>>(),
    ));
    let boundary = DataFrame::new(found.len(), out)?;

    // boundary_summary.parquet: per grid point, the speed above which stick-slip stops.
    let mut stats = Vec::new();
    let mut counts: Vec<[u64; 5]> = Vec::new();
    for g in 0..grid_points {
        let mut critical = Vec::new();
        let mut c = [0u64; 5];
        for r in 0..b.replicates {
            let l = &lines[(g * b.replicates + r) as usize];
            let top_stick_slip = l.scan.last().and_then(|s| s.as_deref()) == Some(STICK_SLIP);
            if l.transitions.len() > 1 {
                c[0] += 1;
            }
            if l.transitions.is_empty() {
                let all = l.scan.iter().all(|s| s.as_deref() == Some(STICK_SLIP));
                let none = l.scan.iter().all(|s| s.as_deref() != Some(STICK_SLIP));
                c[1] += u64::from(all);
                c[2] += u64::from(none);
            } else if top_stick_slip {
                c[3] += 1;
            }
            c[4] += l.transitions.iter().filter(|t| !t.converged).count() as u64;
            if !top_stick_slip
                && let Some(t) =
                    l.transitions.iter().rev().find(|t| t.from == STICK_SLIP && t.to == "rotating")
            {
                critical.push(0.5 * (t.lower + t.upper));
            }
        }
        stats.push(Stats::of(critical));
        counts.push(c);
    }
    let mut out = vec![index_column(columns::GRID_POINT, 0..grid_points)];
    let values: Vec<Vec<f64>> = (0..grid_points).map(|g| plan.grid_values(g * b.scan.len() as u64)).collect();
    for (a, (param, _)) in own_grid(plan).iter().enumerate() {
        out.push(param_column(param, values.iter().map(|v| v[a]).collect()));
    }
    for (a, (param, _)) in own_grid(plan).iter().enumerate() {
        let index = (0..grid_points).map(|g| plan.grid_indices(g * b.scan.len() as u64)[a]);
        out.push(index_column(&columns::axis_index(&param.path), index));
    }
    out.push(index_column(columns::REPLICATES, (0..grid_points).map(|_| b.replicates)));
    out.push(index_column(&stat(columns::CRITICAL, STATISTICS[0]), stats.iter().map(|s| s.n)));
    let getters: [fn(&Stats) -> Option<f64>; 9] = crate::summary::GETTERS;
    for (suffix, get) in STATISTICS[1..].iter().zip(getters) {
        out.push(Column::new(
            stat(columns::CRITICAL, suffix).into(),
            stats.iter().map(get).collect::<Vec<_>>(),
        ));
    }
    for (k, name) in [
        columns::MULTIPLE_TRANSITIONS,
        columns::ALWAYS_STICK_SLIP,
        columns::NEVER_STICK_SLIP,
        columns::STICK_SLIP_ABOVE,
        columns::UNCONVERGED,
    ]
    .iter()
    .enumerate()
    {
        out.push(index_column(name, counts.iter().map(|c| c[k])));
    }
    Ok((boundary, DataFrame::new(grid_points as usize, out)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(scan: u64, tolerance: f64) -> BoundaryPlan {
        let spec = spec::Boundary { axis: "table.speed_rpm".into(), from: 30.0, to: 150.0, scan, tolerance };
        BoundaryPlan::new(&spec, 3, 4).unwrap()
    }

    #[test]
    fn nodes_and_indices_are_inverse_and_values_dyadic() {
        let b = plan(13, 0.25);
        assert_eq!(b.depth, 6, "10 rpm / 2^6 = 0.156 <= 0.25 < 0.3125");
        assert_eq!(b.scan[12], 150.0);
        assert_eq!(b.scan_samples, 3 * 4 * 13);
        let mut seen = std::collections::HashSet::new();
        for i in b.scan_samples..b.scan_samples + 3 * 4 * 12 * 63 {
            let node = b.node(i);
            assert_eq!(b.index(&node), i);
            assert!(node.position < 1 << (node.depth - 1));
            assert!(seen.insert((node.grid_point, node.replicate, node.interval, node.depth, node.position)));
        }
        let root = Node { grid_point: 1, replicate: 2, interval: 3, depth: 1, position: 0 };
        assert_eq!(b.value(&root), 65.0);
        assert_eq!(b.value(&Node { depth: 2, position: 1, ..root }), 67.5);
        assert_eq!(b.line(b.index(&root)), 6);
        assert_eq!(b.line(b.scan_index(1, 2, 7)), 6);
        assert_eq!(b.grid_equivalent(1), 481);
    }

    /// A line with a known critical value: stick-slip below 71.3, rotating above.
    #[test]
    fn bisection_brackets_the_transition_within_the_tolerance() {
        let b = plan(13, 0.25);
        let regime = |x: f64| if x < 71.3 { "stick_slip" } else { "rotating" };
        let mut known = Known::new();
        let value =
            |i: u64| if i < b.scan_samples { b.scan[((i / 4) % 13) as usize] } else { b.value(&b.node(i)) };
        loop {
            let next = wanted(&b, std::iter::once(5), &known);
            if next.is_empty() {
                break;
            }
            for i in next {
                known.insert(i, regime(value(i)).to_string());
            }
        }
        let l = line(&b, 1, 1, &known);
        assert_eq!(l.transitions.len(), 1);
        let t = &l.transitions[0];
        assert!(t.lower < 71.3 && 71.3 <= t.upper && t.upper - t.lower <= 0.25, "{t:?}");
        assert_eq!((t.from.as_str(), t.to.as_str(), t.converged), ("stick_slip", "rotating", true));
        assert_eq!(l.runs.len(), 13 + 6, "the scan and one bisection per depth");
    }
}
