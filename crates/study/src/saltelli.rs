//! Saltelli's design of a `sensitivity` study (docs/study.md section 1): base matrices
//! A and B from one Sobol' sequence, shifted, and the matrices AB_i between them; the
//! random design that `sensitivity::sensitivity_frame` reads Sobol' indices from.

use rand::RngExt;

use crate::dist::{Sampler, drawn};
use crate::error::StudyError;
use crate::params::Base;
use crate::params::Param;
use crate::rng::stream;
use crate::sobol::{self, Sobol};
use crate::spec::Study;

/// Where a run sits in Saltelli's design: base matrix A, B, or AB_i (A with column i
/// taken from B).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Block {
    /// A row of A.
    A,
    /// A row of B.
    B,
    /// A row of AB_i.
    Ab(usize),
}

impl Block {
    /// The name in runs.parquet's `design_block`: "A", "B" or "AB".
    pub fn as_str(self) -> &'static str {
        match self {
            Block::A => "A",
            Block::B => "B",
            Block::Ab(_) => "AB",
        }
    }
}

/// Saltelli's design of a `sensitivity` study: base matrices A and B of N rows from one
/// Sobol' sequence of dimension 2d (A its first d coordinates, B its last d), shifted
/// modulo 1 by a seeded uniform vector (Cranley-Patterson), and AB_i for each
/// parameter. Replicate r of a grid point is row r / (d + 2) of block r % (d + 2), in
/// the order A, AB_0, ..., AB_(d-1), B: SALib's order, so a model output read in sample
/// order is what SALib's `sobol.analyze` takes.
#[derive(Clone, Debug)]
pub struct Saltelli {
    /// N, rows of each base matrix.
    pub rows: u64,
    /// Bootstrap resamples for the intervals.
    pub bootstrap: u64,
    /// Confidence of the intervals.
    pub confidence: f64,
    /// Metrics analysed.
    pub metrics: Vec<String>,
    /// The study's seed (the shift's stream and the bootstrap's).
    pub seed: u64,
    shift: Vec<f64>,
    sobol: Sobol,
}

/// The stream of the design's random shift (never a Monte Carlo replicate's or a Latin
/// hypercube dimension's).
const SHIFT_STREAM: u64 = u64::MAX / 2;

impl Saltelli {
    /// Parameters of the design.
    pub fn dimensions(&self) -> usize {
        self.shift.len() / 2
    }

    /// (block, row) of replicate `r`.
    pub fn position(&self, r: u64) -> (Block, u64) {
        let per_row = self.dimensions() as u64 + 2;
        let (row, k) = (r / per_row, (r % per_row) as usize);
        let block = match k {
            0 => Block::A,
            k if k == self.dimensions() + 1 => Block::B,
            k => Block::Ab(k - 1),
        };
        (block, row)
    }

    /// The unit-cube point of replicate `r`.
    pub fn point(&self, r: u64) -> Vec<f64> {
        let d = self.dimensions();
        let (block, row) = self.position(r);
        let coordinate = |j: usize| (self.sobol.coordinate(row, j) + self.shift[j]).fract();
        (0..d)
            .map(|i| match block {
                Block::A => coordinate(i),
                Block::B => coordinate(d + i),
                Block::Ab(c) if c == i => coordinate(d + i),
                Block::Ab(_) => coordinate(i),
            })
            .collect()
    }
}

/// Most parameters a sensitivity study takes: the Sobol' sequence has 2d dimensions.
pub const MAX_SENSITIVITY_PARAMETERS: usize = sobol::MAX_DIMENSIONS / 2;

/// Most bootstrap resamples.
pub const MAX_BOOTSTRAP: u64 = 1_000_000;

/// A checked Saltelli design: the parameters, their distributions, the runs per grid
/// point (N (d + 2)) and the design.
type Checked = (Vec<Param>, Vec<Sampler>, u64, Saltelli);

/// The checked Saltelli design of a `sensitivity` section.
pub fn plan(study: &Study, base: &Base, s: &crate::spec::Sensitivity) -> Result<Checked, StudyError> {
    if s.samples < 2 || !s.samples.is_power_of_two() || s.samples > sobol::MAX_POINTS {
        let below = if s.samples < 2 { 2 } else { 1u64 << (63 - s.samples.leading_zeros()) };
        return Err(StudyError::invalid(
            "sensitivity.samples",
            format!(
                "the base matrices need a power of two from 2 to 2^32 rows, got {}; use {} or {}",
                s.samples,
                below,
                below * 2
            ),
        ));
    }
    if s.bootstrap == 0 || s.bootstrap > MAX_BOOTSTRAP {
        return Err(StudyError::invalid(
            "sensitivity.bootstrap",
            format!("must be between 1 and {MAX_BOOTSTRAP}, got {}", s.bootstrap),
        ));
    }
    if !(s.confidence > 0.0 && s.confidence < 1.0) {
        return Err(StudyError::invalid(
            "sensitivity.confidence",
            format!("must lie strictly between 0 and 1, got {}", s.confidence),
        ));
    }
    let d = s.parameters.len();
    if d == 0 || d > MAX_SENSITIVITY_PARAMETERS {
        return Err(StudyError::invalid(
            "sensitivity.parameters",
            format!("give 1 to {MAX_SENSITIVITY_PARAMETERS} parameters, got {d}"),
        ));
    }
    if s.metrics.is_empty() {
        return Err(StudyError::invalid("sensitivity.metrics", "give at least one metric to analyse"));
    }
    for (i, m) in s.metrics.iter().enumerate() {
        if !crate::columns::sensitivity_metrics().any(|name| name == m) {
            let hint = crate::words::nearest(m, crate::columns::sensitivity_metrics())
                .map_or(String::new(), |n| format!("did you mean `{n}`? "));
            return Err(StudyError::invalid(
                format!("sensitivity.metrics.{i}"),
                format!(
                    "`{m}` is not a metric; {hint}(allowed: {})",
                    crate::columns::sensitivity_metrics().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        if s.metrics[..i].contains(m) {
            return Err(StudyError::invalid(
                format!("sensitivity.metrics.{i}"),
                format!("`{m}` is given twice"),
            ));
        }
    }
    if !s.correlation.is_empty() {
        return Err(StudyError::invalid(
            "sensitivity.correlation",
            "Sobol' indices assume independent inputs, so a sensitivity study cannot correlate them; \
             study correlated inputs with `random` and `random.correlation`",
        ));
    }
    let params = drawn(study, base, &s.parameters, "sensitivity.parameters")?;
    let samples = s.samples.checked_mul(d as u64 + 2).ok_or_else(|| {
        StudyError::invalid("sensitivity.samples", "the design has more runs than can be counted")
    })?;
    let mut rng = stream(s.seed, SHIFT_STREAM);
    let shift = (0..2 * d).map(|_| rng.random::<f64>()).collect();
    let saltelli = Saltelli {
        rows: s.samples,
        bootstrap: s.bootstrap,
        confidence: s.confidence,
        metrics: s.metrics.clone(),
        seed: s.seed,
        shift,
        sobol: Sobol::new(2 * d),
    };
    let (params, samplers) = params.into_iter().unzip();
    Ok((params, samplers, samples, saltelli))
}
