//! Expansion of a study into samples (docs/study.md section 1): the grid's full factorial
//! product crossed with the random design. Sample index = grid_point * replicates +
//! replicate; a sample's values depend only on the study and its index.

use stickslip_dynamics::{Model, Simulation};

use crate::boundary_plan::{BoundaryPlan, LineCounts, Node};
use crate::error::StudyError;
use crate::params::{Base, Param};
use crate::random::RandomPlan;
use crate::spec::Study;

/// The memory a thread may give the kept time series it holds at once, bytes: a series
/// is held whole until it is written, and a thread runs up to [`MOST_LANES`] samples at
/// once (issue 28: 4 series of 5 x 10^6 points on one thread took 3.0 GB).
pub const SERIES_MEMORY_PER_THREAD: u64 = 512 << 20;

/// The widest SIMD lane batch of any CPU (8 doubles of AVX-512): how many series a
/// thread may hold at once.
const MOST_LANES: u64 = 8;

/// A study expanded and checked: everything needed to build any sample from its index.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The study as read.
    pub study: Study,
    base: Base,
    /// Grid axes, in file order (the first varies slowest), with their values.
    pub(crate) grid: Vec<(Param, Vec<f64>)>,
    /// The random design, if any.
    pub(crate) random: Option<RandomPlan>,
    /// Number of grid points (1 without a grid).
    pub grid_points: u64,
    /// Replicates per grid point (1 without a random design).
    pub replicates: u64,
    /// Samples whose time series is kept.
    pub timeseries: Vec<u64>,
    /// Keep every n-th step of those series.
    pub every: u64,
    /// The boundary finder, if any: its axis is the grid's last (the scan), and its
    /// bisection runs have indices from [`Plan::samples`] on. Its readers outside the
    /// crate ask [`Plan::is_boundary`] and [`Plan::boundary_counts`].
    pub(crate) boundary: Option<BoundaryPlan>,
    /// The calibration, if the study is one (then it has no grid or random design).
    pub calibration: Option<crate::calibration::CalibrationPlan>,
}

fn prefixed(prefix: &str, e: stickslip_dynamics::InvalidInput) -> StudyError {
    StudyError::invalid(format!("{prefix}.{}", e.path), e.message)
}

/// Writes a drawn design's method out, default or not, as it was before an imported
/// design (which has none) made it optional: results keep their identity.
fn write_method(study: &mut Study) {
    if let Some(r) = study.random.as_mut()
        && r.import.is_none()
    {
        r.method = Some(r.method());
    }
}

/// Checks what the study names and where it writes, and its base model and simulation.
fn check_base(study: &Study) -> Result<(), StudyError> {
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
    study.simulation.validate_for(&study.model).map_err(|e| prefixed("simulation", e))
}

/// Every field the grid and the random design vary, with where it was written.
fn varied<'a>(
    grid: &'a [(Param, Vec<f64>)],
    random: Option<&'a RandomPlan>,
) -> Vec<(&'static str, &'a Param)> {
    let random = random.into_iter().flat_map(|r| {
        let at = match &r.design {
            crate::random::Design::Saltelli(_) => "sensitivity.parameters",
            crate::random::Design::Imported(_) => "random.import.columns",
            _ => "random.parameters",
        };
        r.params.iter().map(move |p| (at, p))
    });
    grid.iter().map(|(p, _)| ("grid", p)).chain(random).collect()
}

/// Refuses one field varied in two places (or spelled two ways): it would be set twice,
/// and its column would report values that were not simulated.
fn check_varied_once(all: &[(&str, &Param)]) -> Result<(), StudyError> {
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
    Ok(())
}

/// The boundary finder of `study`, if it has one, and its axis: a continuous field that
/// nothing else varies, scanned over the grid's `grid_points` and `replicates`.
fn boundary_plan(
    study: &Study,
    base: &Base,
    all: &[(&str, &Param)],
    grid_points: u64,
    replicates: u64,
) -> Result<Option<(Param, BoundaryPlan)>, StudyError> {
    let Some(spec) = &study.boundary else { return Ok(None) };
    if study.sensitivity.is_some() {
        return Err(StudyError::invalid(
            "boundary",
            "a study has either `sensitivity` or `boundary`, not both",
        ));
    }
    let at = format!("boundary.axis.{}", spec.axis);
    let param = base.resolve(&spec.axis, "boundary.axis")?;
    if !param.is_continuous() {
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
    Ok(Some((param, BoundaryPlan::new(spec, grid_points, replicates)?)))
}

/// The samples whose time series is kept, sorted, and every how many steps, checked
/// against the study's `total` samples.
fn kept_series(study: &Study, total: u64) -> Result<(Vec<u64>, u64), StudyError> {
    let Some(t) = &study.output.timeseries else { return Ok((Vec::new(), 1)) };
    if t.every == 0 {
        return Err(StudyError::invalid("output.timeseries.every", "must be at least 1, got 0"));
    }
    let mut kept = t.samples.clone();
    kept.sort_unstable();
    kept.dedup();
    if let Some(bad) = t.samples.iter().find(|&&i| i >= total) {
        return Err(StudyError::invalid(
            "output.timeseries.samples",
            format!("sample {bad} does not exist: the study has samples 0 to {}", total - 1),
        ));
    }
    Ok((kept, t.every))
}

impl Plan {
    /// Checks the whole study and expands it. Every error names the field by its path.
    pub fn new(mut study: Study) -> Result<Plan, StudyError> {
        write_method(&mut study);
        check_base(&study)?;
        let base = Base::new(&study.model, &study.simulation);
        if study.calibration.is_some() {
            return Plan::calibration(study, base);
        }
        let (mut grid, mut grid_points) = crate::grid::axes(&study, &base)?;
        let random = RandomPlan::new(&study, &base)?;
        let all = varied(&grid, random.as_ref());
        check_varied_once(&all)?;
        let replicates = random.as_ref().map_or(1, |r| r.samples);
        if let Some(c) = &study.convergence {
            c.check(&study, replicates)?;
        }
        let boundary = match boundary_plan(&study, &base, &all, grid_points, replicates)? {
            None => None,
            Some((param, b)) => {
                grid_points = grid_points.checked_mul(b.scan.len() as u64).ok_or_else(|| {
                    StudyError::invalid("boundary.scan", "the scan has more points than can be counted")
                })?;
                // The boundary axis is the grid's last (`Plan::boundary_axis_index`).
                grid.push((param, b.scan.clone()));
                Some(b)
            }
        };
        let total = grid_points.checked_mul(replicates).ok_or_else(|| {
            StudyError::invalid("random.samples", "the study has more samples than can be counted")
        })?;
        let (timeseries, every) = kept_series(&study, total)?;
        let plan = Plan {
            study,
            base,
            grid,
            random,
            grid_points,
            replicates,
            timeseries,
            every,
            boundary,
            calibration: None,
        };
        plan.check_series_memory()?;
        plan.check_grid_points()?;
        Ok(plan)
    }

    /// The plan of a calibration, which has no grid or random design.
    fn calibration(study: Study, base: Base) -> Result<Plan, StudyError> {
        let c = study.calibration.as_ref().expect("a calibration");
        let calibration = Some(crate::calibration::CalibrationPlan::new(&study, c, &base)?);
        Ok(Plan {
            study,
            base,
            grid: Vec::new(),
            random: None,
            grid_points: 1,
            replicates: 1,
            timeseries: Vec::new(),
            every: 1,
            boundary: None,
            calibration,
        })
    }

    /// Refuses a grid point that is not a valid model (random draws that are not are
    /// failed rows), of those [`crate::grid::checked_points`] chooses.
    fn check_grid_points(&self) -> Result<(), StudyError> {
        for g in crate::grid::checked_points(&self.grid, self.grid_points) {
            let values = self.grid_values(g);
            let (model, sim) = self
                .base
                .instantiate(self.grid.iter().map(|(p, _)| p).zip(values.iter().copied()))
                .map_err(|e| StudyError::invalid("grid", e))?;
            if let Err(e) = model.validate().and_then(|_| sim.validate_for(&model)) {
                let point: Vec<String> =
                    self.grid.iter().zip(&values).map(|((p, _), v)| format!("{} = {v}", p.path)).collect();
                return Err(StudyError::invalid(
                    "grid",
                    format!("grid point {g} ({}) is not a valid model: {e}", point.join(", ")),
                ));
            }
        }
        Ok(())
    }

    /// Refuses kept time series that a thread could not hold: each is held whole until
    /// it is written, and a thread runs up to [`MOST_LANES`] samples at once, so the
    /// longest kept series (each sample's own steps: a grid or an import may change its
    /// time step or duration) must fit [`SERIES_MEMORY_PER_THREAD`] together.
    fn check_series_memory(&self) -> Result<(), StudyError> {
        // Each point holds every column of the series, 8 bytes each.
        let per_point = crate::columns::SERIES.len() as u64 * 8;
        let mut points: Vec<u64> = self
            .timeseries
            .iter()
            .map(|&i| self.sample(i).map_or(0, |(_, sim)| sim.steps() / self.every + 1))
            .collect();
        points.sort_unstable_by(|a, b| b.cmp(a));
        let at_once = points.len().min(MOST_LANES as usize);
        let held = points[..at_once].iter().fold(0u64, |s, &p| s.saturating_add(p.saturating_mul(per_point)));
        if held <= SERIES_MEMORY_PER_THREAD {
            return Ok(());
        }
        let mb = |b: u64| b as f64 / (1u64 << 20) as f64;
        let fits = SERIES_MEMORY_PER_THREAD / (per_point * at_once as u64);
        Err(StudyError::invalid(
            "output.timeseries.every",
            format!(
                "keeps {} series, the longest of {} points ({:.0} MB, held whole until written); a thread may hold \
                 {at_once} at once (its SIMD lanes), {:.0} MB, more than the {:.0} MB a thread may give them: \
                 set `every` to {} or more, or keep fewer series",
                points.len(),
                points[0],
                mb(points[0] * per_point),
                mb(held),
                mb(SERIES_MEMORY_PER_THREAD),
                (points[0] * self.every) / fits.max(1) + 1
            ),
        ))
    }

    /// The grid's axes, in file order (the first varies slowest), each with its values;
    /// a boundary study's scan is the last ([`Plan::own_grid`] leaves it out).
    pub fn grid(&self) -> &[(Param, Vec<f64>)] {
        &self.grid
    }

    /// Whether the study draws replicates of its grid points: a random design (drawn or
    /// imported) or a sensitivity study's.
    pub fn has_random_design(&self) -> bool {
        self.random.is_some()
    }

    /// Whether the study finds a boundary.
    pub fn is_boundary(&self) -> bool {
        self.boundary.is_some()
    }

    /// A boundary study's counts: its lines and the runs each takes.
    pub fn boundary_counts(&self) -> Option<LineCounts> {
        self.boundary.as_ref().map(BoundaryPlan::counts)
    }

    /// The study's own grid: every grid axis but a boundary study's boundary axis, which
    /// is the grid's last (the one place that says so; the boundary plan appends it).
    pub fn own_grid(&self) -> &[(Param, Vec<f64>)] {
        &self.grid[..self.boundary_axis_index().unwrap_or(self.grid.len())]
    }

    /// A boundary table's column of values on this study's boundary axis, named in the
    /// axis's unit (`critical_rpm`: [`crate::columns::on_axis`]).
    pub fn on_boundary_axis(&self, name: &str) -> String {
        crate::columns::on_axis(name, self.study.boundary.as_ref().map_or("", |b| b.axis.as_str()))
    }

    /// Where a boundary study's boundary axis sits among the grid's axes: the last.
    pub fn boundary_axis_index(&self) -> Option<usize> {
        self.boundary.as_ref().map(|_| self.grid.len() - 1)
    }

    /// The confidence of a sensitivity study's bootstrap intervals (0.95 for any other
    /// study): what a figure's title says, without reaching into the random design.
    pub fn sensitivity_confidence(&self) -> f64 {
        self.random.as_ref().and_then(|r| r.saltelli()).map_or(0.95, |s| s.confidence)
    }

    /// Number of samples known before any runs: every sample, or a boundary study's
    /// scan (its bisections come after, from this index on).
    pub fn samples(&self) -> u64 {
        self.grid_points * self.replicates
    }

    /// Steps each sample simulates (of the base simulation; a grid over `simulation.*`
    /// changes it per point).
    pub fn steps_per_sample(&self) -> u64 {
        match &self.calibration {
            Some(c) => c.simulation.steps(),
            None => self.study.simulation.steps(),
        }
    }

    /// The varied parameters, grid first then random, in file order.
    pub fn params(&self) -> Vec<&Param> {
        let grid = self.grid.iter().map(|(p, _)| p);
        let random = self.random.iter().flat_map(|r| r.params.iter());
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
    pub fn in_shard(&self, shard: Option<crate::shard::Shard>, index: u64) -> bool {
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
            values.extend(random.values(r));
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
    use crate::random::{digital_shift, latin_hypercube};
    use crate::sobol::Sobol;

    fn plan(text: &str) -> Result<Plan, StudyError> {
        Plan::new(Study::from_json(text).unwrap())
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
