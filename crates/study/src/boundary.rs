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

use std::collections::{HashMap, HashSet};

use polars::prelude::*;

use crate::columns::{self, STATISTICS, STICK_SLIP, stat};
use crate::design::Plan;
use crate::summary::Stats;
use crate::tables::{index_column, param_column, read_indices, runs_numbers, runs_strings};

use crate::boundary_plan::{BoundaryPlan, Node};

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

/// A known point of a line: its place on the axis in units of the finest bracket
/// (scan point k is at k 2^depth), its run, and its regime (`failed` for a failed run).
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// Place, in units of spacing / 2^depth from `from`.
    pub at: u64,
    /// The sample index of its run.
    pub sample: u64,
    /// The regime of its run.
    pub regime: String,
}

/// The changes among `points` (in order): neighbours that both ran, with different
/// regimes, as their places.
fn changes(points: &[Point]) -> impl Iterator<Item = (u64, u64)> + '_ {
    let ran = |p: &Point| p.regime != columns::FAILED;
    points
        .windows(2)
        .filter(move |w| ran(&w[0]) && ran(&w[1]) && w[0].regime != w[1].regime)
        .map(|w| (w[0].at, w[1].at))
}

/// What one scan interval of a line has found so far: the runs it has asked for, the
/// ones it needs next, and its known points in order (both ends included).
struct Interval {
    runs: Vec<u64>,
    next: Vec<u64>,
    points: Vec<Point>,
}

/// Refines scan interval `k` of line (`grid_point`, `replicate`) over its tree of
/// nodes: a part whose ends differ (neither failed) is halved until it is one finest
/// bracket wide (a bisection: where the midpoint takes a third regime both halves go
/// on); a part whose ends agree is halved while its midpoint lies at most `probes`
/// depths down (the probes, which see windows of another regime at least
/// spacing / 2^probes wide), and at most [`BoundaryPlan::near`] depths down once the
/// interval is known to change regime (windows cluster beside a change); a part with a
/// failed end is left alone.
fn refine(
    b: &BoundaryPlan,
    grid_point: u64,
    replicate: u64,
    k: u64,
    ends: [&str; 2],
    known: &Known,
) -> Interval {
    let first = probe(b, grid_point, replicate, k, ends, known, b.probes);
    if first.next.is_empty() && changes(&first.points).next().is_some() && b.near() > b.probes {
        probe(b, grid_point, replicate, k, ends, known, b.near())
    } else {
        first
    }
}

/// [`refine`] with probes `probes` depths down.
fn probe(
    b: &BoundaryPlan,
    grid_point: u64,
    replicate: u64,
    k: u64,
    ends: [&str; 2],
    known: &Known,
    probes: u32,
) -> Interval {
    let mut out = Interval { runs: Vec::new(), next: Vec::new(), points: Vec::new() };
    let unit = 1u64 << b.depth;
    let base = k * unit;
    let scan_run = |k| b.scan_index(grid_point, replicate, k);
    out.points.push(Point { at: base, sample: scan_run(k), regime: ends[0].to_string() });
    // Depth first, left to right, so that the points come out in order.
    fn visit(
        b: &BoundaryPlan,
        node: Node,
        ends: (&str, &str),
        known: &Known,
        probes: u32,
        out: &mut Interval,
        base: u64,
    ) {
        let failed = ends.0 == columns::FAILED || ends.1 == columns::FAILED;
        let split = !failed && (ends.0 != ends.1 || node.depth <= probes);
        if !split {
            return;
        }
        let i = b.index(&node);
        out.runs.push(i);
        let Some(mid) = known.get(&i) else {
            out.next.push(i);
            return;
        };
        let left = Node { depth: node.depth + 1, position: 2 * node.position, ..node };
        let right = Node { depth: node.depth + 1, position: 2 * node.position + 1, ..node };
        if node.depth < b.depth {
            visit(b, left, (ends.0, mid), known, probes, out, base);
        }
        let at = base + (2 * node.position + 1) * (1u64 << (b.depth - node.depth));
        out.points.push(Point { at, sample: i, regime: mid.clone() });
        if node.depth < b.depth {
            visit(b, right, (mid, ends.1), known, probes, out, base);
        }
    }
    let root = Node { grid_point, replicate, interval: k, depth: 1, position: 0 };
    if b.depth > 0 {
        visit(b, root, (ends[0], ends[1]), known, probes, &mut out, base);
    }
    out.points.push(Point { at: base + unit, sample: scan_run(k + 1), regime: ends[1].to_string() });
    out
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
    /// Its known points in order, scan and nodes (once the scan is known).
    pub points: Vec<Point>,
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
    let mut points: Vec<Point> = Vec::new();
    if next.is_empty() {
        for k in 0..b.intervals() {
            let (Some(lo), Some(hi)) = (&scan[k as usize], &scan[k as usize + 1]) else { continue };
            let part = refine(b, grid_point, replicate, k, [lo, hi], known);
            runs.extend(&part.runs);
            next.extend(&part.next);
            // Transitions: neighbours among the interval's runs that did not fail, with
            // different regimes; converged when they are one finest bracket apart (a
            // failed run between them stopped the bisection).
            let ok: Vec<&Point> = part.points.iter().filter(|p| p.regime != columns::FAILED).collect();
            for w in ok.windows(2) {
                if w[0].regime != w[1].regime {
                    transitions.push(Transition {
                        grid_point,
                        replicate,
                        from: w[0].regime.clone(),
                        to: w[1].regime.clone(),
                        lower: b.place(w[0].at),
                        upper: b.place(w[1].at),
                        converged: w[1].at - w[0].at == 1,
                    });
                }
            }
            // The interval's end is the next one's start.
            let skip = usize::from(points.last().is_some_and(|p: &Point| p.at == part.points[0].at));
            points.extend(part.points.into_iter().skip(skip));
        }
        // Failed scan runs between two of different regimes: a change there that no
        // bisection could refine, reported across them, unconverged.
        let unit = 1u64 << b.depth;
        let ok: Vec<(usize, &str)> = scan
            .iter()
            .enumerate()
            .filter_map(|(k, s)| s.as_deref().filter(|r| *r != columns::FAILED).map(|r| (k, r)))
            .collect();
        for w in ok.windows(2) {
            let ((i, a), (j, z)) = (w[0], w[1]);
            if j > i + 1 && a != z {
                transitions.push(Transition {
                    grid_point,
                    replicate,
                    from: a.to_string(),
                    to: z.to_string(),
                    lower: b.place(i as u64 * unit),
                    upper: b.place(j as u64 * unit),
                    converged: false,
                });
            }
        }
        transitions.sort_by(|x, y| x.lower.total_cmp(&y.lower));
    }
    Line { scan, runs, next, transitions, points }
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

/// The runs of runs.parquet's rows whose regime is marginal ([`marginal_regime`]), by
/// sample.
pub fn marginal(runs: &DataFrame) -> PolarsResult<HashSet<u64>> {
    let sample = read_indices(runs, columns::SAMPLE)?;
    let regime = runs_strings(runs, columns::REGIME)?;
    let cycles = runs_numbers(runs, columns::STICK_SLIP_CYCLES)?;
    let stuck = runs_numbers(runs, columns::STICK_FRACTION)?;
    Ok((0..sample.len())
        .filter(|&i| match (regime[i].as_deref(), cycles[i], stuck[i]) {
            (Some(r), Some(c), Some(f)) => marginal_regime(r, c, f),
            _ => false,
        })
        .map(|i| sample[i])
        .collect())
}

/// Whether a run's regime hangs on one event of its window, so that a neighbouring
/// point of the axis may show another (docs/study.md section 1): stick-slip with at
/// most two stick onsets (one period at most: one stall more or less, and a
/// neighbour's window may hold none), or rotating but stuck for part of its window (it
/// stalled, once, and broke free). Measured on issue 24's ten studies: the one-point
/// islands that a scan and its probes cannot see sit beside such runs.
pub fn marginal_regime(regime: &str, stick_onsets: f64, stick_fraction: f64) -> bool {
    if regime == STICK_SLIP {
        stick_onsets <= 2.0
    } else {
        regime == stickslip_dynamics::Regime::Rotating.as_str() && stick_fraction > 0.0
    }
}

/// A stretch of a line where a window of another regime may hide unseen.
#[derive(Clone, Debug, PartialEq)]
pub struct Suspected {
    /// The line's replicate.
    pub replicate: u64,
    /// Where the stretch begins and ends (runs of one regime at both).
    pub lower: f64,
    /// Its upper end.
    pub upper: f64,
    /// Why: beside a change of this line, beside a marginal run of it, or the line in
    /// which such a window was seen.
    pub why: String,
}

/// Why a stretch is suspected: [`BESIDE_CHANGE`], [`BESIDE_MARGINAL`], or "seen in" the
/// neighbouring lines named.
const BESIDE_CHANGE: &str = "beside a change";
const BESIDE_MARGINAL: &str = "beside a marginal run";

/// The stretches of line `l` (of `lines`, with `neighbours` its neighbouring lines)
/// where a window may hide: parts between two runs of one regime, wider than the
/// finest bracket, (1) within one scan spacing of a change of the line (near a change
/// the regime may flicker), or of a run of the line in `marginal` (whose regime hangs
/// on one event), or (2) where a window of another regime inside this one, found on a
/// neighbouring line, overlaps them. Stretches for one reason with only resolved parts
/// between them are merged.
fn suspected(
    b: &BoundaryPlan,
    l: &Line,
    replicate: u64,
    neighbours: &[(&Line, String)],
    marginal: &HashSet<u64>,
) -> Vec<Suspected> {
    let spacing = 1u64 << b.depth;
    let ok = |p: &Point| p.regime != columns::FAILED;
    let changes: Vec<(u64, u64)> = changes(&l.points).collect();
    let marginals: Vec<u64> =
        l.points.iter().filter(|p| marginal.contains(&p.sample)).map(|p| p.at).collect();
    // Within one scan spacing of a change of this line, or of a marginal run.
    let near = |p: u64, q: u64, (lo, hi): (u64, u64)| p < hi + spacing && q + spacing > lo;
    let beside_change = |p: u64, q: u64| changes.iter().any(|&c| near(p, q, c));
    let beside_marginal = |p: u64, q: u64| marginals.iter().any(|&m| near(p, q, (m, m)));
    // Stretches for one reason with only resolved parts (one bracket wide, or with a
    // failed end) between them are one: a change that flickers, or one window seen
    // across several probe cells.
    let mut out: Vec<Suspected> = Vec::new();
    let mut open_since = true;
    for w in l.points.windows(2) {
        let (p, q) = (&w[0], &w[1]);
        if !(ok(p) && ok(q) && p.regime == q.regime && q.at - p.at > 1) {
            continue;
        }
        let (beside, seen): (Option<&str>, Vec<&str>) = if beside_change(p.at, q.at) {
            (Some(BESIDE_CHANGE), Vec::new())
        } else if beside_marginal(p.at, q.at) {
            (Some(BESIDE_MARGINAL), Vec::new())
        } else {
            let seen = neighbours
                .iter()
                .filter(|(n, _)| windows(n, &p.regime).any(|(a, z)| a < q.at && z > p.at))
                .map(|(_, name)| name.as_str())
                .collect();
            (None, seen)
        };
        if beside.is_none() && seen.is_empty() {
            open_since = true;
            continue;
        }
        let kind = |s: &Suspected| [BESIDE_CHANGE, BESIDE_MARGINAL].into_iter().find(|&k| s.why == k);
        match out.last_mut() {
            Some(last) if !open_since && kind(last) == beside => {
                last.upper = b.place(q.at);
                for name in seen {
                    if !last.why.contains(name) {
                        last.why.push_str(&format!(", {name}"));
                    }
                }
            }
            _ => {
                let why = beside.map_or_else(|| format!("seen in {}", seen.join(", ")), str::to_string);
                out.push(Suspected { replicate, lower: b.place(p.at), upper: b.place(q.at), why });
            }
        }
        open_since = false;
    }
    out
}

/// The windows of line `l` inside `regime`: stretches of other regimes with a run of
/// `regime` on both sides, as the places of those two runs (failed runs are passed over).
fn windows<'a>(l: &'a Line, regime: &'a str) -> impl Iterator<Item = (u64, u64)> + 'a {
    let mut last: Option<u64> = None;
    let mut inside = false;
    l.points.iter().filter(|p| p.regime != columns::FAILED).filter_map(move |p| {
        if p.regime == regime {
            let window = last.filter(|_| inside).map(|a| (a, p.at));
            last = Some(p.at);
            inside = false;
            window
        } else {
            inside |= last.is_some();
            None
        }
    })
}

/// The study's own grid: the plan's grid without the boundary axis (its last).
/// boundary.parquet and boundary_summary.parquet of a complete boundary study.
pub fn frames(plan: &Plan, b: &BoundaryPlan, runs: &DataFrame) -> PolarsResult<(DataFrame, DataFrame)> {
    let known = known(runs)?;
    let marginal = marginal(runs)?;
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
    let axis = plan.own_grid().len();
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
    let on_axis = |name: &str| plan.on_boundary_axis(name).into();
    out.push(Column::new(on_axis(columns::LOWER), found.iter().map(|(_, t)| t.lower).collect::<Vec<_>>()));
    out.push(Column::new(on_axis(columns::UPPER), found.iter().map(|(_, t)| t.upper).collect::<Vec<_>>()));
    out.push(Column::new(
        on_axis(columns::CRITICAL),
        found.iter().map(|(_, t)| 0.5 * (t.lower + t.upper)).collect::<Vec<_>>(),
    ));
    out.push(Column::new(
        columns::CONVERGED.into(),
        found.iter().map(|(_, t)| t.converged).collect::<Vec<_>>(),
    ));
    let boundary = DataFrame::new(found.len(), out)?;

    // Suspected windows, per grid point: each line against the other replicates of its
    // grid point and against its own replicate at the neighbouring grid points.
    let own = plan.own_grid();
    let position = |g: u64| plan.grid_indices(g * b.scan.len() as u64)[..own.len()].to_vec();
    let positions: Vec<Vec<u64>> = (0..grid_points).map(position).collect();
    let near = |g: u64, h: u64| {
        let (x, y) = (&positions[g as usize], &positions[h as usize]);
        x.iter().zip(y).map(|(a, b)| a.abs_diff(*b)).sum::<u64>() == 1
    };
    let suspects: Vec<Vec<Suspected>> = (0..grid_points)
        .map(|g| {
            (0..b.replicates)
                .flat_map(|r| {
                    let mut neighbours: Vec<(&Line, String)> = (0..b.replicates)
                        .filter(|&s| s != r)
                        .map(|s| (&lines[(g * b.replicates + s) as usize], format!("replicate {s}")))
                        .collect();
                    neighbours.extend(
                        (0..grid_points)
                            .filter(|&h| near(g, h))
                            .map(|h| (&lines[(h * b.replicates + r) as usize], format!("grid point {h}"))),
                    );
                    suspected(b, &lines[(g * b.replicates + r) as usize], r, &neighbours, &marginal)
                })
                .collect()
        })
        .collect();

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
                // A failed scan run says nothing of the regime: a line never in stick-slip
                // ran everywhere (a line whose runs all failed is in neither count).
                let none = l
                    .scan
                    .iter()
                    .all(|s| s.as_deref().is_some_and(|r| r != STICK_SLIP && r != columns::FAILED));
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
    for (a, (param, _)) in plan.own_grid().iter().enumerate() {
        out.push(param_column(param, values.iter().map(|v| v[a]).collect()));
    }
    for (a, (param, _)) in plan.own_grid().iter().enumerate() {
        let index = (0..grid_points).map(|g| plan.grid_indices(g * b.scan.len() as u64)[a]);
        out.push(index_column(&columns::axis_index(&param.path), index));
    }
    out.push(index_column(columns::REPLICATES, (0..grid_points).map(|_| b.replicates)));
    let critical = plan.on_boundary_axis(columns::CRITICAL);
    out.push(index_column(&stat(&critical, STATISTICS[0]), stats.iter().map(|s| s.n)));
    let getters: [fn(&Stats) -> Option<f64>; 9] = crate::summary::GETTERS;
    for (suffix, get) in STATISTICS[1..].iter().zip(getters) {
        out.push(Column::new(stat(&critical, suffix).into(), stats.iter().map(get).collect::<Vec<_>>()));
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
    out.push(index_column(columns::SUSPECTED_WINDOWS, suspects.iter().map(|s| s.len() as u64)));
    let listed: Vec<Option<String>> = suspects
        .iter()
        .map(|s| {
            (!s.is_empty()).then(|| {
                s.iter()
                    .map(|x| {
                        let short = stickslip_dynamics::short_value;
                        format!(
                            "replicate {}: {} to {} ({})",
                            x.replicate,
                            short(x.lower),
                            short(x.upper),
                            x.why
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("; ")
            })
        })
        .collect();
    out.push(Column::new(columns::SUSPECTED.into(), listed));
    Ok((boundary, DataFrame::new(grid_points as usize, out)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec;

    fn plan(scan: u64, tolerance: f64) -> BoundaryPlan {
        probed(scan, tolerance, 0)
    }

    fn probed(scan: u64, tolerance: f64, probes: u32) -> BoundaryPlan {
        let spec =
            spec::Boundary { axis: "table.speed_rpm".into(), from: 30.0, to: 150.0, scan, tolerance, probes };
        BoundaryPlan::new(&spec, 3, 4).unwrap()
    }

    /// Runs line 5 (grid point 1, replicate 1) of `b` to the end with `regime` of the
    /// axis's value.
    fn settle(b: &BoundaryPlan, regime: impl Fn(f64) -> &'static str) -> (Line, Known) {
        let mut known = Known::new();
        let value =
            |i: u64| if i < b.scan_samples { b.scan[((i / 4) % 13) as usize] } else { b.value(&b.node(i)) };
        loop {
            let next = wanted(b, std::iter::once(5), &known);
            if next.is_empty() {
                break;
            }
            for i in next {
                known.insert(i, regime(value(i)).to_string());
            }
        }
        (line(b, 1, 1, &known), known)
    }

    /// Issue 24, defect 3: a window of stick-slip (84.75 to 88.5 rpm) inside rotation,
    /// in a scan interval whose ends (80, 90) both rotate. Without probes the finder
    /// saw one transition and a critical speed of 78.98; the probes find the window, and
    /// the critical speed is the window's top.
    #[test]
    fn probes_find_a_window_inside_a_scan_interval() {
        let regime = |x: f64| if x < 78.95 || (84.7..88.55).contains(&x) { "stick_slip" } else { "rotating" };
        let (blind, _) = settle(&plan(13, 0.25), regime);
        assert_eq!(blind.transitions.len(), 1, "without probes the window is invisible");
        let b = probed(13, 0.25, 2);
        assert_eq!((b.probes, b.near(), b.depth), (2, 4, 6));
        let (seen, _) = settle(&b, regime);
        let brackets: Vec<(f64, f64)> = seen.transitions.iter().map(|t| (t.lower, t.upper)).collect();
        assert_eq!(seen.transitions.len(), 3, "{brackets:?}");
        for (t, edge) in seen.transitions.iter().zip([78.95, 84.7, 88.55]) {
            assert!(t.lower < edge && edge <= t.upper && t.upper - t.lower <= 0.25, "{t:?}");
            assert!(t.converged);
        }
        // Far fewer runs than a grid at the tolerance (481 per line).
        assert!(seen.runs.len() < 481 / 4, "{} runs", seen.runs.len());
    }

    /// The suspected windows: beside a change (within one scan spacing, merged) and where
    /// a neighbouring line has a window that this one's runs do not see.
    #[test]
    fn unexplored_stretches_beside_a_change_and_windows_seen_next_door_are_suspected() {
        let b = probed(13, 0.25, 2);
        let (plain, _) = settle(&b, |x| if x < 78.95 { "stick_slip" } else { "rotating" });
        let (window, _) =
            settle(&b, |x| if x < 78.95 || (121.0..122.6).contains(&x) { "stick_slip" } else { "rotating" });
        let found = suspected(&b, &plain, 1, &[(&window, "replicate 0".to_string())], &HashSet::new());
        let beside: Vec<(f64, f64)> =
            found.iter().filter(|s| s.why == "beside a change").map(|s| (s.lower, s.upper)).collect();
        // Within one spacing (10 rpm) of the bracket near 79: from 67.5 (a probe) up to
        // the bracket, and from it to 90; nothing further away.
        assert!(beside.iter().all(|&(lo, hi)| lo >= 67.5 && hi <= 90.0), "{beside:?}");
        assert!(beside.iter().any(|&(lo, hi)| lo < 78.95 && hi > 75.0), "{beside:?}");
        let seen: Vec<&Suspected> =
            found.iter().filter(|s| s.why.starts_with("seen in replicate 0")).collect();
        assert_eq!(seen.len(), 1, "{found:?}");
        assert!(seen[0].lower <= 121.0 && seen[0].upper >= 122.6, "{:?}", seen[0]);
        // The line with the window suspects nothing of the plain one.
        let other = suspected(&b, &window, 0, &[(&plain, "replicate 1".to_string())], &HashSet::new());
        assert!(other.iter().all(|s| s.why == "beside a change"), "{other:?}");
    }

    /// Issue 24, defect 3's remainder: a line that rotates everywhere it ran, with one
    /// marginal run (at 40 rpm, a scan point): the stretches within one scan spacing of
    /// it are suspected, and nothing further away; without it, nothing is.
    #[test]
    fn stretches_beside_a_marginal_run_are_suspected() {
        let b = probed(13, 0.25, 2);
        let (line, _) = settle(&b, |_| "rotating");
        assert!(suspected(&b, &line, 1, &[], &HashSet::new()).is_empty());
        // Scan point 1 (40 rpm) of the line, by the plan's own index; the line's point
        // there carries that run.
        let at_40 = b.scan_index(1, 1, 1);
        assert_eq!(line.points.iter().find(|p| b.place(p.at) == 40.0).unwrap().sample, at_40);
        let found = suspected(&b, &line, 1, &[], &HashSet::from([at_40]));
        assert_eq!(found.len(), 1, "{found:?}");
        let s = &found[0];
        assert_eq!(s.why, "beside a marginal run");
        assert!(s.lower < 40.0 && s.upper > 40.0, "{s:?}");
        assert!(s.lower >= 30.0 && s.upper <= 50.0, "within one spacing (10 rpm): {s:?}");
        // What counts as marginal.
        assert!(marginal_regime("stick_slip", 1.0, 0.2) && marginal_regime("stick_slip", 2.0, 0.3));
        assert!(!marginal_regime("stick_slip", 3.0, 0.3));
        assert!(marginal_regime("rotating", 0.0, 0.01) && !marginal_regime("rotating", 0.0, 0.0));
        assert!(!marginal_regime("stuck", 0.0, 1.0) && !marginal_regime("failed", 0.0, 0.0));
    }

    /// Probes deeper than the bisection probe to its depth; the default is no error
    /// where the bisection is shallow (a fine scan, or a wide tolerance).
    #[test]
    fn probes_deeper_than_the_bisection_probe_to_its_depth() {
        let at = |scan: u64, tolerance: f64, probes: u32| {
            let spec = spec::Boundary {
                axis: "table.speed_rpm".into(),
                from: 30.0,
                to: 150.0,
                scan,
                tolerance,
                probes,
            };
            let b = BoundaryPlan::new(&spec, 1, 1).unwrap();
            (b.depth, b.probes)
        };
        assert_eq!(at(13, 0.25, 7), (6, 6));
        assert_eq!(at(61, 1.0, 2), (1, 1));
        assert_eq!(at(121, 1.0, 2), (0, 0));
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
        let (l, _) = settle(&b, |x| if x < 71.3 { "stick_slip" } else { "rotating" });
        assert_eq!(l.transitions.len(), 1);
        let t = &l.transitions[0];
        assert!(t.lower < 71.3 && 71.3 <= t.upper && t.upper - t.lower <= 0.25, "{t:?}");
        assert_eq!((t.from.as_str(), t.to.as_str(), t.converged), ("stick_slip", "rotating", true));
        assert_eq!(l.runs.len(), 13 + 6, "the scan and one bisection per depth");
    }
}
