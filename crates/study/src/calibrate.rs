//! Running a calibration (docs/study.md, "Calibration on a log"): claim the results directory, run
//! ABC-SMC's proposals on the pool, journal every run, and write runs.parquet,
//! posterior.parquet, calibration.parquet, predictive.parquet and study.json. A resume
//! replays the calibration from the seed, reading the runs the journal holds and
//! running the others, so the posterior is the uninterrupted run's, bit for bit.

use std::collections::BTreeMap;
use std::sync::atomic::Ordering;
use std::time::Instant;

use polars::prelude::*;
use rayon::prelude::*;

use crate::abc::{self, Found, Proposal, Statistics};
use crate::calibration::CalibrationPlan;
use crate::columns;
use crate::design::Plan;
use crate::error::SampleError;
use crate::error::StudyError;
use crate::identity::Identity;
use crate::results::{ResultsDir, Start, Table, location};
use crate::run_io::{Begin, Progress, Ran, Report, RunConfig};
use crate::runner;
use crate::tables::{column, index_column, read_indices, runs_numbers, runs_strings};

/// A run's result: its statistics or why it failed, and its wall time.
#[derive(Clone, Debug)]
struct Done {
    result: Result<Vec<f64>, String>,
    wall_time_s: f64,
}

/// Runs the calibration of `plan` as `config` says.
pub(crate) fn run(plan: &Plan, config: &RunConfig, progress: &dyn Progress) -> Result<Ran, StudyError> {
    let c = plan.calibration.as_ref().expect("a calibration plan");
    if config.shard.is_some() {
        return Err(StudyError::invalid(
            "--shard",
            "a calibration runs whole: each generation is drawn from the one before",
        ));
    }
    let dir = location(&plan.study, config.out.as_deref(), None);
    let engine = config.provenance.as_ref().map(|p| p.engine());
    let (results, start) = ResultsDir::claim(plan, &dir, None, config.mode, engine.clone())?;
    if start == Start::Complete {
        return Ok(Ran::AlreadyComplete(dir));
    }
    let identity = Identity::of(plan, None).built_by(engine);
    let pool = runner::pool(config.threads)?;
    let threads = pool.current_num_threads();
    let mut known: BTreeMap<u64, Done> = match &start {
        Start::Resume(_) => match results.journaled()? {
            Some(rows) => read_journal(c, &rows).map_err(StudyError::table(results.path()))?,
            None => BTreeMap::new(),
        },
        _ => BTreeMap::new(),
    };
    progress.begin(&Begin {
        dir: results.path(),
        samples: c.settings.max_runs.max(known.len() as u64),
        done: known.len() as u64,
        threads,
        notes: results.notes(),
    });
    let started = Instant::now();
    let mut journal = results.journal(&identity)?;
    let mut asked: BTreeMap<u64, Proposal> = BTreeMap::new();
    let mut ran = 0u64;
    let mut journal_time_s = 0.0;
    let cancel = config.cancel.as_deref();
    // Runs per journal part: small enough that a kill loses little, large enough to keep
    // both cores busy between writes.
    let chunk = 16 * threads.max(1);
    let mut simulate = |batch: &[Proposal]| -> Result<Vec<Statistics>, StudyError> {
        let todo: Vec<&Proposal> = batch.iter().filter(|p| !known.contains_key(&p.sample())).collect();
        for part in todo.chunks(chunk) {
            if cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                let done = known.len() as u64;
                return Err(StudyError::Cancelled {
                    done,
                    total: c.settings.max_runs.max(done),
                    dir: dir.clone(),
                });
            }
            let done: Vec<Done> = pool.install(|| {
                part.par_iter()
                    .map(|p| {
                        let start = Instant::now();
                        let result = c.statistics(p).map_err(|e: SampleError| e.to_string());
                        progress.sample();
                        Done { result, wall_time_s: start.elapsed().as_secs_f64() }
                    })
                    .collect()
            });
            let writing = Instant::now();
            let mut frame = runs_frame(c, part, &done, None).map_err(StudyError::table(results.path()))?;
            journal.append_rows(&mut frame)?;
            journal_time_s += writing.elapsed().as_secs_f64();
            ran += part.len() as u64;
            for (p, d) in part.iter().zip(done) {
                known.insert(p.sample(), d);
            }
        }
        for p in batch {
            asked.insert(p.sample(), p.clone());
        }
        Ok(batch.iter().map(|p| known[&p.sample()].result.as_ref().ok().cloned()).collect())
    };
    let observed = c.observed();
    let found = abc::calibrate(&c.settings, &c.candidates, &c.priors, &observed, &mut simulate)?
        .map_err(|why| StudyError::invalid("calibration.max_runs", why))?;
    let wall_time_s = started.elapsed().as_secs_f64();
    let finishing = Instant::now();
    // The runs the calibration asked for, in sample order, with their distances.
    let proposals: Vec<&Proposal> = asked.values().collect();
    let done: Vec<Done> = proposals.iter().map(|p| known[&p.sample()].clone()).collect();
    let path = results.path().to_path_buf();
    let mut runs = runs_frame(c, &proposals, &done, Some(&found)).map_err(StudyError::table(&path))?;
    let failed: Vec<(u64, String)> = proposals
        .iter()
        .zip(&done)
        .filter_map(|(p, d)| d.result.as_ref().err().map(|e| (p.sample(), e.clone())))
        .collect();
    if failed.len() == proposals.len() {
        let (sample, reason) = failed[0].clone();
        return Err(StudyError::AllFailed { count: failed.len() as u64, sample, reason });
    }
    let mut posterior = posterior_frame(c, &found).map_err(StudyError::table(&path))?;
    let mut summary = calibration_frame(c, &found).map_err(StudyError::table(&path))?;
    let mut predictive = predictive_frame(c, &found, &pool).map_err(StudyError::table(&path))?;
    let provenance = config.provenance.as_ref().map(|p| p.finish(threads));
    results.write_final(
        plan,
        vec![
            (Table::Runs, &mut runs),
            (Table::Posterior, &mut posterior),
            (Table::Calibration, &mut summary),
            (Table::Predictive, &mut predictive),
        ],
        &identity,
        provenance,
    )?;
    let mut notes = vec![format!("calibration stopped: {}", found.stopped)];
    notes.extend(posterior_lines(c, &found));
    Ok(Ran::Finished(Report {
        samples: proposals.len() as u64,
        ran,
        boundary: None,
        failed: failed.len() as u64,
        first_failure: failed.first().cloned(),
        out_dir: path,
        runs_path: results.table_path(Table::Runs),
        wall_time_s,
        journal_time_s,
        finish_time_s: finishing.elapsed().as_secs_f64(),
        warnings: Vec::new(),
        notes,
        threads,
    }))
}

/// The journal's rows as results by sample.
fn read_journal(c: &CalibrationPlan, rows: &DataFrame) -> PolarsResult<BTreeMap<u64, Done>> {
    let samples = read_indices(rows, columns::SAMPLE)?;
    let status = runs_strings(rows, columns::STATUS)?;
    let errors = runs_strings(rows, columns::ERROR)?;
    let wall = runs_numbers(rows, columns::WALL_TIME)?;
    let stats: Vec<Vec<Option<f64>>> =
        c.statistic_columns().iter().map(|name| runs_numbers(rows, name)).collect::<PolarsResult<_>>()?;
    let mut out = BTreeMap::new();
    for (i, &sample) in samples.iter().enumerate() {
        let result = if status[i].as_deref() == Some(columns::OK) {
            Ok(stats.iter().map(|s| s[i].unwrap_or(f64::NAN)).collect())
        } else {
            Err(errors[i].clone().unwrap_or_default())
        };
        out.entry(sample).or_insert(Done { result, wall_time_s: wall[i].unwrap_or(0.0) });
    }
    Ok(out)
}

/// The rows of `proposals`: sample, generation, proposal, model, the parameters, and
/// with `found` (the final table) the distance and whether the run is a particle; then
/// status, error, wall time and the statistics.
fn runs_frame(
    c: &CalibrationPlan,
    proposals: &[&Proposal],
    done: &[Done],
    found: Option<&Found>,
) -> PolarsResult<DataFrame> {
    let mut cols = vec![
        index_column(columns::SAMPLE, proposals.iter().map(|p| p.sample())),
        index_column(columns::GENERATION, proposals.iter().map(|p| p.generation as u64)),
        index_column(columns::PROPOSAL, proposals.iter().map(|p| p.k)),
        column(
            columns::MODEL,
            proposals.iter().map(|p| c.models[p.model].label.as_str()).collect::<Vec<_>>(),
        ),
    ];
    for (j, param) in c.params.iter().enumerate() {
        cols.push(column(&param.path, proposals.iter().map(|p| p.theta[j]).collect::<Vec<f64>>()));
    }
    if let Some(found) = found {
        let observed = c.observed();
        let distance: Vec<Option<f64>> = done
            .iter()
            .map(|d| d.result.as_ref().ok().map(|s| abc::distance(s, &observed, &found.scales)))
            .collect();
        cols.push(column(columns::DISTANCE, distance));
        let particles: std::collections::HashSet<u64> =
            found.generations.iter().flat_map(|g| g.particles.iter().map(|p| p.sample)).collect();
        cols.push(column(
            columns::ACCEPTED,
            proposals.iter().map(|p| particles.contains(&p.sample())).collect::<Vec<bool>>(),
        ));
    }
    let ok = |d: &Done| d.result.is_ok();
    cols.push(column(
        columns::STATUS,
        done.iter().map(|d| if ok(d) { columns::OK } else { columns::FAILED }).collect::<Vec<_>>(),
    ));
    cols.push(column(
        columns::ERROR,
        done.iter().map(|d| d.result.as_ref().err().cloned()).collect::<Vec<_>>(),
    ));
    cols.push(column(columns::WALL_TIME, done.iter().map(|d| d.wall_time_s).collect::<Vec<f64>>()));
    for (s, name) in c.statistic_columns().iter().enumerate() {
        cols.push(column(
            name,
            done.iter().map(|d| d.result.as_ref().ok().map(|v| v[s])).collect::<Vec<Option<f64>>>(),
        ));
    }
    DataFrame::new(proposals.len(), cols)
}

/// posterior.parquet: every generation's particles.
fn posterior_frame(c: &CalibrationPlan, found: &Found) -> PolarsResult<DataFrame> {
    let particles: Vec<(u32, usize, &abc::Particle)> = found
        .generations
        .iter()
        .flat_map(|g| g.particles.iter().enumerate().map(move |(i, p)| (g.index, i, p)))
        .collect();
    let mut cols = vec![
        index_column(columns::GENERATION, particles.iter().map(|p| p.0 as u64)),
        index_column(columns::PARTICLE, particles.iter().map(|p| p.1 as u64)),
        column(
            columns::MODEL,
            particles.iter().map(|p| c.models[p.2.model].label.as_str()).collect::<Vec<_>>(),
        ),
    ];
    for (j, param) in c.params.iter().enumerate() {
        cols.push(column(&param.path, particles.iter().map(|p| p.2.theta[j]).collect::<Vec<f64>>()));
    }
    cols.push(column(columns::WEIGHT, particles.iter().map(|p| p.2.weight).collect::<Vec<f64>>()));
    cols.push(column(columns::DISTANCE, particles.iter().map(|p| p.2.distance).collect::<Vec<f64>>()));
    cols.push(index_column(columns::SAMPLE, particles.iter().map(|p| p.2.sample)));
    DataFrame::new(particles.len(), cols)
}

/// Weighted mean, sd, 5, 50 and 95% quantiles and effective sample size.
fn weighted_stats(values: &[f64], weights: &[f64]) -> [f64; 6] {
    let total: f64 = weights.iter().sum();
    let mean = values.iter().zip(weights).map(|(v, w)| v * w).sum::<f64>() / total;
    let var = values.iter().zip(weights).map(|(v, w)| w * (v - mean).powi(2)).sum::<f64>() / total;
    let q = |p: f64| abc::weighted_quantile(values, weights, p);
    let ess = total * total / weights.iter().map(|w| w * w).sum::<f64>();
    [mean, var.sqrt(), q(0.05), q(0.5), q(0.95), ess]
}

/// The prior's mean, sd, 5, 50 and 95% quantiles, by its quantile function at the
/// midpoints of 20,000 equal strata.
fn prior_stats(prior: &crate::dist::Sampler) -> [f64; 5] {
    let n = 20_000;
    let x: Vec<f64> = (0..n).map(|i| prior.quantile((i as f64 + 0.5) / n as f64)).collect();
    let mean = x.iter().sum::<f64>() / n as f64;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    [mean, sd, prior.quantile(0.05), prior.quantile(0.5), prior.quantile(0.95)]
}

/// A row of calibration.parquet, its nullable cells.
#[derive(Default)]
struct Row {
    kind: &'static str,
    generation: Option<u64>,
    model: Option<String>,
    parameter: Option<String>,
    probability: Option<f64>,
    prior_probability: Option<f64>,
    prior: [Option<f64>; 5],
    posterior: [Option<f64>; 5],
    ess: Option<f64>,
    tolerance: Option<f64>,
    acceptance_rate: Option<f64>,
    runs: Option<u64>,
    proposals: Option<u64>,
    note: Option<String>,
}

/// calibration.parquet: per generation its tolerance, acceptance and runs; per model
/// and generation its probability; per model and parameter its prior and posterior.
fn calibration_frame(c: &CalibrationPlan, found: &Found) -> PolarsResult<DataFrame> {
    let mut rows: Vec<Row> = Vec::new();
    let last = found.generations.last().expect("a calibration has a generation");
    for g in &found.generations {
        let w: Vec<f64> = g.particles.iter().map(|p| p.weight).collect();
        let ess = 1.0 / w.iter().map(|w| w * w).sum::<f64>();
        rows.push(Row {
            kind: "generation",
            generation: Some(g.index as u64),
            ess: Some(ess),
            tolerance: g.tolerance.is_finite().then_some(g.tolerance),
            acceptance_rate: Some(g.acceptance_rate()),
            runs: Some(g.runs),
            proposals: Some(g.proposals),
            note: (g.index == last.index).then(|| found.stopped.clone()),
            ..Row::default()
        });
        for (m, model) in c.models.iter().enumerate() {
            rows.push(Row {
                kind: "model",
                generation: Some(g.index as u64),
                model: Some(model.label.clone()),
                probability: Some(g.model_probabilities[m]),
                prior_probability: Some(c.candidates[m].prior),
                ..Row::default()
            });
        }
    }
    // The posterior of each parameter: per living model (of those it reads), and over
    // every particle when there are several models.
    let mut groups: Vec<(Option<usize>, Vec<&abc::Particle>)> = (0..c.models.len())
        .map(|m| (Some(m), last.particles.iter().filter(|p| p.model == m).collect::<Vec<_>>()))
        .filter(|(_, ps)| !ps.is_empty())
        .collect();
    if c.models.len() > 1 {
        groups.push((None, last.particles.iter().collect()));
    }
    for (m, particles) in groups {
        for (j, param) in c.params.iter().enumerate() {
            if m.is_some_and(|m| !c.candidates[m].active[j]) {
                continue;
            }
            let values: Vec<f64> = particles.iter().map(|p| p.theta[j]).collect();
            let weights: Vec<f64> = particles.iter().map(|p| p.weight).collect();
            let s = weighted_stats(&values, &weights);
            let prior = prior_stats(&c.priors[j]);
            rows.push(Row {
                kind: "parameter",
                generation: Some(last.index as u64),
                model: Some(m.map_or("all".to_string(), |m| c.models[m].label.clone())),
                parameter: Some(param.path.clone()),
                prior: prior.map(Some),
                posterior: [Some(s[0]), Some(s[1]), Some(s[2]), Some(s[3]), Some(s[4])],
                ess: Some(s[5]),
                probability: m.map(|m| last.model_probabilities[m]),
                ..Row::default()
            });
        }
    }
    let names = ["mean", "sd", "p05", "p50", "p95"];
    let mut cols = vec![
        column(columns::KIND, rows.iter().map(|r| r.kind).collect::<Vec<_>>()),
        column(
            columns::GENERATION,
            rows.iter().map(|r| r.generation.map(|g| g as i64)).collect::<Vec<Option<i64>>>(),
        ),
        column(columns::MODEL, rows.iter().map(|r| r.model.clone()).collect::<Vec<_>>()),
        column(columns::PARAMETER, rows.iter().map(|r| r.parameter.clone()).collect::<Vec<_>>()),
        column("probability", rows.iter().map(|r| r.probability).collect::<Vec<_>>()),
        column("prior_probability", rows.iter().map(|r| r.prior_probability).collect::<Vec<_>>()),
    ];
    for (k, name) in names.iter().enumerate() {
        cols.push(column(&format!("prior_{name}"), rows.iter().map(|r| r.prior[k]).collect::<Vec<_>>()));
    }
    for (k, name) in names.iter().enumerate() {
        cols.push(column(name, rows.iter().map(|r| r.posterior[k]).collect::<Vec<_>>()));
    }
    cols.push(column("ess", rows.iter().map(|r| r.ess).collect::<Vec<_>>()));
    cols.push(column("tolerance", rows.iter().map(|r| r.tolerance).collect::<Vec<_>>()));
    cols.push(column("acceptance_rate", rows.iter().map(|r| r.acceptance_rate).collect::<Vec<_>>()));
    cols.push(column("runs", rows.iter().map(|r| r.runs.map(|v| v as i64)).collect::<Vec<_>>()));
    cols.push(column("proposals", rows.iter().map(|r| r.proposals.map(|v| v as i64)).collect::<Vec<_>>()));
    cols.push(column("note", rows.iter().map(|r| r.note.clone()).collect::<Vec<_>>()));
    DataFrame::new(rows.len(), cols)
}

/// predictive.parquet: the observed channels of the log's window, then `predictive`
/// draws from the posterior's particles (by weight, from the seed's own stream), each
/// its run's channels at the log's times with its noise, as its statistics saw them.
fn predictive_frame(c: &CalibrationPlan, found: &Found, pool: &rayon::ThreadPool) -> PolarsResult<DataFrame> {
    use rand::RngExt;
    let last = found.generations.last().expect("a calibration has a generation");
    let mut rng = crate::rng::stream(c.settings.seed, u64::MAX - 11);
    let picks: Vec<&abc::Particle> = (0..c.predictive)
        .map(|_| &last.particles[abc::categorical(last.particles.iter().map(|p| p.weight), rng.random())])
        .collect();
    let draws: Vec<Option<Vec<Vec<f64>>>> = pool.install(|| {
        picks
            .par_iter()
            .map(|p| {
                let generation = (p.sample / abc::PROPOSALS) as u32;
                let proposal = Proposal {
                    generation,
                    k: p.sample % abc::PROPOSALS,
                    model: p.model,
                    theta: p.theta.clone(),
                };
                c.sampled(&proposal).ok()
            })
            .collect()
    });
    let log = c.log();
    let n = log.t_s.len();
    let (mut source, mut draw, mut sample, mut model, mut t) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut channels: Vec<Vec<f64>> = vec![Vec::new(); log.channels.len()];
    let mut push =
        |from: &'static str, d: Option<i64>, s: Option<i64>, m: Option<String>, values: &[&[f64]]| {
            for i in 0..n {
                source.push(from);
                draw.push(d);
                sample.push(s);
                model.push(m.clone());
                t.push(log.t_s[i]);
            }
            for (out, v) in channels.iter_mut().zip(values) {
                out.extend_from_slice(v);
            }
        };
    let observed: Vec<&[f64]> = log.channels.iter().map(|(_, v)| v.as_slice()).collect();
    push("observed", None, None, None, &observed);
    for (d, (p, run)) in picks.iter().zip(&draws).enumerate() {
        let Some(run) = run else { continue };
        let values: Vec<&[f64]> = run.iter().map(Vec::as_slice).collect();
        push(
            "posterior",
            Some(d as i64),
            Some(p.sample as i64),
            Some(c.models[p.model].label.clone()),
            &values,
        );
    }
    let rows = t.len();
    let mut cols = vec![
        column(columns::SOURCE, source),
        column(columns::DRAW, draw),
        column(columns::SAMPLE, sample),
        column(columns::MODEL, model),
        column(columns::T, t),
    ];
    for ((name, _), values) in log.channels.iter().zip(channels) {
        cols.push(column(name, values));
    }
    DataFrame::new(rows, cols)
}

/// What a reader of the run should see first: the models' probabilities and each
/// parameter's posterior mean and 90% interval.
fn posterior_lines(c: &CalibrationPlan, found: &Found) -> Vec<String> {
    let last = found.generations.last().expect("a calibration has a generation");
    let mut lines = Vec::new();
    if c.models.len() > 1 {
        let p: Vec<String> = c
            .models
            .iter()
            .enumerate()
            .map(|(m, model)| format!("{} {:.3}", model.label, last.model_probabilities[m]))
            .collect();
        lines.push(format!("posterior model probabilities: {}", p.join(", ")));
    }
    for (j, param) in c.params.iter().enumerate() {
        let values: Vec<f64> = last.particles.iter().map(|p| p.theta[j]).collect();
        let weights: Vec<f64> = last.particles.iter().map(|p| p.weight).collect();
        let s = weighted_stats(&values, &weights);
        lines.push(format!(
            "posterior {}: mean {}, 90% interval [{}, {}]",
            param.path,
            stickslip_dynamics::short_numbers(&format!("{:.4}", s[0])),
            stickslip_dynamics::short_numbers(&format!("{:.4}", s[2])),
            stickslip_dynamics::short_numbers(&format!("{:.4}", s[4])),
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Study;

    /// A calibration plan of `body` (the study's fields but `data`) on a log of `rows`.
    fn plan(body: &str, rows: &[Vec<f64>]) -> Plan {
        let rows = serde_json::to_string(rows).unwrap();
        let text = body
            .replace("\"DATA\"", &format!(r#"{{"columns": ["t_s", "surface_torque_nm"], "rows": {rows}}}"#));
        Plan::new(Study::from_json(&text).unwrap()).unwrap()
    }

    /// The log that model `m` at `theta` makes, with noise from the stream of sample
    /// `dataset` of generation 999 (which no calibration reaches).
    fn synthetic(template: &Plan, m: usize, theta: Vec<f64>, dataset: u64) -> Vec<Vec<f64>> {
        let c = template.calibration.as_ref().unwrap();
        let p = Proposal { generation: 999, k: dataset, model: m, theta };
        let sampled = c.sampled(&p).unwrap();
        c.log().t_s.iter().zip(&sampled[0]).map(|(t, x)| vec![*t, *x]).collect()
    }

    /// A log of zeros at `rate` Hz to `end` s: only its times matter.
    fn times(end: f64, rate: f64) -> Vec<Vec<f64>> {
        (0..=(end * rate) as usize).map(|i| vec![i as f64 / rate, 0.0]).collect()
    }

    fn found(plan: &Plan) -> Found {
        let c = plan.calibration.as_ref().unwrap();
        let mut simulate = |batch: &[Proposal]| -> Result<Vec<Statistics>, ()> {
            Ok(batch.par_iter().map(|p| c.statistics(p).ok()).collect())
        };
        abc::calibrate(&c.settings, &c.candidates, &c.priors, &c.observed(), &mut simulate).unwrap().unwrap()
    }

    const SBC: &str = r#"{"name": "sbc", "model": {"table": {"speed_rpm": 50}},
        "simulation": {"skip_s": 8, "dt_s": 0.002, "elements": 4},
        "calibration": {"data": "DATA", "observed": ["surface_torque_nm"],
          "noise": {"surface_torque_nm": 1000},
          "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6},
                         "bit.static_torque_nm": {"dist": "uniform", "min": 4500, "max": 6000}},
          "particles": 60, "generations": 4, "seed": SEED}}"#;

    /// Simulation-based calibration (Talts et al. 2018): 20 logs (2 Hz, noise 1000 N m)
    /// from parameters drawn from the prior, each calibrated; the weighted posterior CDF
    /// at the truth is then uniform. Its 40 values (2 parameters) in 5 bins (0-0.1, -0.3,
    /// -0.7, -0.9, -1) against a chi-square of 4 degrees of freedom at 1% (13.28); the
    /// same ranks under the posterior shrunk to half its width must fail it. (Measured:
    /// 2.25, counts 2, 10, 18, 6, 4. On logs at 50 Hz with noise 100 N m, whose true
    /// posterior is far narrower than 4 to 6 generations reach, ABC is conservative: 26
    /// to 29 of 40 in the middle bin; docs/study.md, "Calibration on a log".)
    #[test]
    fn simulation_based_calibration_gives_uniform_ranks() {
        let template = plan(&SBC.replace("SEED", "1"), &times(24.0, 2.0));
        let priors = &template.calibration.as_ref().unwrap().priors;
        let mut rng = crate::rng::stream(2026, 17);
        // The ranks of the truth, and under the posterior shrunk to half its width
        // about its mean (which the test must refuse).
        let (mut ranks, mut narrow) = (Vec::new(), Vec::new());
        for dataset in 0..20u64 {
            use rand::RngExt;
            let truth: Vec<f64> = priors.iter().map(|p| p.quantile(rng.random::<f64>())).collect();
            let log = synthetic(&template, 0, truth.clone(), dataset);
            let plan = plan(&SBC.replace("SEED", &(100 + dataset).to_string()), &log);
            let found = found(&plan);
            let last = found.generations.last().unwrap();
            for (j, t) in truth.iter().enumerate() {
                let mean: f64 = last.particles.iter().map(|p| p.weight * p.theta[j]).sum();
                let below = |shrink: f64| -> f64 {
                    let of = |p: &abc::Particle| mean + (p.theta[j] - mean) * shrink;
                    last.particles.iter().filter(|p| of(p) < *t).map(|p| p.weight).sum()
                };
                ranks.push(below(1.0));
                narrow.push(below(0.5));
            }
        }
        let chi2 = |ranks: &[f64]| -> (f64, [f64; 5]) {
            let edges = [0.1, 0.3, 0.7, 0.9, 1.0 + 1e-12];
            let expected = [0.1, 0.2, 0.4, 0.2, 0.1];
            let mut counts = [0.0; 5];
            for r in ranks {
                counts[edges.iter().position(|e| r < e).unwrap()] += 1.0;
            }
            let n = ranks.len() as f64;
            (counts.iter().zip(expected).map(|(c, p)| (c - n * p).powi(2) / (n * p)).sum(), counts)
        };
        let (got, counts) = chi2(&ranks);
        assert!(got < 13.28, "chi-square {got:.2} of counts {counts:?}, ranks {ranks:?}");
        let (too_narrow, counts) = chi2(&narrow);
        assert!(too_narrow > 13.28, "a posterior half as wide passes: {too_narrow:.2} of {counts:?}");
    }

    const SELECT: &str = r#"{"name": "select", "model": {"table": {"speed_rpm": SPEED}},
        "simulation": {"skip_s": 8, "dt_s": 0.002, "elements": 4},
        "calibration": {"data": "DATA", "observed": ["surface_torque_nm"],
          "noise": {"surface_torque_nm": 50},
          "parameters": {"bit.friction": {"dist": "uniform", "min": 0.35, "max": 0.6},
                         "bit.static_torque_nm": {"dist": "uniform", "min": 4000, "max": 6500},
                         "bit.static_friction": {"dist": "uniform", "min": 0.7, "max": 1.0}},
          "models": {"bit.law": ["threshold", "stribeck"]},
          "particles": 100, "generations": 5, "seed": 4}}"#;

    /// Model selection: a log made with the Stribeck law in stick-slip (50 rpm) gives
    /// it a posterior probability above 0.9; at 150 rpm, where both laws settle to the
    /// same kinetic torque (exp(-v / v_s) is 2e-7) and the window leaves the start-up
    /// out, the two stay about equally likely.
    #[test]
    fn the_law_that_made_the_log_is_selected_where_the_laws_differ() {
        for (speed, check) in [("50", 0.9..=1.0), ("150", 0.3..=0.7)] {
            let template = plan(&SELECT.replace("SPEED", speed), &times(24.0, 50.0));
            let log = synthetic(&template, 1, vec![0.45, 5400.0, 0.85], 0);
            let found = found(&plan(&SELECT.replace("SPEED", speed), &log));
            let p = found.generations.last().unwrap().model_probabilities[1];
            assert!(check.contains(&p), "at {speed} rpm: p(stribeck) = {p} ({})", found.stopped);
        }
    }
}
