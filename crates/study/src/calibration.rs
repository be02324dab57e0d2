//! The plan of a calibration (docs/study.md, "Calibration on a log"): the checked log, the priors,
//! the models (every combination of the alternatives of `calibration.models`) with the
//! parameters each reads, and the ABC settings; and one proposal's run: its model, its
//! simulation to the log's end, and the summary statistics of its series at the log's
//! times with the measurement noise added.

use rand::RngExt;
use stickslip_dynamics::{Model, Options, Simulation, simulate};

use crate::abc::{Candidate, Proposal, Settings};
use crate::dist::{Sampler, normal_quantile};
use crate::drilling_log::{Log, STATISTICS, statistic_column};
use crate::error::SampleError;
use crate::error::StudyError;
use crate::params::{Base, Param};
use crate::rng::stream;
use crate::spec::{Calibration, Import, Study};

/// One model of a calibration: a value of each choice field.
#[derive(Clone, Debug, PartialEq)]
pub struct Alternative {
    /// `bit.law=stribeck` (joined by `, ` for several fields; `base` without `models`).
    pub label: String,
    /// The index of each choice field's value.
    pub values: Vec<f64>,
}

/// A calibration, checked and expanded.
#[derive(Clone, Debug)]
pub struct CalibrationPlan {
    pub(crate) log: Log,
    /// The calibrated parameters, in file order.
    pub params: Vec<Param>,
    pub(crate) priors: Vec<Sampler>,
    /// The choice fields of `models`, in file order.
    pub choices: Vec<Param>,
    /// The models, with their prior probabilities and the parameters they read.
    pub models: Vec<Alternative>,
    pub(crate) candidates: Vec<Candidate>,
    pub(crate) settings: Settings,
    /// Noise sd per observed channel (0: none).
    noise: Vec<f64>,
    /// Every run's simulation: to the log's end.
    pub simulation: Simulation,
    /// Posterior draws of the predictive check.
    pub predictive: u64,
    /// The base model, with every run's simulation.
    base: Base,
    /// Every how many steps a run keeps its series: the largest that holds every time
    /// of the log's window (1 when the log's times are not on the step grid).
    every: u64,
}

/// The fields that a calibration is given instead of.
const INSTEAD: [&str; 4] = ["grid", "random", "sensitivity", "boundary"];

impl CalibrationPlan {
    /// Checks `c` (the study's calibration) against the base model.
    pub(crate) fn new(study: &Study, c: &Calibration, base: &Base) -> Result<CalibrationPlan, StudyError> {
        let given = [
            !study.grid.is_empty(),
            study.random.is_some(),
            study.sensitivity.is_some(),
            study.boundary.is_some(),
        ];
        if let Some(i) = given.iter().position(|g| *g) {
            return Err(StudyError::invalid(
                INSTEAD[i],
                "a study with `calibration` has no grid, random design, sensitivity or boundary: calibrate \
                 first, then give `random.posterior` in another study",
            ));
        }
        if study.convergence.is_some() || study.output.timeseries.is_some() {
            let which = if study.convergence.is_some() { "convergence" } else { "output.timeseries" };
            return Err(StudyError::invalid(
                which,
                "a calibration has no convergence study or kept series (its predictive check keeps its own)",
            ));
        }
        let at = "calibration";
        let Import::Table(table) = &c.data else {
            return Err(StudyError::invalid(
                "calibration.data",
                "the log has not been read: it is read relative to the study file, when the study is loaded",
            ));
        };
        let skip_s = study.simulation.skip_s.unwrap_or(0.0);
        let log = crate::drilling_log::check(table, &c.observed, skip_s)?;
        let mut simulation = study.simulation.clone();
        let dt = simulation.dt_s;
        let end = (log.end_s / dt - 1e-9).ceil() * dt;
        match simulation.duration_s {
            Some(d) if d + 0.5 * dt < log.end_s => {
                return Err(StudyError::invalid(
                    "simulation.duration_s",
                    format!(
                        "{d} s does not cover the log, which ends at {} s: leave it out (runs end with the log)",
                        log.end_s
                    ),
                ));
            }
            Some(_) => {}
            None => simulation.duration_s = Some(end),
        }
        simulation.skip_s = Some(skip_s);
        let mut noise = vec![0.0; c.observed.len()];
        for (name, sd) in c.noise.iter() {
            let here = format!("calibration.noise.{name}");
            let Some(i) = c.observed.iter().position(|o| o == name) else {
                return Err(StudyError::invalid(
                    here,
                    format!("`{name}` is not observed: name a column of `observed`"),
                ));
            };
            if !(sd.is_finite() && *sd >= 0.0) {
                return Err(StudyError::invalid(
                    here,
                    format!("must be a standard deviation >= 0, got {sd}"),
                ));
            }
            noise[i] = *sd;
        }
        if c.parameters.is_empty() {
            return Err(StudyError::invalid(
                "calibration.parameters",
                "give at least one parameter and its prior",
            ));
        }
        let mut params = Vec::new();
        let mut priors = Vec::new();
        for (path, dist) in c.parameters.iter() {
            let here = format!("calibration.parameters.{path}");
            let param = base.resolve(path, "calibration.parameters")?;
            if !param.is_continuous() {
                return Err(StudyError::invalid(
                    here,
                    format!("`{path}` is not a continuous parameter: calibrate a number"),
                ));
            }
            if let Some(first) = params.iter().find(|p: &&Param| p.same_field(&param)) {
                return Err(StudyError::invalid(here, format!("names the same field as `{}`", first.path)));
            }
            priors.push(dist.sampler(&here)?);
            params.push(param);
        }
        // The models: every combination of the alternatives, the first field slowest.
        let mut choices = Vec::new();
        let mut models = vec![(Vec::<f64>::new(), Vec::<String>::new(), 1.0)];
        for (field, alternatives) in c.models.iter() {
            let here = format!("calibration.models.{field}");
            let named = alternatives.names();
            if let Some((name, p)) = named.iter().find(|(_, p)| !(p.is_finite() && *p >= 0.0)) {
                return Err(StudyError::invalid(
                    format!("{here}.{name}"),
                    format!("a prior probability is >= 0, got {p}"),
                ));
            }
            if named.iter().all(|(_, p)| *p == 0.0) {
                return Err(StudyError::invalid(here, "every alternative has prior probability 0"));
            }
            let names: Vec<String> = named.iter().map(|(n, _)| n.clone()).collect();
            let param = base.resolve_choice(field, "calibration.models", &names)?;
            if params.iter().any(|p| p.same_field(&param)) {
                return Err(StudyError::invalid(here, "is both a calibrated parameter and a model choice"));
            }
            let total: f64 = named.iter().map(|(_, p)| p).sum();
            models = models
                .into_iter()
                .flat_map(|(values, labels, prior)| {
                    named.iter().enumerate().map(move |(i, (name, p))| {
                        let mut values = values.clone();
                        values.push(i as f64);
                        let mut labels = labels.clone();
                        labels.push(format!("{field}={name}"));
                        (values, labels, prior * p / total)
                    })
                })
                .collect();
            choices.push(param);
        }
        let mut alternatives = Vec::new();
        let mut candidates = Vec::new();
        for (values, labels, prior) in models {
            let label = if labels.is_empty() { "base".to_string() } else { labels.join(", ") };
            // Which parameters the model reads: all but the bit fields its law ignores.
            let (model, _) = base
                .instantiate(choices.iter().zip(values.iter().copied()))
                .map_err(|e| StudyError::invalid("calibration.models", format!("{label}: {e}")))?;
            let ignored = model.bit.law.ignores();
            let active = params
                .iter()
                .map(|p| {
                    let field = p.path.strip_prefix("bit.").map(|f| f.split('.').next().unwrap_or(f));
                    !field.is_some_and(|f| ignored.contains(&f))
                })
                .collect();
            alternatives.push(Alternative { label, values });
            candidates.push(Candidate { prior, active });
        }
        for (i, p) in params.iter().enumerate() {
            if candidates.iter().all(|c| !c.active[i]) {
                return Err(StudyError::invalid(
                    format!("calibration.parameters.{}", p.path),
                    format!("no model reads `{}` (the bit law of every model ignores it)", p.path),
                ));
            }
        }
        let settings = Settings {
            particles: c.particles,
            generations: c.generations,
            tolerance: c.tolerance,
            quantile: c.quantile,
            min_acceptance: c.min_acceptance,
            max_runs: c.max_runs,
            model_stay: c.model_stay,
            seed: c.seed,
        };
        check_settings(c)?;
        let log_times = log.t_s.clone();
        let plan = CalibrationPlan {
            log,
            params,
            priors,
            choices,
            models: alternatives,
            candidates,
            settings,
            noise,
            base: Base::new(&study.model, &simulation),
            every: series_every(&log_times, dt),
            simulation,
            predictive: c.predictive,
        };
        // The model at the priors' medians must be one (a draw that is not fails its run).
        let middle: Vec<f64> = plan.priors.iter().map(|p| p.quantile(0.5)).collect();
        for m in 0..plan.models.len() {
            let (model, sim) = plan
                .model_for(m, &middle)
                .map_err(|e| StudyError::invalid(at, format!("at the priors' medians: {e}")))?;
            model.validate().and_then(|_| sim.validate_for(&model)).map_err(|e| {
                StudyError::invalid(at, format!("{}, at the priors' medians: {e}", plan.models[m].label))
            })?;
        }
        Ok(plan)
    }

    /// The model and simulation of model `m` at `theta`.
    pub(crate) fn model_for(&self, m: usize, theta: &[f64]) -> Result<(Model, Simulation), String> {
        let choices = self.choices.iter().zip(self.models[m].values.iter().copied());
        self.base.instantiate(choices.chain(self.params.iter().zip(theta.iter().copied())))
    }

    /// The columns of the statistics, channel by channel.
    pub(crate) fn statistic_columns(&self) -> Vec<String> {
        self.log
            .channels
            .iter()
            .flat_map(|(c, _)| STATISTICS.iter().map(move |s| statistic_column(c, s)))
            .collect()
    }

    /// The observed statistics.
    pub(crate) fn observed(&self) -> Vec<f64> {
        self.log.statistics()
    }

    /// Proposal `p`'s run: its channels at the log's times, each with its measurement
    /// noise added (drawn from the proposal's own stream, row by row).
    pub(crate) fn sampled(&self, p: &Proposal) -> Result<Vec<Vec<f64>>, SampleError> {
        let (model, sim) = self.model_for(p.model, &p.theta).map_err(SampleError::Parameters)?;
        model
            .validate()
            .and_then(|_| sim.validate_for(&model))
            .map_err(|e| SampleError::Parameters(e.to_string()))?;
        let options = Options { timeseries_every: Some(self.every) };
        let run = std::panic::catch_unwind(|| simulate(&model, &sim, options))
            .map_err(crate::error::panicked)??;
        let series = run.timeseries.expect("a series was asked for");
        let mut rng = stream(self.settings.seed, (1 << 62) | p.sample());
        let mut noise = |c: usize, _row: usize| {
            if self.noise[c] > 0.0 {
                self.noise[c] * normal_quantile(rng.random::<f64>().max(f64::MIN_POSITIVE))
            } else {
                0.0
            }
        };
        Ok(self.log.sampled(&series, &mut noise))
    }

    /// Proposal `p`'s summary statistics.
    pub(crate) fn statistics(&self, p: &Proposal) -> Result<Vec<f64>, SampleError> {
        self.sampled(p).map(|s| self.log.statistics_of(&s))
    }

    /// The observed columns of the log, in order.
    pub fn observed_columns(&self) -> Vec<String> {
        self.log.channels.iter().map(|(c, _)| c.clone()).collect()
    }

    /// Particles per generation and the most runs.
    pub fn budget(&self) -> (u64, u64) {
        (self.settings.particles, self.settings.max_runs)
    }

    /// The log's window: its times and observed channels.
    pub(crate) fn log(&self) -> &Log {
        &self.log
    }
}

/// The greatest common divisor of the steps of `times` (at `dt`), or 1 if a time is
/// not on a step.
fn series_every(times: &[f64], dt: f64) -> u64 {
    let gcd = |mut a: u64, mut b: u64| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    let mut every = 0u64;
    for &t in times {
        let steps = t / dt;
        if (steps - steps.round()).abs() > 1e-6 * steps.max(1.0) {
            return 1;
        }
        every = gcd(every, steps.round() as u64);
    }
    every.max(1)
}

fn check_settings(c: &Calibration) -> Result<(), StudyError> {
    let bad = |field: &str, why: String| Err(StudyError::invalid(format!("calibration.{field}"), why));
    if c.particles < 10 {
        return bad("particles", format!("must be at least 10, got {}", c.particles));
    }
    if c.generations == 0 {
        return bad(
            "generations",
            "must be at least 1 (the first generation is drawn from the prior)".into(),
        );
    }
    if !(c.quantile > 0.0 && c.quantile < 1.0) {
        return bad("quantile", format!("must lie in (0, 1), got {}", c.quantile));
    }
    if !(0.0..1.0).contains(&c.min_acceptance) {
        return bad("min_acceptance", format!("must lie in [0, 1), got {}", c.min_acceptance));
    }
    if !(c.model_stay > 0.0 && c.model_stay <= 1.0) {
        return bad("model_stay", format!("must lie in (0, 1], got {}", c.model_stay));
    }
    if let Some(t) = c.tolerance
        && !(t.is_finite() && t >= 0.0)
    {
        return bad("tolerance", format!("must be a distance >= 0, got {t}"));
    }
    if c.max_runs < c.particles {
        return bad(
            "max_runs",
            format!("must be at least `particles` ({}), got {}", c.particles, c.max_runs),
        );
    }
    Ok(())
}
