//! Expansion of a study into samples (docs/study.md section 1): the grid's full factorial
//! product crossed with the random design. Sample index = grid_point * replicates +
//! replicate; a sample's values depend only on the study and its index.

use rand::rngs::Xoshiro256PlusPlus;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use stickslip_dynamics::{Model, Simulation};

use crate::boundary::{BoundaryPlan, Node};
use crate::dist::Sampler;
use crate::error::StudyError;
use crate::params::{Base, Param};
use crate::sobol::{self, Sobol};
use crate::spec::{Axis, Method, Study};

/// Most values of a Latin hypercube (samples times parameters), which is drawn whole.
pub const MAX_HYPERCUBE_VALUES: u64 = 1 << 25;

/// A grid of up to this many points is checked point by point before it runs; a
/// larger one value by value (docs/study.md, limits).
pub const MAX_CHECKED_POINTS: u64 = 100_000;

/// Most points a kept time series may have.
pub const MAX_SERIES_POINTS: u64 = 20_000_000;

/// Most values one grid axis may have.
pub const MAX_AXIS_VALUES: u64 = 1_000_000;

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of stream `stream` of `seed`: independent of every other stream and of
/// the order in which streams are used.
pub fn stream(seed: u64, stream: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(splitmix(seed ^ splitmix(stream)))
}

/// The values of one grid axis, checked (`path` is where the axis was written).
pub fn axis_values(axis: &Axis, path: &str) -> Result<Vec<f64>, StudyError> {
    let finite = |x: f64, field: &str| {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(StudyError::invalid(format!("{path}.{field}"), format!("must be a finite number, got {x}")))
        }
    };
    let values = match axis {
        // A choice field's values are the indices of its names.
        Axis::Choices(names) => (0..names.len()).map(|i| i as f64).collect(),
        Axis::List(values) => {
            if values.is_empty() {
                return Err(StudyError::invalid(path, "an empty list: give at least one value"));
            }
            values.clone()
        }
        Axis::Steps(a) => {
            let (from, to) = (finite(a.from, "from")?, finite(a.to, "to")?);
            if a.steps == 0 || a.steps > MAX_AXIS_VALUES {
                return Err(StudyError::invalid(
                    format!("{path}.steps"),
                    format!("must be between 1 and {MAX_AXIS_VALUES}, got {}", a.steps),
                ));
            }
            if a.steps == 1 {
                vec![from]
            } else {
                let n = a.steps - 1;
                (0..=n).map(|i| if i == n { to } else { from + (to - from) * i as f64 / n as f64 }).collect()
            }
        }
        Axis::Step(a) => {
            let (from, to, step) = (finite(a.from, "from")?, finite(a.to, "to")?, finite(a.step, "step")?);
            if step == 0.0 || (to - from) * step < 0.0 {
                return Err(StudyError::invalid(
                    format!("{path}.step"),
                    format!("must lead from `from` ({from}) towards `to` ({to}), got {step}"),
                ));
            }
            // Counted in f64 first: a tiny step's count saturates a u64 (and wrapped to 0).
            let intervals = ((to - from) / step + 1e-9).floor();
            if intervals >= MAX_AXIS_VALUES as f64 {
                let count = if intervals < 1e15 {
                    (intervals as u64 + 1).to_string()
                } else {
                    format!("{:.3e}", intervals + 1.0)
                };
                return Err(StudyError::invalid(
                    format!("{path}.step"),
                    format!("gives {count} values; at most {MAX_AXIS_VALUES} are allowed"),
                ));
            }
            let count = intervals as u64 + 1;
            (0..count).map(|i| from + step * i as f64).collect()
        }
    };
    if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
        return Err(StudyError::invalid(path, format!("values must be finite, got {bad}")));
    }
    Ok(values)
}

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

/// The random part of a plan.
#[derive(Clone, Debug)]
pub struct RandomPlan {
    /// Parameters and their distributions, in file order.
    pub params: Vec<(Param, Sampler)>,
    /// Design method.
    pub method: Method,
    /// The study's seed.
    pub seed: u64,
    /// Points of the design.
    pub samples: u64,
    /// The Latin hypercube, drawn once: `samples` rows of unit-cube coordinates.
    lhs: Vec<f64>,
    /// A Sobol' design's generator and its random digital shift, one word per
    /// coordinate, drawn from the seed ([`digital_shift`]).
    sobol: Option<(Sobol, Vec<u32>)>,
    /// Saltelli's design, for a `sensitivity` study (then `samples` is N (d + 2)).
    pub saltelli: Option<Saltelli>,
}

impl RandomPlan {
    /// Unit-cube point of `replicate`: one coordinate per parameter.
    pub fn unit_point(&self, replicate: u64) -> Vec<f64> {
        if let Some(saltelli) = &self.saltelli {
            return saltelli.point(replicate);
        }
        let d = self.params.len();
        match self.method {
            Method::MonteCarlo => {
                let mut rng = stream(self.seed, replicate);
                (0..d).map(|_| rng.random::<f64>()).collect()
            }
            Method::LatinHypercube => self.lhs[replicate as usize * d..(replicate as usize + 1) * d].to_vec(),
            Method::Sobol => {
                let (s, shift) = self.sobol.as_ref().expect("a Sobol' plan has its generator");
                (0..d).map(|j| s.shifted(replicate, j, shift[j])).collect()
            }
        }
    }
}

/// The random digital shift of a Sobol' design of `d` coordinates: one 32-bit word per
/// coordinate, from a stream of `seed` no other design draws from.
pub fn digital_shift(seed: u64, d: usize) -> Vec<u32> {
    let mut rng = stream(seed, u64::MAX / 2);
    (0..d).map(|_| rng.random::<u32>()).collect()
}

/// Latin hypercube of `n` points in `d` dimensions: in every dimension, exactly one
/// point in each of the n strata [k/n, (k+1)/n), at a uniform position within it.
pub fn latin_hypercube(n: u64, d: usize, seed: u64) -> Vec<f64> {
    let n_us = n as usize;
    let mut out = vec![0.0; n_us * d];
    for j in 0..d {
        // Streams from u64::MAX downwards: never those of Monte Carlo replicates.
        let mut rng = stream(seed, u64::MAX - j as u64);
        let mut strata: Vec<u64> = (0..n).collect();
        strata.shuffle(&mut rng);
        for (r, &k) in strata.iter().enumerate() {
            out[r * d + j] = (k as f64 + rng.random::<f64>()) / n as f64;
        }
    }
    out
}

/// The drawn parameters of `parameters` (written under `at`), checked: each resolves,
/// is not an integer field and is not also a grid axis.
fn drawn(
    study: &Study,
    base: &Base,
    parameters: &crate::spec::OrderedMap<crate::spec::Distribution>,
    at: &str,
) -> Result<Vec<(Param, Sampler)>, StudyError> {
    let mut params = Vec::new();
    for (path, dist) in parameters.iter() {
        let here = format!("{at}.{path}");
        if study.grid.iter().any(|(g, _)| g == path) {
            return Err(StudyError::invalid(
                here,
                format!("`{path}` is also a grid axis; vary it in one place only"),
            ));
        }
        let param = base.resolve(path, at)?;
        if param.integer {
            return Err(StudyError::invalid(
                here,
                format!(
                    "`{path}` is an integer field and cannot be drawn from a distribution; put it in `grid`"
                ),
            ));
        }
        params.push((param, dist.sampler(&here)?));
    }
    Ok(params)
}

/// Most parameters a sensitivity study takes: the Sobol' sequence has 2d dimensions.
pub const MAX_SENSITIVITY_PARAMETERS: usize = sobol::MAX_DIMENSIONS / 2;

/// Most bootstrap resamples.
pub const MAX_BOOTSTRAP: u64 = 1_000_000;

/// The checked Saltelli design of a `sensitivity` section, as a random plan.
fn saltelli_plan(study: &Study, base: &Base, s: &crate::spec::Sensitivity) -> Result<RandomPlan, StudyError> {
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
            let hint = crate::spec::nearest(m, crate::columns::sensitivity_metrics())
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
    Ok(RandomPlan {
        params,
        method: Method::Sobol,
        seed: s.seed,
        samples,
        lhs: Vec::new(),
        sobol: None,
        saltelli: Some(saltelli),
    })
}

/// A study expanded and checked: everything needed to build any sample from its index.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The study as read.
    pub study: Study,
    base: Base,
    /// Grid axes, in file order (the first varies slowest), with their values.
    pub grid: Vec<(Param, Vec<f64>)>,
    /// The random design, if any.
    pub random: Option<RandomPlan>,
    /// Number of grid points (1 without a grid).
    pub grid_points: u64,
    /// Replicates per grid point (1 without a random design).
    pub replicates: u64,
    /// Samples whose time series is kept.
    pub timeseries: Vec<u64>,
    /// Keep every n-th step of those series.
    pub every: u64,
    /// The boundary finder, if any: its axis is the grid's last (the scan), and its
    /// bisection runs have indices from [`Plan::samples`] on.
    pub boundary: Option<BoundaryPlan>,
}

fn prefixed(prefix: &str, e: stickslip_dynamics::InvalidInput) -> StudyError {
    StudyError::invalid(format!("{prefix}.{}", e.path), e.message)
}

impl Plan {
    /// Checks the whole study and expands it. Every error names the field by its path.
    pub fn new(study: Study) -> Result<Plan, StudyError> {
        // The name is a directory under results/: one plain component, nothing that
        // leads elsewhere (`../../x` once wrote outside results/).
        let name = &study.name;
        if name.is_empty() || name == "." || name == ".." || name.contains(['/', '\\', '\0']) {
            return Err(StudyError::invalid(
                "name",
                format!("must be a plain directory name (no path separator, not `.` or `..`), got `{name}`"),
            ));
        }
        if let Some(dir) = &study.output.dir
            && (dir.trim().is_empty() || std::path::Path::new(dir).parent().is_none())
        {
            return Err(StudyError::invalid(
                "output.dir",
                format!("`{dir}` is no directory of its own: give one that stickslip may fill"),
            ));
        }
        study.model.validate().map_err(|e| prefixed("model", e))?;
        study.simulation.validate_for(&study.model).map_err(|e| prefixed("simulation", e))?;
        let base = Base::new(&study.model, &study.simulation);

        let mut grid = Vec::new();
        let mut grid_points: u64 = 1;
        for (path, axis) in study.grid.iter() {
            let at = format!("grid.{path}");
            let param = match axis {
                Axis::Choices(names) => base.resolve_choice(path, "grid", names)?,
                _ => base.resolve(path, "grid")?,
            };
            let values = axis_values(axis, &at)?;
            if param.boolean {
                if let Some(bad) = values.iter().find(|v| **v != 0.0 && **v != 1.0) {
                    return Err(StudyError::invalid(
                        at,
                        format!("`{path}` is a boolean: give 0 (false) or 1 (true), got {bad}"),
                    ));
                }
            } else if param.integer
                && let Some(bad) = values.iter().find(|v| v.fract() != 0.0 || **v < 0.0)
            {
                return Err(StudyError::invalid(at, format!("`{path}` is an integer field; got {bad}")));
            }
            grid_points = grid_points
                .checked_mul(values.len() as u64)
                .ok_or_else(|| StudyError::invalid("grid", "the grid has more points than can be counted"))?;
            grid.push((param, values));
        }

        let random = match &study.random {
            None => None,
            Some(r) => {
                if r.samples == 0 {
                    return Err(StudyError::invalid("random.samples", "must be at least 1, got 0"));
                }
                if r.method == Method::Sobol && !r.samples.is_power_of_two() {
                    let below = 1u64 << (63 - r.samples.leading_zeros());
                    return Err(StudyError::invalid(
                        "random.samples",
                        format!(
                            "Sobol' needs a power of two, got {}; use {} or {}",
                            r.samples,
                            below,
                            below * 2
                        ),
                    ));
                }
                // The Latin hypercube is drawn whole, before any sample runs.
                if r.method == Method::LatinHypercube
                    && r.samples.saturating_mul(r.parameters.len().max(1) as u64) > MAX_HYPERCUBE_VALUES
                {
                    return Err(StudyError::invalid(
                        "random.samples",
                        format!(
                            "a Latin hypercube of {} samples in {} dimensions holds more than {MAX_HYPERCUBE_VALUES} \
                             values (its memory is drawn at once); use monte_carlo or sobol",
                            r.samples,
                            r.parameters.len()
                        ),
                    ));
                }
                if r.method == Method::Sobol && r.samples > sobol::MAX_POINTS {
                    return Err(StudyError::invalid(
                        "random.samples",
                        format!("Sobol' allows at most {} points", sobol::MAX_POINTS),
                    ));
                }
                if r.parameters.is_empty() {
                    return Err(StudyError::invalid(
                        "random.parameters",
                        "give at least one parameter to draw",
                    ));
                }
                if r.method == Method::Sobol && r.parameters.len() > sobol::MAX_DIMENSIONS {
                    return Err(StudyError::invalid(
                        "random.parameters",
                        format!(
                            "Sobol' supports at most {} parameters, got {}",
                            sobol::MAX_DIMENSIONS,
                            r.parameters.len()
                        ),
                    ));
                }
                let params = drawn(&study, &base, &r.parameters, "random.parameters")?;
                let lhs = if r.method == Method::LatinHypercube {
                    latin_hypercube(r.samples, params.len(), r.seed)
                } else {
                    Vec::new()
                };
                let sobol = (r.method == Method::Sobol)
                    .then(|| (Sobol::new(params.len()), digital_shift(r.seed, params.len())));
                Some(RandomPlan {
                    params,
                    method: r.method,
                    seed: r.seed,
                    samples: r.samples,
                    lhs,
                    sobol,
                    saltelli: None,
                })
            }
        };
        let random = match (&study.sensitivity, random) {
            (None, random) => random,
            (Some(_), Some(_)) => {
                return Err(StudyError::invalid(
                    "sensitivity",
                    "a study has either `random` or `sensitivity`, not both (the sensitivity design is itself random)",
                ));
            }
            (Some(sens), None) => Some(saltelli_plan(&study, &base, sens)?),
        };
        // One field varied in two places (or spelled two ways) would be set twice, and its
        // column would report values that were not simulated.
        let all: Vec<(&str, &Param)> = grid
            .iter()
            .map(|(p, _)| ("grid", p))
            .chain(random.iter().flat_map(|r| {
                let at = if r.saltelli.is_some() { "sensitivity.parameters" } else { "random.parameters" };
                r.params.iter().map(move |(p, _)| (at, p))
            }))
            .collect();
        for (i, (at, p)) in all.iter().enumerate() {
            if let Some((first_at, first)) = all[..i].iter().find(|(_, q)| q.same_field(p)) {
                return Err(StudyError::invalid(
                    format!("{at}.{}", p.path),
                    format!(
                        "names the same field as `{}` in {first_at}; vary each field in one place, spelled once",
                        first.path
                    ),
                ));
            }
        }
        let replicates = random.as_ref().map_or(1, |r| r.samples);
        if let Some(c) = &study.convergence {
            crate::convergence::check(c, &study, replicates)?;
        }
        let boundary = match &study.boundary {
            None => None,
            Some(spec) => {
                if study.sensitivity.is_some() {
                    return Err(StudyError::invalid(
                        "boundary",
                        "a study has either `sensitivity` or `boundary`, not both",
                    ));
                }
                let at = format!("boundary.axis.{}", spec.axis);
                let param = base.resolve(&spec.axis, "boundary.axis")?;
                if param.boolean || param.integer {
                    return Err(StudyError::invalid(
                        at,
                        format!("`{}` is not a continuous parameter: bisection needs one", spec.axis),
                    ));
                }
                if let Some((first_at, first)) = all.iter().find(|(_, q)| q.same_field(&param)) {
                    return Err(StudyError::invalid(
                        at,
                        format!(
                            "names the same field as `{}` in {first_at}; the boundary axis is searched, not also varied",
                            first.path
                        ),
                    ));
                }
                let b = BoundaryPlan::new(spec, grid_points, replicates)?;
                grid_points = grid_points.checked_mul(b.scan.len() as u64).ok_or_else(|| {
                    StudyError::invalid("boundary.scan", "the scan has more points than can be counted")
                })?;
                grid.push((param, b.scan.clone()));
                Some(b)
            }
        };
        let total = grid_points.checked_mul(replicates).ok_or_else(|| {
            StudyError::invalid("random.samples", "the study has more samples than can be counted")
        })?;

        let (timeseries, every) = match &study.output.timeseries {
            None => (Vec::new(), 1),
            Some(t) => {
                if t.every == 0 {
                    return Err(StudyError::invalid("output.timeseries.every", "must be at least 1, got 0"));
                }
                let points = study.simulation.steps() / t.every + 1;
                if !t.samples.is_empty() && points > MAX_SERIES_POINTS {
                    return Err(StudyError::invalid(
                        "output.timeseries.every",
                        format!(
                            "keeps {points} points of each time series; at most {MAX_SERIES_POINTS} are allowed \
                             (a series is held in memory): keep every {}-th step or fewer",
                            study.simulation.steps() / MAX_SERIES_POINTS + 1
                        ),
                    ));
                }
                if let Some(bad) = t.samples.iter().find(|&&i| i >= total) {
                    return Err(StudyError::invalid(
                        "output.timeseries.samples",
                        format!("sample {bad} does not exist: the study has samples 0 to {}", total - 1),
                    ));
                }
                let mut s = t.samples.clone();
                s.sort_unstable();
                s.dedup();
                (s, t.every)
            }
        };

        let plan = Plan { study, base, grid, random, grid_points, replicates, timeseries, every, boundary };
        // Every grid point must be a valid model (random draws that are not are failed
        // rows). A grid of up to MAX_CHECKED_POINTS points is checked point by point;
        // a larger one value by value: every value of each axis with the other axes at
        // their first value (a point that only a combination makes invalid is then a
        // failed row when it runs), so that `validate` of 10^12 points answers at once.
        let checked: Vec<u64> = if plan.grid_points <= MAX_CHECKED_POINTS {
            (0..plan.grid_points).collect()
        } else {
            let mut points = Vec::new();
            let mut stride = 1u64;
            for (_, axis) in plan.grid.iter().rev() {
                points.extend((0..axis.len() as u64).map(|i| i * stride));
                stride *= axis.len() as u64;
            }
            points.sort_unstable();
            points.dedup();
            points
        };
        for g in checked {
            let values = plan.grid_values(g);
            let (model, sim) = plan
                .base
                .instantiate(plan.grid.iter().map(|(p, _)| p).zip(values.iter().copied()))
                .map_err(|e| StudyError::invalid("grid", e))?;
            let check = model.validate().and_then(|_| sim.validate_for(&model));
            if let Err(e) = check {
                let point: Vec<String> =
                    plan.grid.iter().zip(&values).map(|((p, _), v)| format!("{} = {v}", p.path)).collect();
                return Err(StudyError::invalid(
                    "grid",
                    format!("grid point {g} ({}) is not a valid model: {e}", point.join(", ")),
                ));
            }
        }
        Ok(plan)
    }

    /// Number of samples known before any runs: every sample, or a boundary study's
    /// scan (its bisections come after, from this index on).
    pub fn samples(&self) -> u64 {
        self.grid_points * self.replicates
    }

    /// Steps each sample simulates (of the base simulation; a grid over `simulation.*`
    /// changes it per point).
    pub fn steps_per_sample(&self) -> u64 {
        self.study.simulation.steps()
    }

    /// The varied parameters, grid first then random, in file order.
    pub fn params(&self) -> Vec<&Param> {
        let grid = self.grid.iter().map(|(p, _)| p);
        let random = self.random.iter().flat_map(|r| r.params.iter().map(|(p, _)| p));
        grid.chain(random).collect()
    }

    /// The grid values of grid point `g`, one per axis.
    pub fn grid_values(&self, g: u64) -> Vec<f64> {
        self.grid_indices(g).iter().zip(&self.grid).map(|(&i, (_, axis))| axis[i as usize]).collect()
    }

    /// Where grid point `g` sits on each grid axis: the index of its value among the
    /// axis's values (the last axis varies fastest).
    pub fn grid_indices(&self, g: u64) -> Vec<u64> {
        let mut rest = g;
        let mut indices = vec![0; self.grid.len()];
        for (a, (_, axis)) in self.grid.iter().enumerate().rev() {
            let n = axis.len() as u64;
            indices[a] = rest % n;
            rest /= n;
        }
        indices
    }

    /// (grid point, replicate) of sample `index`.
    /// A bisection run's grid point is the scan cell it refines (its lower scan point).
    pub fn split(&self, index: u64) -> (u64, u64) {
        match self.bisection(index) {
            Some((b, node)) => (node.grid_point * b.scan.len() as u64 + node.interval, node.replicate),
            None => (index / self.replicates, index % self.replicates),
        }
    }

    /// The boundary finder and the node of bisection run `index`, if it is one.
    fn bisection(&self, index: u64) -> Option<(&BoundaryPlan, Node)> {
        let b = self.boundary.as_ref()?;
        (index >= self.samples()).then(|| (b, b.node(index)))
    }

    /// The stage of sample `index` in a boundary study (`scan` or `bisect`).
    pub fn stage(&self, index: u64) -> Option<&'static str> {
        self.boundary.as_ref()?;
        Some(if index < self.samples() { crate::columns::SCAN } else { crate::columns::BISECT })
    }

    /// The unit a shard takes whole: the sample itself, or in a boundary study its line
    /// (the scan and bisections of one grid point and replicate).
    pub fn line(&self, index: u64) -> u64 {
        self.boundary.as_ref().map_or(index, |b| b.line(index))
    }

    /// Whether sample `index` belongs to `shard` (every sample without one).
    pub fn in_shard(&self, shard: Option<crate::identity::Shard>, index: u64) -> bool {
        shard.is_none_or(|s| s.holds(self.line(index)))
    }

    /// The values of every varied parameter for sample `index`, in [`Plan::params`] order.
    pub fn values(&self, index: u64) -> Vec<f64> {
        let (g, r) = self.split(index);
        let mut values = self.grid_values(g);
        if let Some((b, node)) = self.bisection(index) {
            *values.last_mut().expect("the boundary axis is a grid axis") = b.value(&node);
        }
        if let Some(random) = &self.random {
            let u = random.unit_point(r);
            values.extend(random.params.iter().zip(u).map(|((_, s), u)| s.quantile(u)));
        }
        values
    }

    /// The model and simulation for `values` (in [`Plan::params`] order), or why they
    /// do not make one.
    pub fn model_for(&self, values: &[f64]) -> Result<(Model, Simulation), String> {
        self.base.instantiate(self.params().into_iter().zip(values.iter().copied()))
    }

    /// The model and simulation of sample `index`, or why the drawn values do not make one.
    pub fn sample(&self, index: u64) -> Result<(Model, Simulation), String> {
        self.model_for(&self.values(index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Result<Plan, StudyError> {
        Plan::new(Study::from_json(text).unwrap())
    }

    #[test]
    fn axes_expand_inclusively() {
        let s = |text: &str| axis_values(&serde_json::from_str(text).unwrap(), "grid.x").unwrap();
        assert_eq!(s(r#"{"from": 30, "to": 150, "steps": 5}"#), vec![30.0, 60.0, 90.0, 120.0, 150.0]);
        assert_eq!(s(r#"{"from": 0, "to": 1, "step": 0.25}"#), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(s(r#"{"from": 1, "to": 0, "step": -0.5}"#), vec![1.0, 0.5, 0.0]);
        assert_eq!(s("[3, 1, 2]"), vec![3.0, 1.0, 2.0]);
        let bad =
            |text: &str| axis_values(&serde_json::from_str(text).unwrap(), "grid.x").unwrap_err().to_string();
        assert!(bad(r#"{"from": 2, "to": 1, "step": 0.5}"#).starts_with("grid.x.step: must lead"));
        // A step so small that its count overflows (it once saturated and wrapped to 0
        // values, and the study had no sample).
        for step in ["1e-300", "5e-324"] {
            let e = bad(&format!(r#"{{"from": 30, "to": 150, "step": {step}}}"#));
            assert!(e.contains("at most 1000000 are allowed"), "{step}: {e}");
        }
        assert!(bad(r#"{"from": 1, "to": 2, "steps": 0}"#).starts_with("grid.x.steps"));
        assert!(bad("[]").starts_with("grid.x: an empty list"));
    }

    #[test]
    fn grid_and_random_cross_with_common_random_numbers() {
        let p = plan(
            r#"{"name": "x", "grid": {"table.speed_rpm": [30, 60, 90], "wob.amplitude_n": [0, 15000]},
                "random": {"samples": 4, "seed": 7, "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}}}"#,
        )
        .unwrap();
        assert_eq!((p.grid_points, p.replicates, p.samples()), (6, 4, 24));
        // The first axis varies slowest.
        assert_eq!(p.grid_values(1), vec![30.0, 15000.0]);
        assert_eq!(p.grid_values(2), vec![60.0, 0.0]);
        // Sample = grid_point * samples + replicate; replicate r draws the same friction everywhere.
        let v9 = p.values(9);
        assert_eq!(&v9[..2], &[60.0, 0.0]);
        assert_eq!(v9[2], p.values(1)[2]);
        assert_ne!(p.values(1)[2], p.values(2)[2]);
        let (m, _) = p.sample(9).unwrap();
        assert_eq!(m.table.speed_rpm, 60.0);
        assert_eq!(m.bit.friction, v9[2]);
    }

    #[test]
    fn latin_hypercube_has_one_point_in_each_stratum() {
        let n = 50;
        let d = 3;
        let x = latin_hypercube(n, d, 2024);
        for j in 0..d {
            let mut strata: Vec<u64> =
                (0..n as usize).map(|r| (x[r * d + j] * n as f64).floor() as u64).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..n).collect::<Vec<_>>(), "dimension {j}");
        }
        assert_ne!(latin_hypercube(n, d, 2025), x);
    }

    #[test]
    fn sobol_is_refused_unless_a_power_of_two() {
        let e = plan(
            r#"{"name": "x", "random": {"samples": 48, "seed": 1, "method": "sobol",
                "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}}}"#,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "random.samples: Sobol' needs a power of two, got 48; use 32 or 64");
    }

    /// Issue 24, defect 5: the seed randomises a Sobol' design (a random digital shift),
    /// so that two seeds give two independent randomised-QMC estimates; each shifted
    /// design keeps one point in each of the N strata of every coordinate.
    #[test]
    fn the_seed_shifts_a_sobol_design_and_keeps_its_strata() {
        let design = |seed: u64| {
            let p = plan(&format!(
                r#"{{"name": "x", "random": {{"samples": 64, "seed": {seed}, "method": "sobol",
                    "parameters": {{"bit.friction": {{"dist": "uniform", "min": 0, "max": 1}},
                                   "wob.amplitude_n": {{"dist": "uniform", "min": 0, "max": 1}}}}}}}}"#
            ))
            .unwrap();
            (0..64).map(|i| p.values(i)).collect::<Vec<Vec<f64>>>()
        };
        let (one, two) = (design(1), design(2));
        assert_ne!(one, two, "seeds 1 and 2 gave the same Sobol' design");
        assert_eq!(one, design(1));
        for pts in [&one, &two] {
            for j in 0..2 {
                let mut strata: Vec<u64> = pts.iter().map(|p| (p[j] * 64.0).floor() as u64).collect();
                strata.sort_unstable();
                assert_eq!(strata, (0..64).collect::<Vec<_>>(), "coordinate {j}");
            }
        }
    }

    /// The first points of the shifted sequence are Sobol's own, their digits XORed with
    /// the seed's shift: recomputed here from the unshifted sequence.
    #[test]
    fn sobol_points_are_the_sequence_under_the_seeds_digital_shift() {
        let p = plan(
            r#"{"name": "x", "random": {"samples": 4, "seed": 1, "method": "sobol",
                "parameters": {"bit.friction": {"dist": "uniform", "min": 0, "max": 1},
                               "wob.amplitude_n": {"dist": "uniform", "min": 0, "max": 1}}}}"#,
        )
        .unwrap();
        let (s, shift) = (Sobol::new(2), digital_shift(1, 2));
        for i in 0..4 {
            let want: Vec<f64> = (0..2)
                .map(|j| ((s.bits(i, j) ^ shift[j]) as f64 + 0.5) / crate::sobol::MAX_POINTS as f64)
                .collect();
            assert_eq!(p.values(i), want, "point {i}");
        }
    }

    #[test]
    fn conflicts_and_bad_fields_are_refused_with_their_path() {
        let e = |text: &str| plan(text).unwrap_err().to_string();
        assert!(e(r#"{"name": "x", "grid": {"bit.friction": [0.4]},
            "random": {"samples": 2, "seed": 1, "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}}}"#)
            .starts_with("random.parameters.bit.friction: `bit.friction` is also a grid axis"));
        assert!(e(r#"{"name": "x", "random": {"samples": 2, "seed": 1, "parameters": {"simulation.elements": {"dist": "uniform", "min": 4, "max": 8}}}}"#)
            .starts_with("random.parameters.simulation.elements: `simulation.elements` is an integer field"));
        assert!(
            e(r#"{"name": "x", "grid": {"simulation.elements": [4.5]}}"#)
                .starts_with("grid.simulation.elements")
        );
        assert!(
            e(r#"{"name": "x", "model": {"sections": [{"inner_diameter_m": 0.2}]}}"#)
                .starts_with("model.sections.0.inner_diameter_m: must be below")
        );
        assert!(e(r#"{"name": "x", "simulation": {"skip_s": 70}}"#).starts_with("simulation.skip_s"));
        assert!(
            e(r#"{"name": "x", "grid": {"sections.0.inner_diameter_m": [0.1, 0.2]}}"#)
                .contains("grid point 1")
        );
        assert!(
            e(r#"{"name": "x", "output": {"timeseries": {"samples": [3]}}}"#)
                .starts_with("output.timeseries.samples")
        );
    }
}
