//! The journal of an unfinished run, `DIR/.journal/`: `identity.json` (whose results
//! these are) and Parquet parts `part-<k>-<checksum>.parquet` with the rows of
//! runs.parquet for the samples done so far. Parts are written whole under a temporary
//! name and renamed, so a crash at any moment leaves only whole parts; the name carries
//! the FNV-1a hash of the part's bytes, recorded in the same rename, so that a part
//! altered on disk (a flipped bit) is told from a sound one before its rows are trusted.
//! The rows of the sound parts are the samples that `--resume` need not run again.
//! `series/` holds the run's new time series until the commit moves them into place.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use polars::prelude::DataFrame;

use crate::columns;
use crate::design::Plan;
use crate::error::StudyError;
use crate::hash::fnv1a;
use crate::identity::Identity;
use crate::lock::LockProbe;
use crate::runner::Outcome;
use crate::tables;

const IDENTITY: &str = "identity.json";

/// The run's new time series, until the commit moves them into place.
const STAGED_SERIES: &str = "series";

/// Written when a run begins to put its final tables in place: until then the tables
/// beside the journal are a finished run's (a `--force` over them), untouched.
const COMMITTING: &str = "committing";

/// Marks the journal in `dir` as committing (before the first final table is renamed).
pub(crate) fn mark_committing(dir: &Path) -> Result<(), StudyError> {
    tables::write_text(&dir.join(COMMITTING), "")
}

/// Whether the run of the journal in `dir` began to commit.
pub(crate) fn committing(dir: &Path) -> bool {
    dir.join(COMMITTING).exists()
}

/// Where the journal in `dir` keeps the run's new time series.
pub(crate) fn staged_series(dir: &Path) -> PathBuf {
    dir.join(STAGED_SERIES)
}

/// A run's journal, open to append parts to.
pub(crate) struct Journal {
    dir: PathBuf,
    next_part: usize,
    /// The run's lock, checked before every write: a run whose directory was replaced
    /// under it stops.
    probe: Option<LockProbe>,
}

impl Journal {
    /// Opens the journal in `dir` (creating it) for `identity`, removing the temporary
    /// files of a write that a crash cut short.
    pub(crate) fn open(
        dir: &Path,
        identity: &Identity,
        probe: Option<LockProbe>,
    ) -> Result<Journal, StudyError> {
        if let Some(p) = &probe {
            p.check()?;
        }
        std::fs::create_dir_all(dir).map_err(StudyError::io(dir))?;
        tables::write_json(&dir.join(IDENTITY), identity)?;
        tables::remove_temporaries(dir, |name| name == IDENTITY || name.starts_with("part-"));
        let next_part = parts(dir)?.iter().filter_map(|p| part_number(p)).max().map_or(0, |n| n + 1);
        Ok(Journal { dir: dir.to_path_buf(), next_part, probe })
    }

    /// Fails if the run's directory was replaced under it (its lock file is no longer
    /// the one it holds).
    pub(crate) fn check(&self) -> Result<(), StudyError> {
        self.probe.as_ref().map_or(Ok(()), LockProbe::check)
    }

    /// `result`, or the directory's replacement where that is why a write failed (the
    /// directory removed between the check and the write).
    pub(crate) fn guard<T>(&self, result: Result<T, StudyError>) -> Result<T, StudyError> {
        match result {
            Err(e) => Err(self.check().err().unwrap_or(e)),
            ok => ok,
        }
    }

    /// The identity of the journal in `dir`, if there is one.
    pub(crate) fn identity(dir: &Path) -> Option<Identity> {
        let text = std::fs::read_to_string(dir.join(IDENTITY)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Appends the rows of `outcomes` as one part.
    pub(crate) fn append(&mut self, plan: &Plan, outcomes: &[Outcome]) -> Result<(), StudyError> {
        let mut df = crate::frames::runs_frame(plan, outcomes).map_err(StudyError::table(&self.dir))?;
        self.append_rows(&mut df)
    }

    /// Appends rows of runs.parquet (a grown study's kept runs) as one part.
    pub(crate) fn append_rows(&mut self, rows: &mut DataFrame) -> Result<(), StudyError> {
        self.check()?;
        let bytes = tables::parquet_bytes(rows, &self.dir)?;
        let path = self.dir.join(format!("part-{:06}-{:016x}.parquet", self.next_part, fnv1a(&bytes)));
        self.guard(tables::write_bytes(&bytes, &path))?;
        self.next_part += 1;
        Ok(())
    }

    /// Every journaled row in `dir`, sorted by sample (`None` without a part). A part
    /// whose bytes are not those its name records is set aside as `.damaged` and named
    /// in the error: `--resume` recomputes its samples.
    pub(crate) fn read(dir: &Path) -> Result<Option<DataFrame>, StudyError> {
        let parts = parts(dir)?;
        if parts.is_empty() {
            return Ok(None);
        }
        for part in &parts {
            if let Err(why) = verify(part) {
                let name = set_aside(part)?;
                return Err(StudyError::DamagedPart { name, why });
            }
        }
        tables::read_stacked(&parts, dir).map(Some)
    }

    /// The rows journaled in `dir`, counted from the parts' footers (no row is read:
    /// a signal's report stays in flat memory whatever the journal holds).
    pub(crate) fn count(dir: &Path) -> Result<u64, StudyError> {
        let mut rows = 0u64;
        for part in parts(dir)? {
            rows += tables::parquet_rows(&part)?;
        }
        Ok(rows)
    }

    /// Whether `dir` holds journal parts.
    pub(crate) fn has_parts(dir: &Path) -> bool {
        parts(dir).is_ok_and(|p| !p.is_empty())
    }

    /// Reads the journal in `dir` to resume it, each part once: the samples the parts
    /// hold, and a note for each part that cannot be read (truncated or empty: a disk
    /// that failed under it), which is set aside as `<part>.damaged` so that its samples
    /// run again.
    pub(crate) fn recover(dir: &Path) -> Result<(BTreeSet<u64>, Vec<String>), StudyError> {
        let (mut done, mut notes) = (BTreeSet::new(), Vec::new());
        for part in parts(dir)? {
            // Only the sample column: a resume holds the indices, not the rows.
            let read = verify(&part).and_then(|()| {
                let rows = tables::read_parquet_columns(&part, &[columns::SAMPLE])
                    .map_err(|e| format!("cannot be read ({e})"))?;
                tables::read_indices(&rows, columns::SAMPLE).map_err(|e| format!("cannot be read ({e})"))
            });
            match read {
                Ok(samples) => done.extend(samples),
                Err(why) => {
                    let name = set_aside(&part)?;
                    notes.push(format!(
                        "journal part {name} {why}; set aside as {name}.damaged, its samples run again"
                    ));
                }
            }
        }
        Ok((done, notes))
    }

    /// Removes the journal in `dir`. It is first renamed to `.journal.removed` (one
    /// atomic step: a kill after it leaves no journal to resume from, a kill before it
    /// the whole journal), then emptied; a leftover of a kill in between is removed
    /// here too.
    pub(crate) fn remove(dir: &Path) -> Result<(), StudyError> {
        let removed = dir.with_extension("removed");
        if dir.exists() {
            if removed.exists() {
                empty(&removed)?;
            }
            std::fs::rename(dir, &removed).map_err(StudyError::io(dir))?;
        }
        empty(&removed)
    }
}

/// Removes the journal's own files from `dir` (a journal set aside for removal), then
/// the directory if nothing else is in it.
fn empty(dir: &Path) -> Result<(), StudyError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(IDENTITY)
            || name.starts_with(COMMITTING)
            || (name.starts_with("part-") && name.contains(".parquet"))
        {
            std::fs::remove_file(e.path()).map_err(StudyError::io(&e.path()))?;
        }
    }
    // Staged series that no commit took (a --force that was given up).
    let staged = staged_series(dir);
    if let Ok(entries) = std::fs::read_dir(&staged) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with("sample-") {
                std::fs::remove_file(e.path()).map_err(StudyError::io(&e.path()))?;
            }
        }
        let _ = std::fs::remove_dir(&staged);
    }
    let _ = std::fs::remove_dir(dir);
    Ok(())
}

/// The journal parts in `dir`, in order.
fn parts(dir: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let mut parts: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "parquet") && part_number(p).is_some())
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(StudyError::io(dir)(e)),
    };
    parts.sort();
    Ok(parts)
}

/// The number of part `part-<k>-<checksum>.parquet`.
fn part_number(path: &Path) -> Option<usize> {
    let rest = path.file_stem()?.to_str()?.strip_prefix("part-")?;
    rest.split('-').next()?.parse().ok()
}

/// Whether the part's bytes are those its name records.
fn verify(part: &Path) -> Result<(), String> {
    let stem = part.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
    let Some(recorded) = stem.split('-').nth(2).and_then(|h| u64::from_str_radix(h, 16).ok()) else {
        return Err("has no checksum in its name".to_string());
    };
    let bytes = std::fs::read(part).map_err(|e| format!("cannot be read ({e})"))?;
    if fnv1a(&bytes) != recorded {
        return Err("does not match its checksum (altered on disk)".to_string());
    }
    Ok(())
}

/// Renames a damaged part to `<name>.damaged`; returns its name.
fn set_aside(part: &Path) -> Result<String, StudyError> {
    let aside = part.with_extension("parquet.damaged");
    std::fs::rename(part, &aside).map_err(StudyError::io(part))?;
    Ok(part.file_name().unwrap_or_default().to_string_lossy().into_owned())
}

/// The journal's writer, on its own thread: writes each outcome's time series as it
/// comes, buffers the rows, and appends a part whenever `interval` has passed.
pub(crate) struct Writer<'a> {
    plan: &'a Plan,
    journal: Journal,
    series: Box<dyn Fn(u64) -> PathBuf + Send + 'a>,
    buffer: Vec<Outcome>,
    last: Instant,
    interval: Duration,
    busy_s: f64,
}

impl<'a> Writer<'a> {
    /// A writer to `journal`, writing sample i's time series to `series(i)`.
    pub(crate) fn new(
        plan: &'a Plan,
        journal: Journal,
        series: impl Fn(u64) -> PathBuf + Send + 'a,
        interval: Duration,
    ) -> Writer<'a> {
        Writer {
            plan,
            journal,
            series: Box::new(series),
            buffer: Vec::new(),
            last: Instant::now(),
            interval,
            busy_s: 0.0,
        }
    }

    /// Takes one outcome.
    pub(crate) fn take(&mut self, mut outcome: Outcome) -> Result<(), StudyError> {
        let start = Instant::now();
        if let Some(ts) = outcome.timeseries.take() {
            self.journal.check()?;
            let path = (self.series)(outcome.sample);
            if let Some(dir) = path.parent() {
                self.journal.guard(std::fs::create_dir_all(dir).map_err(StudyError::io(dir)))?;
            }
            self.journal.guard(tables::write_timeseries(&ts, outcome.sample, &path))?;
        }
        self.buffer.push(outcome);
        self.busy_s += start.elapsed().as_secs_f64();
        if self.last.elapsed() >= self.interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Appends what is buffered.
    pub(crate) fn flush(&mut self) -> Result<(), StudyError> {
        self.last = Instant::now();
        if self.buffer.is_empty() {
            return Ok(());
        }
        let start = Instant::now();
        self.journal.append(self.plan, &self.buffer)?;
        self.buffer.clear();
        self.busy_s += start.elapsed().as_secs_f64();
        Ok(())
    }

    /// Seconds spent writing so far.
    pub(crate) fn busy_s(&self) -> f64 {
        self.busy_s
    }
}
