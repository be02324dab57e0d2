//! The results directory (docs/study.md section 2): the one owner of its layout. A run
//! claims it for a plan and a mode (locking it, and checking what it holds); readers
//! open a finished one. Nothing else in stickslip knows a file name of it.
//!
//! ```text
//! DIR/runs.parquet, summary.parquet, sensitivity.parquet, study.json   the final tables
//! DIR/convergence.parquet                                              numerical error bars
//! DIR/timeseries/sample-<i>.parquet                                    the time series
//! DIR/.journal/identity.json, part-<k>.parquet                         an unfinished run
//! DIR/figures/, DIR/report.html, DIR/csv/                              drawn and exported
//! DIR/.stickslip.lock                                                  held while a run lives
//! DIR/shard-K-of-N/                                                    one shard's directory
//! ```

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use polars::prelude::DataFrame;

use crate::design::Plan;
use crate::error::{Held, StudyError};
use crate::identity::Identity;
use crate::journal::Journal;
use crate::lock::DirLock;
use crate::shard::Shard;
use crate::spec::Study;
use crate::tables;

const RUNS: &str = "runs.parquet";
const SUMMARY: &str = "summary.parquet";
const SENSITIVITY: &str = "sensitivity.parquet";
const BOUNDARY: &str = "boundary.parquet";
const BOUNDARY_SUMMARY: &str = "boundary_summary.parquet";
const CONVERGENCE: &str = "convergence.parquet";
const POSTERIOR: &str = "posterior.parquet";
const CALIBRATION: &str = "calibration.parquet";
const PREDICTIVE: &str = "predictive.parquet";
const STUDY: &str = "study.json";
/// The final files of a run, which it writes and may replace: the one list of them.
const FINAL: [&str; 10] = [
    RUNS,
    SUMMARY,
    SENSITIVITY,
    BOUNDARY,
    BOUNDARY_SUMMARY,
    CONVERGENCE,
    POSTERIOR,
    CALIBRATION,
    PREDICTIVE,
    STUDY,
];
const SERIES: &str = "timeseries";
const JOURNAL: &str = ".journal";
const FIGURES: &str = "figures";
const REPORT: &str = "report.html";
const CSV: &str = "csv";

/// A table of a finished study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Table {
    /// runs.parquet: one row per sample.
    Runs,
    /// summary.parquet: one row per grid point.
    Summary,
    /// sensitivity.parquet: the Sobol' indices (a sensitivity study only).
    Sensitivity,
    /// boundary.parquet: every transition found (a boundary study only).
    Boundary,
    /// boundary_summary.parquet: the critical value per grid point (a boundary study only).
    BoundarySummary,
    /// convergence.parquet: the numerical error bars (a study with `convergence`, or
    /// after `stickslip converge`).
    Convergence,
    /// posterior.parquet: every generation's particles (a calibration only).
    Posterior,
    /// calibration.parquet: model probabilities, parameter posteriors and generations
    /// (a calibration only).
    Calibration,
    /// predictive.parquet: the log and the posterior draws' series (a calibration only).
    Predictive,
}

impl Table {
    /// Every table, in the order `export` writes them.
    pub const ALL: [Table; 9] = [
        Table::Runs,
        Table::Summary,
        Table::Sensitivity,
        Table::Boundary,
        Table::BoundarySummary,
        Table::Convergence,
        Table::Posterior,
        Table::Calibration,
        Table::Predictive,
    ];

    /// Whether every finished study has this table (a calibration has no summary).
    pub fn always(self) -> bool {
        matches!(self, Table::Runs)
    }
}

impl Table {
    /// The table's name without its extension (`runs`, `summary`, `sensitivity`).
    pub fn stem(self) -> &'static str {
        match self {
            Table::Runs => "runs",
            Table::Summary => "summary",
            Table::Sensitivity => "sensitivity",
            Table::Boundary => "boundary",
            Table::BoundarySummary => "boundary_summary",
            Table::Convergence => "convergence",
            Table::Posterior => "posterior",
            Table::Calibration => "calibration",
            Table::Predictive => "predictive",
        }
    }

    fn file(self) -> &'static str {
        match self {
            Table::Runs => RUNS,
            Table::Summary => SUMMARY,
            Table::Sensitivity => SENSITIVITY,
            Table::Boundary => BOUNDARY,
            Table::BoundarySummary => BOUNDARY_SUMMARY,
            Table::Convergence => CONVERGENCE,
            Table::Posterior => POSTERIOR,
            Table::Calibration => CALIBRATION,
            Table::Predictive => PREDICTIVE,
        }
    }
}

/// How a run treats results already in its directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Start on an empty directory (or this study's finished results: nothing to do).
    New,
    /// Continue this study's interrupted run.
    Resume,
    /// Replace whatever results of stickslip the directory holds.
    Force,
}

/// What a claimed directory means for the run.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    /// Nothing of this study is there: run every sample.
    Fresh,
    /// An interrupted run of this study: these samples are done.
    Resume(BTreeSet<u64>),
    /// This study's results are there, complete: nothing to run.
    Complete,
}

/// Where a study writes: `out` if given, else the study's `output.dir`, else
/// `results/<name>/`; for a shard, its `shard-K-of-N/` inside that.
pub fn location(study: &Study, out: Option<&Path>, shard: Option<Shard>) -> PathBuf {
    let dir = match (out, &study.output.dir) {
        (Some(dir), _) => dir.to_path_buf(),
        (None, Some(dir)) => PathBuf::from(dir),
        (None, None) => Path::new("results").join(&study.name),
    };
    match shard {
        Some(s) => dir.join(format!("shard-{}-of-{}", s.index, s.count)),
        None => dir,
    }
}

/// The study held by a file stickslip wrote as study.json (the study under its `study`
/// key, next to `engine_version`), or `None` for any other JSON.
pub(crate) fn study_in_results(value: &serde_json::Value) -> Option<&serde_json::Value> {
    value.get("engine_version")?;
    value.get("study")
}

/// The study of a study.json that a run wrote (`None` for any other file), parsed from
/// the text itself so that the grid keeps the order its axes were written in (a JSON
/// value's object would sort them by name).
pub(crate) fn study_of_results(text: &str) -> Option<Result<Study, StudyError>> {
    #[derive(serde::Deserialize)]
    struct Holder {
        #[serde(rename = "engine_version")]
        _engine_version: serde::de::IgnoredAny,
        study: Study,
    }
    if let Ok(h) = serde_json::from_str::<Holder>(text) {
        return Some(Ok(h.study));
    }
    // Not as this version writes it: a results file gets the study's own message.
    let value: serde_json::Value = serde_json::from_str(text).ok()?;
    Some(Study::from_json(&study_in_results(&value)?.to_string()))
}

/// The identity recorded in a file that stickslip wrote: a journal's identity.json, or
/// a finished run's study.json. A study.json without an `identity` field (written by an
/// earlier version) is identified from the study it holds. `None` for anything else.
fn read_identity(path: &Path) -> Option<Identity> {
    let text = std::fs::read_to_string(path).ok()?;
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    if let Some(identity) = value.get("identity") {
        return serde_json::from_value(identity.clone()).ok();
    }
    if study_in_results(&value).is_some() {
        let study = study_of_results(&text)?.ok()?;
        return Some(Identity::of(&Plan::new(study).ok()?, None));
    }
    serde_json::from_value(value).ok()
}

/// Whether `name` is a time series file a run writes (`sample-<i>.parquet`, or a
/// temporary of one).
fn is_series_file(name: &str) -> bool {
    series_sample(name).is_some() || tables::is_temporary_of(name, |n| series_sample(n).is_some())
}

/// The sample of a time series file's name, `sample-<i>.parquet`.
fn series_sample(name: &str) -> Option<u64> {
    let n = name.strip_prefix("sample-")?.strip_suffix(".parquet")?;
    if n.is_empty() || !n.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    n.parse().ok()
}

/// A study's results directory, claimed for a run (locked for as long as the value
/// lives) or opened to read finished results.
#[derive(Debug)]
pub struct ResultsDir {
    dir: PathBuf,
    /// The lock of a claimed directory; `None` for one opened to read.
    lock: Option<DirLock>,
    /// What the claim found and did that the user should know (damaged journal parts).
    notes: Vec<String>,
}

impl ResultsDir {
    /// Claims `dir` for `plan` (run whole, or as `shard`) in `mode`, before any work,
    /// holding its lock: refuses a directory another run holds (naming its pid), another
    /// study's results or journal (saying what differs), an interrupted run without
    /// [`Mode::Resume`] or [`Mode::Force`], files stickslip did not write, and a
    /// directory that cannot be written. With [`Mode::Force`], or for a fresh start,
    /// what an earlier run of stickslip wrote there is removed.
    pub fn claim(
        plan: &Plan,
        dir: &Path,
        shard: Option<Shard>,
        mode: Mode,
        engine: Option<String>,
    ) -> Result<(ResultsDir, Start), StudyError> {
        let wanted = Identity::of(plan, shard).built_by(engine);
        let lock = match DirLock::acquire(dir) {
            Ok(lock) => lock,
            // A directory that cannot be written (a read-only mount) that holds this
            // study's finished results, and no journal: they are complete, nothing to do.
            Err(e @ StudyError::NotWritable { .. }) => {
                let results = ResultsDir { dir: dir.to_path_buf(), lock: None, notes: Vec::new() };
                let complete = mode == Mode::New
                    && !results.journal_dir().exists()
                    && read_identity(&results.study_path()).is_some_and(|found| found.same_as(&wanted));
                return if complete { Ok((results, Start::Complete)) } else { Err(e) };
            }
            Err(e) => return Err(e),
        };
        let mut results = ResultsDir { dir: dir.to_path_buf(), lock: Some(lock), notes: Vec::new() };
        let in_journal = Journal::identity(&results.journal_dir());
        // Parts whose identity is gone cannot be told apart from another study's: they
        // are kept until the user says otherwise.
        if in_journal.is_none() && mode != Mode::Force && Journal::has_parts(&results.journal_dir()) {
            return Err(StudyError::JournalWithoutIdentity { dir: dir.to_path_buf() });
        }
        let finished = read_identity(&results.study_path());
        // Never overwrite or delete a file that stickslip did not write, --force or not.
        // Beside a journal of ours, the final tables are ours too: a run killed while it
        // renamed them into place (runs.parquet there, study.json not yet) left them.
        if finished.is_none() && in_journal.is_none() {
            // Where no trace of ours is (results, or a journal, even one without its
            // identity), a time series by our name is the user's too.
            let series = if results.journal_dir().exists() { Vec::new() } else { results.series() };
            let series = series.into_iter().map(|(i, _)| format!("{SERIES}/sample-{i}.parquet"));
            let foreign: Vec<String> = FINAL
                .iter()
                .filter(|name| dir.join(name).exists())
                .map(|name| name.to_string())
                .chain(series)
                .collect();
            if !foreign.is_empty() {
                return Err(StudyError::Foreign { dir: dir.to_path_buf(), files: foreign });
            }
        }
        let other = |found: &Identity, held: Held| StudyError::OtherStudy {
            dir: dir.to_path_buf(),
            held,
            differences: found.differences(&wanted, 6),
        };
        let start = if mode == Mode::Force {
            Start::Fresh
        } else if let Some(found) = &in_journal {
            if !found.same_as(&wanted) {
                return Err(other(found, Held::Interrupted));
            }
            if mode != Mode::Resume {
                return Err(StudyError::Interrupted { dir: dir.to_path_buf() });
            }
            // A journal is finished by the build that began it: another's rows would
            // mix two engines in one table.
            if found.other_build(&wanted) {
                return Err(StudyError::OtherBuild {
                    dir: dir.to_path_buf(),
                    found: found.engine.clone().unwrap_or_default(),
                    wanted: wanted.engine.clone().unwrap_or_default(),
                });
            }
            let (done, notes) = Journal::recover(&results.journal_dir())?;
            results.notes = notes;
            Start::Resume(done)
        } else if let Some(found) = &finished {
            if found.same_as(&wanted) {
                Start::Complete
            } else {
                match crate::grow::Growth::of(found, &wanted, plan) {
                    Ok(Some(growth)) => {
                        let runs = results.read(Table::Runs)?;
                        let mut journal = results.journal(&wanted)?;
                        let kept = growth.seed(plan, runs, &mut journal).map_err(StudyError::table(dir))?;
                        results.notes.push(format!(
                            "the study grows from {} to {} replicates per grid point: {} runs of the finished \
                             results are kept, the others run now",
                            growth.from,
                            growth.to,
                            kept.len()
                        ));
                        Start::Resume(kept)
                    }
                    Ok(None) => return Err(other(found, Held::Finished)),
                    Err(why) => {
                        let mut e = other(found, Held::Finished);
                        if let StudyError::OtherStudy { differences, .. } = &mut e {
                            *differences = vec![why];
                        }
                        return Err(e);
                    }
                }
            }
        } else {
            Start::Fresh
        };
        let refuse = |source| StudyError::NotWritable { dir: dir.to_path_buf(), source };
        let probe = dir.join(".stickslip-write-probe");
        std::fs::write(&probe, b"").map_err(refuse)?;
        std::fs::remove_file(&probe).map_err(refuse)?;
        match (start == Start::Fresh, mode) {
            // --force replaces: what is there stays until the new tables are committed
            // (write_final removes what they leave over); only a journal, which the
            // new run must not read, goes now.
            (true, Mode::Force) => Journal::remove(&results.journal_dir())?,
            (true, _) => results.clear()?,
            (false, _) => {}
        }
        Ok((results, start))
    }

    /// Fails if this claimed directory was replaced under the run, or its lock file
    /// deleted.
    pub(crate) fn check_held(&self) -> Result<(), StudyError> {
        self.lock.as_ref().map_or(Ok(()), |l| l.probe().check())
    }

    /// Opens the finished results in `dir` to read them (no lock): refuses a directory
    /// without a study.json of stickslip's, or with an unfinished run's journal.
    pub fn open(dir: &Path) -> Result<(ResultsDir, Identity), StudyError> {
        let results = ResultsDir { dir: dir.to_path_buf(), lock: None, notes: Vec::new() };
        if results.journal_dir().exists() {
            if let Some(pid) = crate::lock::holder(dir) {
                return Err(StudyError::Running { dir: dir.to_path_buf(), pid });
            }
            // An interrupted run that never began to commit (a killed --force) left the
            // finished results beside it as they were: those can be read.
            let intact = !crate::journal::committing(&results.journal_dir())
                && read_identity(&results.study_path()).is_some();
            if !intact {
                return Err(StudyError::Unfinished { dir: dir.to_path_buf() });
            }
        }
        let path = results.study_path();
        if let Err(source) = std::fs::metadata(&path) {
            return Err(StudyError::NoResults { dir: dir.to_path_buf(), source });
        }
        let identity = read_identity(&path).ok_or_else(|| StudyError::NotOurs { path: path.clone() })?;
        Ok((results, identity))
    }

    /// Opens the finished results in `dir` to rewrite them in place, holding its lock
    /// (`stickslip converge`): refuses what [`ResultsDir::open`] refuses, and a run that
    /// began since `open` looked.
    pub(crate) fn open_locked(dir: &Path) -> Result<(ResultsDir, Identity), StudyError> {
        let (mut results, identity) = ResultsDir::open(dir)?;
        results.lock = Some(DirLock::acquire(dir)?);
        // Asked again under the lock: a run may have begun since `open` looked.
        if results.journal_dir().exists() {
            return Err(StudyError::Unfinished { dir: dir.to_path_buf() });
        }
        Ok((results, identity))
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// What claiming the directory found that the user should know.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    fn study_path(&self) -> PathBuf {
        self.dir.join(STUDY)
    }

    fn journal_dir(&self) -> PathBuf {
        self.dir.join(JOURNAL)
    }

    /// The path of a table.
    pub fn table_path(&self, table: Table) -> PathBuf {
        self.dir.join(table.file())
    }

    /// Whether the directory has `table` (sensitivity.parquet is only there for a
    /// sensitivity study).
    pub fn has(&self, table: Table) -> bool {
        self.table_path(table).exists()
    }

    /// Reads a table.
    pub fn read(&self, table: Table) -> Result<DataFrame, StudyError> {
        tables::read_parquet(&self.table_path(table))
    }

    /// Reads a table into plain columns.
    pub fn columns(&self, table: Table) -> Result<tables::Columns, StudyError> {
        tables::read_columns(&self.table_path(table))
    }

    /// study.json as written, with the resolved study, the identity and the provenance.
    pub fn study_json(&self) -> Result<serde_json::Value, StudyError> {
        let path = self.study_path();
        let text = std::fs::read_to_string(&path).map_err(StudyError::io(&path))?;
        serde_json::from_str(&text).map_err(|_| StudyError::NotOurs { path })
    }

    /// The plan of the study the directory holds, as its run expanded it.
    pub fn plan(&self) -> Result<Plan, StudyError> {
        let path = self.study_path();
        let text = std::fs::read_to_string(&path).map_err(StudyError::io(&path))?;
        Plan::new(study_of_results(&text).ok_or(StudyError::NotOurs { path })??)
    }

    /// The time series files of the run, by sample: only the files it writes.
    pub fn series(&self) -> Vec<(u64, PathBuf)> {
        let dir = self.dir.join(SERIES);
        let mut found: Vec<(u64, PathBuf)> = std::fs::read_dir(&dir)
            .map(|entries| {
                entries
                    .flatten()
                    .filter_map(|e| series_sample(&e.file_name().to_string_lossy()).map(|i| (i, e.path())))
                    .collect()
            })
            .unwrap_or_default();
        found.sort();
        found
    }

    /// Where the time series of sample `i` goes.
    pub(crate) fn series_path(&self, i: u64) -> PathBuf {
        self.dir.join(SERIES).join(format!("sample-{i}.parquet"))
    }

    /// Where a run keeps sample i's new time series until its commit: in the journal,
    /// so that the old results' series stay as they are until the new tables replace
    /// them (issue 28).
    pub(crate) fn staged_series_path(&self, i: u64) -> PathBuf {
        crate::journal::staged_series(&self.journal_dir()).join(format!("sample-{i}.parquet"))
    }

    /// Moves the staged time series into place (each file in one rename), before
    /// study.json commits them.
    fn commit_series(&self) -> Result<(), StudyError> {
        let staged = crate::journal::staged_series(&self.journal_dir());
        let Ok(entries) = std::fs::read_dir(&staged) else { return Ok(()) };
        let target = self.dir.join(SERIES);
        for e in entries.flatten() {
            let Some(i) = series_sample(&e.file_name().to_string_lossy()) else { continue };
            self.check_held()?;
            std::fs::create_dir_all(&target).map_err(StudyError::io(&target))?;
            std::fs::rename(e.path(), self.series_path(i)).map_err(StudyError::io(&e.path()))?;
        }
        Ok(())
    }

    /// Where the figures go.
    pub fn figures_dir(&self) -> PathBuf {
        self.dir.join(FIGURES)
    }

    /// Where the report goes.
    pub fn report_path(&self) -> PathBuf {
        self.dir.join(REPORT)
    }

    /// Where `export` writes CSV by default.
    pub fn csv_dir(&self) -> PathBuf {
        self.dir.join(CSV)
    }

    /// Opens the journal of this run to append to, with `identity`, removing what a
    /// crash cut short (temporary files of ours).
    pub(crate) fn journal(&self, identity: &Identity) -> Result<Journal, StudyError> {
        debug_assert!(self.lock.is_some(), "only a claimed directory is written");
        for series in [self.dir.join(SERIES), crate::journal::staged_series(&self.journal_dir())] {
            tables::remove_temporaries(&series, |name| series_sample(name).is_some());
        }
        tables::remove_temporaries(&self.dir, |name| FINAL.contains(&name));
        Journal::open(&self.journal_dir(), identity, self.lock.as_ref().map(DirLock::probe))
    }

    /// How many rows the journal holds, without reading them.
    pub(crate) fn journaled_rows(&self) -> Result<u64, StudyError> {
        Journal::count(&self.journal_dir())
    }

    /// Every journaled row, sorted by sample (`None` without a journal part).
    pub(crate) fn journaled(&self) -> Result<Option<DataFrame>, StudyError> {
        Journal::read(&self.journal_dir())
    }

    /// Writes `tables`, a complete set of final tables (the study's, computed by
    /// [`crate::finish`], or a calibration's), each as it is handed, and commits them:
    /// study.json with the identity and provenance, after the staged series; then
    /// removes what they leave over, and the journal.
    pub(crate) fn write_final(
        &self,
        plan: &Plan,
        tables: Vec<(Table, &mut DataFrame)>,
        identity: &Identity,
        provenance: Option<serde_json::Value>,
    ) -> Result<(), StudyError> {
        debug_assert!(self.lock.is_some(), "only a claimed directory is written");
        self.check_held()?;
        // From here the final tables change: a reader must not take them for the old
        // run's until study.json commits them.
        if self.journal_dir().exists() {
            crate::journal::mark_committing(&self.journal_dir())?;
        }
        let mut written = Vec::new();
        for (table, df) in tables {
            self.check_held()?;
            tables::write_parquet(df, &self.table_path(table))?;
            written.push(table);
        }
        self.commit(plan, identity, provenance, &written)
    }

    /// Commits the final tables `written`: study.json with the identity and provenance,
    /// after the staged series; then removes what they leave over, and the journal.
    fn commit(
        &self,
        plan: &Plan,
        identity: &Identity,
        provenance: Option<serde_json::Value>,
        written: &[Table],
    ) -> Result<(), StudyError> {
        let path = self.study_path();
        let mut resolved = crate::resolved(plan, &self.dir);
        resolved.identity = Some(serde_json::to_value(identity).expect("the identity serialises"));
        resolved.provenance = provenance;
        self.commit_series()?;
        self.check_held()?;
        tables::write_json(&path, &resolved)?;
        // Committed: what an earlier run left that these tables do not replace goes now.
        self.remove_leftovers(plan, identity, written)?;
        Journal::remove(&self.journal_dir())
    }

    /// After a commit, removes the files of ours that the committed run did not write:
    /// the tables other than `written` (of another kind of study), and time series of
    /// samples it did not keep.
    fn remove_leftovers(
        &self,
        plan: &Plan,
        identity: &Identity,
        written: &[Table],
    ) -> Result<(), StudyError> {
        for table in Table::ALL {
            let path = self.table_path(table);
            if !written.contains(&table) && path.exists() {
                std::fs::remove_file(&path).map_err(StudyError::io(&path))?;
            }
        }
        for (i, path) in self.series() {
            if plan.timeseries.binary_search(&i).is_err() || !plan.in_shard(identity.shard, i) {
                std::fs::remove_file(&path).map_err(StudyError::io(&path))?;
            }
        }
        Ok(())
    }

    /// Copies the time series of `from` (a finished shard) into this directory.
    pub(crate) fn copy_series_from(&self, from: &ResultsDir) -> Result<(), StudyError> {
        for (i, file) in from.series() {
            let to = self.series_path(i);
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(StudyError::io(parent))?;
            }
            std::fs::copy(&file, &to).map_err(StudyError::io(&to))?;
        }
        Ok(())
    }

    /// Removes what a run of stickslip wrote here, and nothing else: the final tables
    /// (only called once study.json is known to be ours, or absent), the journal, and
    /// the time series files.
    fn clear(&self) -> Result<(), StudyError> {
        for name in FINAL {
            let p = self.dir.join(name);
            if p.exists() {
                std::fs::remove_file(&p).map_err(StudyError::io(&p))?;
            }
        }
        Journal::remove(&self.journal_dir())?;
        let series = self.dir.join(SERIES);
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_study_json_without_an_identity_is_identified_from_its_study() {
        let plan =
            Plan::new(Study::from_json(r#"{"name": "x", "grid": {"table.speed_rpm": [40, 80]}}"#).unwrap())
                .unwrap();
        let dir = std::env::temp_dir().join(format!("stickslip-identity-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(STUDY);
        std::fs::write(&path, serde_json::to_string(&crate::resolved(&plan, &dir)).unwrap()).unwrap();
        let found = read_identity(&path).unwrap();
        assert!(found.same_as(&Identity::of(&plan, None)));
        std::fs::write(&path, r#"{"name": "x"}"#).unwrap();
        assert!(read_identity(&path).is_none(), "a study file is not a result");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_our_series_files_are_recognised() {
        assert!(is_series_file("sample-12.parquet"));
        assert!(is_series_file("sample-0.parquet.123-4.stickslip-tmp"));
        // A user's file of that shape, not ours.
        assert!(!is_series_file("sample-0.parquet.tmp"));
        assert!(!is_series_file("sample-0.parquet.x-4.stickslip-tmp"));
        assert!(!is_series_file("sample-.parquet"));
        assert!(!is_series_file("notes.txt"));
        assert!(!is_series_file("sample-1-old.parquet"));
        assert_eq!(series_sample("sample-12.parquet"), Some(12));
    }

    #[test]
    fn a_shard_writes_inside_the_study_directory() {
        let study = Study::from_json(r#"{"name": "x"}"#).unwrap();
        assert_eq!(location(&study, None, None), Path::new("results/x"));
        assert_eq!(
            location(&study, Some(Path::new("o")), Some(Shard { index: 1, count: 3 })),
            Path::new("o/shard-1-of-3")
        );
    }
}
