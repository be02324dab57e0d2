//! The plan of the boundary finder (docs/study.md section 1): its scan, its bisection
//! depth and probes, and the index arithmetic of its runs: a complete binary tree of
//! nodes over each scan interval of each line, every run a pure function of its index.
//! What the runs find is `boundary`'s.

use crate::error::StudyError;
use crate::spec;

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
    /// Depths of the tree probed in scan intervals whose ends agree (0: none).
    pub probes: u32,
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
        Ok(BoundaryPlan {
            scan,
            tolerance: spec.tolerance,
            depth,
            scan_samples,
            lines,
            replicates,
            // Deeper than the bisection there is nothing to probe.
            probes: spec.probes.min(depth),
        })
    }

    fn tree(&self) -> u64 {
        (1u64 << self.depth) - 1
    }

    /// Scan intervals per line.
    pub fn intervals(&self) -> u64 {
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

    /// How many depths are probed in a scan interval that changes regime: two more than
    /// `probes` (none without probes), at most the bisection depth.
    pub fn near(&self) -> u32 {
        if self.probes == 0 { 0 } else { (self.probes + 2).min(self.depth) }
    }

    /// The value of the boundary axis at `at` units of spacing / 2^depth from `from`
    /// (exact at scan points and nodes).
    pub fn place(&self, at: u64) -> f64 {
        let unit = 1u64 << self.depth;
        let (k, rest) = (at / unit, at % unit);
        if rest == 0 {
            return self.scan[k as usize];
        }
        let depth = self.depth - rest.trailing_zeros();
        let position = rest >> (self.depth - depth + 1);
        self.value(&Node { grid_point: 0, replicate: 0, interval: k, depth, position })
    }

    /// The value of the boundary axis at a node.
    pub fn value(&self, node: &Node) -> f64 {
        let (a, b) = (self.scan[node.interval as usize], self.scan[node.interval as usize + 1]);
        a + (b - a) * (2 * node.position + 1) as f64 / (1u64 << node.depth) as f64
    }

    /// Its counts, for the words of those that describe it.
    pub fn counts(&self) -> LineCounts {
        let (fewest_runs, most_runs) = self.runs_per_line();
        LineCounts {
            lines: self.lines,
            replicates: self.replicates,
            scan_points: self.scan.len() as u64,
            fewest_runs,
            most_runs,
        }
    }

    /// The runs one line takes: at least its scan and the probes of every interval
    /// (those whose ends agree take no more), at most every node of its tree.
    pub fn runs_per_line(&self) -> (u64, u64) {
        let scan = self.scan.len() as u64;
        let probes = self.probes.min(self.depth);
        (scan + self.intervals() * ((1u64 << probes) - 1), scan + self.intervals() * self.tree())
    }

    /// The runs a grid at the same tolerance would take: (to - from) / tolerance + 1
    /// points per line.
    pub fn grid_equivalent(&self, lines: u64) -> u64 {
        let span = self.scan[self.scan.len() - 1] - self.scan[0];
        ((span / self.tolerance).ceil() as u64 + 1).saturating_mul(lines)
    }
}

/// A boundary study's counts ([`crate::Plan::boundary_counts`]): its lines (grid points
/// times replicates) and the runs each takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LineCounts {
    /// Lines: one per grid point of the study's own grid and replicate.
    pub lines: u64,
    /// Replicates per grid point.
    pub replicates: u64,
    /// Points of the scan.
    pub scan_points: u64,
    /// The fewest runs a line takes: its scan and every interval's probes.
    pub fewest_runs: u64,
    /// The most runs a line takes: every node of its tree.
    pub most_runs: u64,
}
