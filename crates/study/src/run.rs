//! Running a study so that it survives (docs/study.md section 3): claim the results
//! directory, run what is left on the pool, journal every outcome, write the final
//! tables. After a crash (`kill -9` at any moment), a run in [`Mode::Resume`] runs only
//! the samples the journal lacks, and the final tables equal those of an uninterrupted
//! run in every column but `wall_time_s`.

use std::collections::BTreeSet;
use std::path::Path;

use polars::prelude::DataFrame;
use std::sync::mpsc;
use std::time::Instant;

use crate::design::Plan;
use crate::error::StudyError;
use crate::identity::Identity;
use crate::journal::Writer;
use crate::results::{Mode, ResultsDir, Start, Table, location};
pub use crate::run_io::{Begin, BoundaryRuns, Progress, Ran, Report, RunConfig, Silent};
use crate::runner::{self, Outcome};
use crate::shard::Shard;
use crate::tables;
use crate::todo::Todo;

/// Runs `plan` as `config` says: claims its directory, runs the samples the directory
/// lacks on a pool, journals them, and writes the final tables.
pub fn run(plan: &Plan, config: &RunConfig, progress: &dyn Progress) -> Result<Ran, StudyError> {
    if plan.calibration.is_some() {
        return crate::calibrate::run(plan, config, progress);
    }
    let dir = location(&plan.study, config.out.as_deref(), config.shard);
    let engine = config.provenance.as_ref().map(|p| p.engine());
    let (results, start) = ResultsDir::claim(plan, &dir, config.shard, config.mode, engine.clone())?;
    if start == Start::Complete && config.mode != Mode::Resume {
        return Ok(Ran::AlreadyComplete(dir));
    }
    let identity = Identity::of(plan, config.shard).built_by(engine);
    let pool = runner::pool(config.threads)?;
    let rounds = run_rounds(plan, config, &results, &start, &identity, &pool, progress)?;
    commit(plan, config, &results, &identity, rounds).map(Ran::Finished)
}

/// What the rounds of a run did.
struct Rounds {
    /// The samples known up front (every sample, or a boundary study's scan).
    samples: u64,
    /// Samples run now.
    ran: u64,
    wall_time_s: f64,
    journal_time_s: f64,
    threads: usize,
}

/// Runs what `start` leaves to do on `pool`, journaling every outcome: every sample at
/// once, or a boundary study's scan and then one bisection depth at a time, each asked
/// for by the regimes that came before.
fn run_rounds(
    plan: &Plan,
    config: &RunConfig,
    results: &ResultsDir,
    start: &Start,
    identity: &Identity,
    pool: &rayon::ThreadPool,
    progress: &dyn Progress,
) -> Result<Rounds, StudyError> {
    // Counted, never listed, since a study may have 2^40 samples.
    let samples = known_up_front(plan, config.shard);
    let threads = pool.current_num_threads();
    let mut todo = match start {
        Start::Fresh => still_wanted(plan, config.shard, None)?,
        // The claim read the journal's samples already; a boundary study needs their
        // regimes too.
        Start::Resume(done) if plan.boundary.is_none() => range(plan, config.shard, done.clone()),
        Start::Resume(_) => still_wanted(plan, config.shard, results.journaled()?.as_ref())?,
        Start::Complete => Todo::List(Vec::new()),
    };
    let done = match start {
        Start::Resume(done) => done.len() as u64,
        _ => 0,
    };
    let dir = results.path();
    let begin = Begin { dir, samples: samples.max(done + todo.len()), done, threads, notes: results.notes() };
    progress.begin(&begin);
    let started = Instant::now();
    let (mut ran, mut journal_time_s) = (0u64, 0.0);
    while !todo.is_empty() {
        if ran > 0 {
            progress.more(todo.len());
        }
        let journal = results.journal(identity)?;
        let writer = Writer::new(plan, journal, |i| results.staged_series_path(i), config.journal_interval);
        let cancel = config.cancel.as_deref();
        let (busy_s, stopped) = run_journaled(pool, plan, &todo, config.fail_fast, cancel, writer, progress)?;
        journal_time_s += busy_s;
        ran += todo.len();
        if stopped || plan.boundary.is_none() {
            break;
        }
        todo = still_wanted(plan, config.shard, results.journaled()?.as_ref())?;
    }
    if config.cancel.as_ref().is_some_and(|c| c.load(std::sync::atomic::Ordering::SeqCst)) {
        let done = results.journaled_rows()?;
        return Err(StudyError::Cancelled { done, total: samples.max(done), dir: dir.to_path_buf() });
    }
    // The writer works beside the samples, so its time is part of this wall time too.
    Ok(Rounds { samples, ran, wall_time_s: started.elapsed().as_secs_f64(), journal_time_s, threads })
}

/// Checks that the journal (or the finished tables) hold every run, and writes the
/// final tables from them.
fn commit(
    plan: &Plan,
    config: &RunConfig,
    results: &ResultsDir,
    identity: &Identity,
    rounds: Rounds,
) -> Result<Report, StudyError> {
    let finishing = Instant::now();
    let dir = results.path();
    let samples = rounds.samples;
    let runs = match results.journaled()? {
        Some(runs) => runs,
        // A shard with no sample (more shards than samples) has empty tables.
        None if samples == 0 => crate::frames::runs_frame(plan, &[]).map_err(StudyError::table(dir))?,
        None => results.read(Table::Runs)?,
    };
    let (runs, dropped) = once_each(plan, config.shard, runs).map_err(StudyError::table(dir))?;
    let tally = tables::Tally::of(&runs).map_err(StudyError::table(dir))?;
    if config.fail_fast
        && let Some((sample, reason)) = &tally.first_failure
    {
        return Err(StudyError::FailFast { sample: *sample, reason: reason.clone() });
    }
    let expected = expected_runs(plan, config.shard, &runs, samples)?;
    if tally.rows < expected {
        return Err(StudyError::Incomplete { done: tally.rows, total: expected });
    }
    let boundary = plan.boundary.as_ref().map(|b| {
        let lines = (0..b.lines).filter(|&l| config.shard.is_none_or(|s| s.holds(l))).count() as u64;
        BoundaryRuns {
            scan: samples,
            bisect: tally.rows - samples,
            grid_equivalent: b.grid_equivalent(lines),
        }
    });
    let provenance = config.provenance.as_ref().map(|p| p.finish(rounds.threads));
    // The numerical error bars: their samples rerun at every level (not journaled: they
    // are recomputed on a resume, and a shard leaves them to the merge).
    let refinement = match (&plan.study.convergence, config.shard) {
        (Some(c), None) => Some(crate::convergence::refine(plan, c, &runner::pool(rounds.threads)?)),
        _ => None,
    };
    let mut warnings = crate::finish::finish(results, plan, runs, identity, provenance, refinement.as_ref())?;
    if dropped > 0 {
        warnings.insert(
            0,
            format!("{dropped} journal rows repeated a sample or named none of this run's: each sample is kept once"),
        );
    }
    if tally.rows > 0 && tally.failed == tally.rows {
        let (sample, reason) = tally.first_failure.clone().expect("there are failures");
        return Err(StudyError::AllFailed { count: tally.rows, sample, reason });
    }
    Ok(Report {
        samples: tally.rows,
        ran: rounds.ran,
        boundary,
        failed: tally.failed,
        first_failure: tally.first_failure,
        runs_path: results.table_path(Table::Runs),
        out_dir: dir.to_path_buf(),
        wall_time_s: rounds.wall_time_s,
        journal_time_s: rounds.journal_time_s,
        finish_time_s: finishing.elapsed().as_secs_f64(),
        warnings,
        notes: Vec::new(),
        threads: rounds.threads,
    })
}

/// How many of samples 0..end lie in `shard`.
fn in_shard(end: u64, shard: Option<Shard>) -> u64 {
    match shard {
        None => end,
        Some(s) if s.index >= end => 0,
        Some(s) => (end - 1 - s.index) / s.count + 1,
    }
}

/// The samples of the run known before it starts: every sample of the shard, or a
/// boundary study's scan of the shard's lines.
fn known_up_front(plan: &Plan, shard: Option<Shard>) -> u64 {
    match &plan.boundary {
        None => in_shard(plan.samples(), shard),
        Some(b) => in_shard(b.lines, shard) * b.scan.len() as u64,
    }
}

/// Every sample of the run but those `done`.
fn range(plan: &Plan, shard: Option<Shard>, done: BTreeSet<u64>) -> Todo {
    let end = plan.samples();
    let done_here = done.iter().filter(|&&i| i < end && plan.in_shard(shard, i)).count() as u64;
    let count = in_shard(end, shard) - done_here;
    Todo::Range { end, shard, done, count }
}

/// The runs still to do, given the rows journaled so far: every sample of the run not
/// done, or what a boundary study's lines ask for next.
fn still_wanted(plan: &Plan, shard: Option<Shard>, runs: Option<&DataFrame>) -> Result<Todo, StudyError> {
    let table = |e| StudyError::table(Path::new("the journal"))(e);
    let Some(b) = &plan.boundary else {
        let done: BTreeSet<u64> = match runs {
            Some(runs) => {
                tables::read_indices(runs, crate::columns::SAMPLE).map_err(table)?.into_iter().collect()
            }
            None => BTreeSet::new(),
        };
        return Ok(range(plan, shard, done));
    };
    let known = match runs {
        Some(runs) => crate::boundary::known(runs).map_err(table)?,
        None => Default::default(),
    };
    let lines = (0..b.lines).filter(|&l| shard.is_none_or(|s| s.holds(l)));
    Ok(Todo::List(crate::boundary::wanted(b, lines, &known)))
}

/// The rows of `runs` (sorted by sample) that belong in the final tables: each sample
/// of the run once (the first row of a repeated one: a journal part copied under
/// another name, two runs journaling into one directory), none that the run does not
/// have. Returns them and how many rows were left out.
fn once_each(
    plan: &Plan,
    shard: Option<Shard>,
    runs: DataFrame,
) -> polars::prelude::PolarsResult<(DataFrame, u64)> {
    let samples = tables::read_indices(&runs, crate::columns::SAMPLE)?;
    let asked: Option<std::collections::HashSet<u64>> = match &plan.boundary {
        None => None,
        Some(b) => {
            let known = crate::boundary::known(&runs)?;
            let lines = (0..b.lines).filter(|&l| shard.is_none_or(|s| s.holds(l)));
            Some(crate::boundary::asked(b, lines, &known).into_iter().collect())
        }
    };
    let belongs = |i: u64| match &asked {
        None => i < plan.samples() && plan.in_shard(shard, i),
        Some(asked) => asked.contains(&i),
    };
    let keep: Vec<bool> =
        samples.iter().enumerate().map(|(k, &i)| (k == 0 || samples[k - 1] != i) && belongs(i)).collect();
    let dropped = keep.iter().filter(|k| !**k).count() as u64;
    if dropped == 0 {
        return Ok((runs, 0));
    }
    Ok((tables::keep_rows(&runs, &keep)?, dropped))
}

/// The rows a complete run has: the `samples` known up front, or every run a boundary
/// study's lines asked for.
fn expected_runs(
    plan: &Plan,
    shard: Option<Shard>,
    runs: &DataFrame,
    samples: u64,
) -> Result<u64, StudyError> {
    let Some(b) = &plan.boundary else { return Ok(samples) };
    let known = crate::boundary::known(runs).map_err(StudyError::table(Path::new("runs")))?;
    let lines = (0..b.lines).filter(|&l| shard.is_none_or(|s| s.holds(l)));
    Ok(crate::boundary::asked(b, lines, &known).len() as u64)
}

/// Outcomes the pool may hand the writer ahead of it, at most.
const WRITER_BACKLOG: usize = 1024;

/// The backlog of a round of `samples`: no more slots than it has outcomes. The channel
/// sets up every slot as it is made (an outcome is several hundred bytes, so 1024 slots
/// are about 130 pages to fault in, 0.5 ms of a one-sample study).
fn writer_backlog(samples: u64) -> usize {
    usize::try_from(samples).unwrap_or(usize::MAX).clamp(1, WRITER_BACKLOG)
}

/// Runs `todo` on `pool` with `writer` on a thread of its own, journaling every
/// outcome; returns the writer's busy time, s, and whether fail-fast stopped the run.
fn run_journaled(
    pool: &rayon::ThreadPool,
    plan: &Plan,
    todo: &Todo,
    fail_fast: bool,
    cancel: Option<&std::sync::atomic::AtomicBool>,
    mut writer: Writer,
    progress: &dyn Progress,
) -> Result<(f64, bool), StudyError> {
    // Bounded: when the writer lags (a loaded machine), the pool waits for it instead
    // of heaping up outcomes.
    let (sender, receiver) = mpsc::sync_channel::<Outcome>(writer_backlog(todo.len()));
    std::thread::scope(|scope| {
        let handle = scope.spawn(move || -> Result<f64, StudyError> {
            tables::warm_up();
            for outcome in receiver {
                writer.take(outcome)?;
            }
            writer.flush()?;
            Ok(writer.busy_s())
        });
        let computed = std::sync::atomic::AtomicU64::new(0);
        let tick = || {
            computed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            progress.sample()
        };
        let stopped = runner::run_on_pool(pool, plan, todo, fail_fast, cancel, sender, &tick);
        match handle.join().expect("the writer thread does not panic") {
            Ok(busy_s) => Ok((busy_s, stopped)),
            // Nothing of this run is to be resumed there: say only that.
            Err(e @ StudyError::Replaced { .. }) => Err(e),
            // The pool stopped at the writer's failure: say how soon.
            Err(e) => Err(StudyError::JournalFailed {
                ran: computed.into_inner(),
                total: todo.len(),
                source: Box::new(e),
            }),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_writer_backlog_is_no_larger_than_the_round() {
        assert_eq!(writer_backlog(0), 1);
        assert_eq!(writer_backlog(1), 1);
        assert_eq!(writer_backlog(64), 64);
        assert_eq!(writer_backlog(1024), WRITER_BACKLOG);
        assert_eq!(writer_backlog(u64::MAX), WRITER_BACKLOG);
    }
}
