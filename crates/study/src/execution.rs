//! Running a study so that it survives: samples run on a thread pool and go to one
//! writer thread, which journals them in Parquet parts under `DIR/.journal/`; the final
//! tables are built from the journal, written under temporary names and renamed into
//! place, and the journal removed. After a crash (`kill -9` at any moment),
//! `--resume` runs only the samples the journal lacks, and the final tables equal those
//! of an uninterrupted run in every column but `wall_time_s`.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use polars::prelude::*;
use rayon::prelude::*;

use crate::design::Plan;
use crate::error::StudyError;
use crate::identity::{Identity, Shard};
use crate::runner::{Outcome, run_sample};
use crate::tables;

/// How to run a study.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// Threads (0: one per core).
    pub threads: usize,
    /// Continue an interrupted run from its journal.
    pub resume: bool,
    /// Discard whatever results the directory holds and start over.
    pub force: bool,
    /// Run only this shard of the samples.
    pub shard: Option<Shard>,
    /// Stop at the first failed sample.
    pub fail_fast: bool,
    /// How often the writer thread journals what it has, at the latest.
    pub journal_interval: Duration,
    /// How the run was made, recorded in study.json (none: nothing recorded).
    pub provenance: Option<crate::provenance::Provenance>,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            threads: 0,
            resume: false,
            force: false,
            shard: None,
            fail_fast: false,
            journal_interval: Duration::from_secs(2),
            provenance: None,
        }
    }
}

/// Where a run writes: the output directory, or `shard-K-of-N/` inside it for a shard.
pub fn results_dir(out_dir: &Path, shard: Option<Shard>) -> PathBuf {
    match shard {
        Some(s) => out_dir.join(s.dir_name()),
        None => out_dir.to_path_buf(),
    }
}

/// What a checked directory means for the run.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    /// Nothing of this study is there: run every sample.
    Fresh,
    /// An interrupted run of this study: these samples are done.
    Resume(BTreeSet<u64>),
    /// This study's results are there, complete (with `--resume`): nothing to run.
    Complete,
}

/// The final files of a run, which it writes and may replace: the one list of them.
const TABLES: [&str; 4] = ["runs.parquet", "summary.parquet", "sensitivity.parquet", "study.json"];

const JOURNAL: &str = ".journal";
const IDENTITY: &str = "identity.json";

/// The identity recorded in a file that stickslip wrote: a journal's identity.json, or
/// a finished run's study.json. A study.json without an `identity` field (written by an
/// earlier version) is identified from the study it holds. `None` for anything else.
fn read_identity(path: &Path) -> Option<Identity> {
    let text = std::fs::read_to_string(path).ok()?;
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    if let Some(identity) = value.get("identity") {
        return serde_json::from_value(identity.clone()).ok();
    }
    if value.get("engine_version").is_some() {
        let study = crate::spec::Study::from_json(&value.get("study")?.to_string()).ok()?;
        return Some(Identity::of(&Plan::new(study).ok()?, None));
    }
    serde_json::from_value(value).ok()
}

/// The journal parts in `dir`, in order.
fn parts(journal: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let mut parts: Vec<PathBuf> = match std::fs::read_dir(journal) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(StudyError::io(journal)(e)),
    };
    parts.sort();
    Ok(parts)
}

/// Every journaled row, sorted by sample.
fn journaled_runs(journal: &Path) -> Result<Option<DataFrame>, StudyError> {
    let mut all: Option<DataFrame> = None;
    for part in parts(journal)? {
        let df = tables::read_parquet(&part)?;
        match all.as_mut() {
            None => all = Some(df),
            Some(acc) => {
                acc.vstack_mut(&df).map_err(StudyError::table(&part))?;
            }
        }
    }
    match all {
        None => Ok(None),
        Some(df) => {
            Ok(Some(df.sort(["sample"], SortMultipleOptions::default()).map_err(StudyError::table(journal))?))
        }
    }
}

fn refusal(dir: &Path, what: &str, found: &Identity, wanted: &Identity) -> StudyError {
    let diffs = found.differences(wanted, 6);
    StudyError::invalid(
        "output.dir",
        format!(
            "{} holds {what} of another study ({}); use --force to start over, or another --out",
            dir.display(),
            if diffs.is_empty() { "its identity differs".to_string() } else { diffs.join("; ") }
        ),
    )
}

/// Whether `name` is a time series file a run writes (`sample-<i>.parquet`, or its
/// temporary `.tmp`).
pub(crate) fn is_series_file(name: &str) -> bool {
    let stem = name.strip_suffix(".tmp").unwrap_or(name);
    stem.strip_prefix("sample-")
        .and_then(|s| s.strip_suffix(".parquet"))
        .is_some_and(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
}

/// Removes what a run of stickslip wrote in `dir`, and nothing else: the tables and
/// study.json (only called once study.json is known to be ours, or absent), the
/// journal's parts and identity, and the time series files.
fn clear(dir: &Path) -> Result<(), StudyError> {
    for name in TABLES {
        let p = dir.join(name);
        if p.exists() {
            std::fs::remove_file(&p).map_err(StudyError::io(&p))?;
        }
    }
    let journal = dir.join(JOURNAL);
    if let Ok(entries) = std::fs::read_dir(&journal) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let ours = name.starts_with(IDENTITY) || (name.starts_with("part-") && name.contains(".parquet"));
            if ours {
                std::fs::remove_file(e.path()).map_err(StudyError::io(&e.path()))?;
            }
        }
        let _ = std::fs::remove_dir(&journal);
    }
    let series = dir.join("timeseries");
    if let Ok(entries) = std::fs::read_dir(&series) {
        for e in entries.flatten() {
            if is_series_file(&e.file_name().to_string_lossy()) {
                std::fs::remove_file(e.path()).map_err(StudyError::io(&e.path()))?;
            }
        }
        let _ = std::fs::remove_dir(&series);
    }
    Ok(())
}

/// Files in `dir` that a run would overwrite but that stickslip did not write.
fn foreign_files(dir: &Path, ours: bool) -> Vec<String> {
    if ours {
        return Vec::new();
    }
    TABLES.iter().filter(|name| dir.join(name).exists()).map(|name| name.to_string()).collect()
}

/// The lock a run holds on its output directory for as long as it lives: an advisory
/// lock on `DIR/.stickslip.lock`, which the kernel drops when the process ends however
/// it ends, so a kill never leaves a stale lock. The file holds the holder's pid.
#[derive(Debug)]
pub struct DirLock {
    _file: std::fs::File,
}

/// The lock file's name.
const LOCK: &str = ".stickslip.lock";

impl DirLock {
    /// Locks `dir` (creating it), or says which process holds it.
    pub fn acquire(dir: &Path) -> Result<DirLock, StudyError> {
        let refuse = |e: std::io::Error| {
            StudyError::invalid("output.dir", format!("cannot write to {}: {e}", dir.display()))
        };
        std::fs::create_dir_all(dir).map_err(refuse)?;
        let path = dir.join(LOCK);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(refuse)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                let holder = holder.trim();
                return Err(StudyError::invalid(
                    "output.dir",
                    format!(
                        "{} is in use by another run of stickslip (pid {}): wait for it to finish, or choose another --out",
                        dir.display(),
                        if holder.is_empty() { "unknown" } else { holder }
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(refuse(e)),
        }
        use std::io::{Seek, Write};
        file.set_len(0).map_err(refuse)?;
        file.seek(std::io::SeekFrom::Start(0)).map_err(refuse)?;
        write!(file, "{}", std::process::id()).map_err(refuse)?;
        file.flush().map_err(refuse)?;
        Ok(DirLock { _file: file })
    }
}

/// Checks `dir` against the study before any work, holding its lock (keep the lock for
/// the whole run): refuses a directory another run holds (naming its pid), another
/// study's results or journal (saying what differs), an interrupted run without
/// `--resume` or `--force`, and a directory that cannot be written.
pub fn prepare(plan: &Plan, dir: &Path, config: &RunConfig) -> Result<(Start, DirLock), StudyError> {
    let lock = DirLock::acquire(dir)?;
    let wanted = Identity::of(plan, config.shard);
    let journal = dir.join(JOURNAL);
    let in_journal = read_identity(&journal.join(IDENTITY));
    let finished = read_identity(&dir.join("study.json"));
    // Never overwrite or delete a file that stickslip did not write, --force or not.
    // Beside a journal of ours, the final tables are ours too: a run killed while it
    // renamed them into place (runs.parquet there, study.json not yet) left them.
    let foreign = foreign_files(dir, finished.is_some() || in_journal.is_some());
    if !foreign.is_empty() {
        return Err(StudyError::invalid(
            "output.dir",
            format!(
                "{} holds {} that stickslip did not write; choose another --out (or move them away)",
                dir.display(),
                foreign.join(", ")
            ),
        ));
    }
    let start = if config.force {
        Start::Fresh
    } else if let Some(found) = &in_journal {
        if !found.same_as(&wanted) {
            return Err(refusal(dir, "an interrupted run", found, &wanted));
        }
        if !config.resume {
            return Err(StudyError::invalid(
                "output.dir",
                format!(
                    "{} holds an interrupted run of this study: --resume to finish it, --force to start over",
                    dir.display()
                ),
            ));
        }
        let done = match journaled_runs(&journal)? {
            Some(runs) => tables::read_indices(&runs, "sample")
                .map_err(StudyError::table(&journal))?
                .into_iter()
                .collect(),
            None => BTreeSet::new(),
        };
        Start::Resume(done)
    } else if let Some(found) = &finished {
        if !found.same_as(&wanted) {
            return Err(refusal(dir, "the results", found, &wanted));
        }
        // The same study, finished: nothing to do (the caller says so); --force recomputes.
        Start::Complete
    } else {
        Start::Fresh
    };
    let refuse = |e: std::io::Error| {
        StudyError::invalid("output.dir", format!("cannot write to {}: {e}", dir.display()))
    };
    std::fs::create_dir_all(dir).map_err(refuse)?;
    let probe = dir.join(".stickslip-write-probe");
    std::fs::write(&probe, b"").map_err(refuse)?;
    std::fs::remove_file(&probe).map_err(refuse)?;
    if start == Start::Fresh {
        clear(dir)?;
    }
    Ok((start, lock))
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct Report {
    /// Samples of this run (the shard's, for a shard).
    pub samples: u64,
    /// Samples run now (the others came from the journal).
    pub ran: u64,
    /// Samples that failed, over all of them.
    pub failed: u64,
    /// The first failed sample and its reason.
    pub first_failure: Option<(u64, String)>,
    /// Where the tables are.
    pub out_dir: PathBuf,
    /// Wall time of the samples run now, s.
    pub wall_time_s: f64,
    /// Time the writer thread spent journaling, beside the samples (within
    /// `wall_time_s`), s.
    pub journal_time_s: f64,
    /// Time spent building and writing the final tables after the samples, s.
    pub finish_time_s: f64,
    /// What a reader of the tables should know (grid points whose period statistics
    /// leave out many stick-slip samples).
    pub warnings: Vec<String>,
    /// Threads of the pool, as it reports them.
    pub threads: usize,
}

/// The journal's writer: buffers outcomes, writes their time series, and journals a
/// part whenever `interval` has passed.
struct Writer<'a> {
    plan: &'a Plan,
    dir: &'a Path,
    journal: PathBuf,
    next_part: usize,
    buffer: Vec<Outcome>,
    last: Instant,
    interval: Duration,
    busy_s: f64,
}

impl Writer<'_> {
    fn take(&mut self, mut outcome: Outcome) -> Result<(), StudyError> {
        let start = Instant::now();
        if let Some(ts) = outcome.timeseries.take() {
            let dir = self.dir.join("timeseries");
            std::fs::create_dir_all(&dir).map_err(StudyError::io(&dir))?;
            tables::write_timeseries(&ts, &dir.join(format!("sample-{}.parquet", outcome.sample)))?;
        }
        self.buffer.push(outcome);
        self.busy_s += start.elapsed().as_secs_f64();
        if self.last.elapsed() >= self.interval {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), StudyError> {
        self.last = Instant::now();
        if self.buffer.is_empty() {
            return Ok(());
        }
        let start = Instant::now();
        let path = self.journal.join(format!("part-{:06}.parquet", self.next_part));
        let mut df = tables::runs_frame(self.plan, &self.buffer).map_err(StudyError::table(&path))?;
        tables::write_parquet(&mut df, &path)?;
        self.next_part += 1;
        self.buffer.clear();
        self.busy_s += start.elapsed().as_secs_f64();
        Ok(())
    }
}

/// Runs what `start` leaves to run and writes the final tables into `dir` (checked by
/// [`prepare`]). Calls `progress` after each sample.
pub fn execute(
    plan: &Plan,
    dir: &Path,
    config: &RunConfig,
    start: Start,
    progress: &(dyn Fn() + Sync),
) -> Result<Report, StudyError> {
    let identity = Identity::of(plan, config.shard);
    let journal = dir.join(JOURNAL);
    // The threads the pool has, as it reports them (RAYON_NUM_THREADS included).
    let mut threads = if config.threads == 0 { crate::runner::default_threads() } else { config.threads };
    let done = match start {
        Start::Complete => None,
        Start::Fresh => Some(BTreeSet::new()),
        Start::Resume(done) => Some(done),
    };
    let all: Vec<u64> = (0..plan.samples()).filter(|&i| config.shard.is_none_or(|s| s.holds(i))).collect();
    let mut ran = 0;
    let mut wall_time_s = 0.0;
    let mut journal_time_s = 0.0;
    if let Some(done) = done {
        std::fs::create_dir_all(&journal).map_err(StudyError::io(&journal))?;
        let id_path = journal.join(IDENTITY);
        let text = serde_json::to_string_pretty(&identity).expect("the identity serialises");
        tables::write_atomically(&id_path, |out| {
            use std::io::Write;
            writeln!(out, "{text}").map_err(StudyError::io(&id_path))
        })?;
        // Leftovers of a write that a crash cut short: temporary files in the journal,
        // and temporary time series (only ours: `sample-<i>.parquet.tmp`).
        for (dir, ours) in [(journal.clone(), true), (dir.join("timeseries"), false)] {
            if let Ok(entries) = std::fs::read_dir(&dir) {
                for e in entries.flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if name.ends_with(".tmp") && (ours || is_series_file(&name)) {
                        let _ = std::fs::remove_file(e.path());
                    }
                }
            }
        }
        let todo: Vec<u64> = all.iter().copied().filter(|i| !done.contains(i)).collect();
        let started = Instant::now();
        let stop = AtomicBool::new(false);
        let pool = crate::runner::pool(config.threads)?;
        threads = pool.current_num_threads();
        let (sender, receiver) = mpsc::channel::<Outcome>();
        let mut writer = Writer {
            plan,
            dir,
            journal: journal.clone(),
            next_part: parts(&journal)?.iter().filter_map(|p| part_number(p)).max().map_or(0, |n| n + 1),
            buffer: Vec::new(),
            last: Instant::now(),
            interval: config.journal_interval,
            busy_s: 0.0,
        };
        let written = std::thread::scope(|scope| {
            let handle = scope.spawn(move || -> Result<f64, StudyError> {
                for outcome in receiver {
                    writer.take(outcome)?;
                }
                writer.flush()?;
                Ok(writer.busy_s)
            });
            pool.install(|| {
                todo.par_iter().for_each_with(sender, |sender, &i| {
                    if stop.load(Ordering::Relaxed) {
                        return;
                    }
                    let outcome = run_sample(plan, i);
                    if config.fail_fast && !outcome.ok() {
                        stop.store(true, Ordering::Relaxed);
                    }
                    progress();
                    // The writer only stops early on an I/O error, reported below.
                    let _ = sender.send(outcome);
                });
            });
            handle.join().expect("the writer thread does not panic")
        })?;
        ran = todo.len() as u64;
        // The writer works beside the samples, so its time is part of this wall time too.
        wall_time_s = started.elapsed().as_secs_f64();
        journal_time_s = written;
    }

    let finishing = Instant::now();
    let runs = match journaled_runs(&journal)? {
        Some(runs) => runs,
        // A shard with no sample (more shards than samples) has empty tables.
        None if all.is_empty() => tables::runs_frame(plan, &[]).map_err(StudyError::table(dir))?,
        None => tables::read_parquet(&dir.join("runs.parquet"))?,
    };
    let statuses: Vec<(u64, bool, Option<String>)> = {
        let sample = tables::read_indices(&runs, "sample").map_err(StudyError::table(dir))?;
        let status = runs
            .column("status")
            .map_err(StudyError::table(dir))?
            .str()
            .map_err(StudyError::table(dir))?
            .clone();
        let error = runs
            .column("error")
            .map_err(StudyError::table(dir))?
            .str()
            .map_err(StudyError::table(dir))?
            .clone();
        sample
            .iter()
            .zip(status.iter())
            .zip(error.iter())
            .map(|((s, st), e)| (*s, st == Some("ok"), e.map(str::to_string)))
            .collect()
    };
    let failures: Vec<&(u64, bool, Option<String>)> = statuses.iter().filter(|(_, ok, _)| !ok).collect();
    let first_failure = failures.first().map(|(s, _, e)| (*s, e.clone().unwrap_or_default()));
    if config.fail_fast
        && let Some((sample, reason)) = &first_failure
    {
        return Err(StudyError::FailFast { sample: *sample, reason: reason.clone() });
    }
    if (statuses.len() as u64) < all.len() as u64 {
        return Err(StudyError::Incomplete { done: statuses.len() as u64, total: all.len() as u64 });
    }
    let provenance = config.provenance.as_ref().map(|p| p.finish(threads));
    let warnings = finish(plan, runs, dir, &identity, provenance)?;
    let finish_time_s = finishing.elapsed().as_secs_f64();
    if !failures.is_empty() && failures.len() == statuses.len() {
        let (sample, reason) = first_failure.clone().expect("there are failures");
        return Err(StudyError::AllFailed { count: statuses.len() as u64, sample, reason });
    }
    Ok(Report {
        samples: all.len() as u64,
        ran,
        failed: failures.len() as u64,
        first_failure,
        out_dir: dir.to_path_buf(),
        wall_time_s,
        journal_time_s,
        finish_time_s,
        warnings,
        threads,
    })
}

fn part_number(path: &Path) -> Option<usize> {
    path.file_stem()?.to_str()?.strip_prefix("part-")?.parse().ok()
}

/// Writes the final tables of a complete set of runs: runs.parquet, summary.parquet
/// (not for a shard: `merge` makes it), study.json with the identity; then removes the
/// journal. Returns the summary's warnings for the reader.
pub fn finish(
    plan: &Plan,
    mut runs: DataFrame,
    dir: &Path,
    identity: &Identity,
    provenance: Option<serde_json::Value>,
) -> Result<Vec<String>, StudyError> {
    let mut warnings = Vec::new();
    let runs_path = dir.join("runs.parquet");
    tables::write_parquet(&mut runs, &runs_path)?;
    if identity.shard.is_none() {
        let summary_path = dir.join("summary.parquet");
        let (mut summary, found) =
            crate::summary::summary_frame(plan, &runs).map_err(StudyError::table(&summary_path))?;
        warnings = found;
        tables::write_parquet(&mut summary, &summary_path)?;
        let sensitivity_path = dir.join("sensitivity.parquet");
        if let Some(mut sensitivity) = crate::sensitivity::sensitivity_frame(plan, &runs)
            .map_err(StudyError::table(&sensitivity_path))?
        {
            tables::write_parquet(&mut sensitivity, &sensitivity_path)?;
        }
    }
    let study_path = dir.join("study.json");
    let mut resolved = crate::resolved(plan, dir);
    resolved["identity"] = serde_json::to_value(identity).expect("the identity serialises");
    if let Some(p) = provenance {
        resolved["provenance"] = p;
    }
    let text = serde_json::to_string_pretty(&resolved).expect("the study serialises");
    tables::write_atomically(&study_path, |out| {
        use std::io::Write;
        writeln!(out, "{text}").map_err(StudyError::io(&study_path))
    })?;
    let journal = dir.join(JOURNAL);
    if journal.exists() {
        std::fs::remove_dir_all(&journal).map_err(StudyError::io(&journal))?;
    }
    Ok(warnings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_study_json_without_an_identity_is_identified_from_its_study() {
        let plan = Plan::new(
            crate::spec::Study::from_json(r#"{"name": "x", "grid": {"table.speed_rpm": [40, 80]}}"#).unwrap(),
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("stickslip-identity-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("study.json");
        std::fs::write(&path, crate::resolved(&plan, &dir).to_string()).unwrap();
        let found = read_identity(&path).unwrap();
        assert!(found.same_as(&Identity::of(&plan, None)));
        std::fs::write(&path, r#"{"name": "x"}"#).unwrap();
        assert!(read_identity(&path).is_none(), "a study file is not a result");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_our_series_files_are_recognised() {
        assert!(is_series_file("sample-12.parquet"));
        assert!(is_series_file("sample-0.parquet.tmp"));
        assert!(!is_series_file("sample-.parquet"));
        assert!(!is_series_file("notes.txt"));
        assert!(!is_series_file("sample-1-old.parquet"));
    }
}
