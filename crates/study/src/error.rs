//! The study's errors, typed and carrying their data: invalid input or a refused
//! directory (exit status 2, nothing written), or a failure to run. Messages say what
//! is wrong in the library's terms; the command line adds which flag to use
//! ([`StudyError::is_invalid`] says which kind an error is).

use std::path::PathBuf;

use stickslip_dynamics::SimError;

/// What a directory held that belongs to another study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Held {
    /// An interrupted run's journal.
    Interrupted,
    /// Finished results.
    Finished,
}

/// Why shard directories could not be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No directory was given.
    #[error("give the shard directories to merge")]
    NoShards,
    /// A directory holds the results of a whole study.
    #[error("{0} holds a whole study, not a shard")]
    WholeStudy(PathBuf),
    /// Two directories hold parts of different studies.
    #[error("{} and {} are parts of different studies ({})", .first.display(), .other.display(), .differences.join("; "))]
    DifferentStudies {
        /// The first shard given.
        first: PathBuf,
        /// The one that differs.
        other: PathBuf,
        /// What differs.
        differences: Vec<String>,
    },
    /// Two shards were computed by different builds.
    #[error("{} was computed by stickslip {a} but {} by stickslip {b}: merge shards of one build", .first.display(), .other.display())]
    DifferentBuilds {
        /// The first shard given.
        first: PathBuf,
        /// The one that differs.
        other: PathBuf,
        /// The first one's engine.
        a: String,
        /// The other's.
        b: String,
    },
    /// Two directories split the study into different numbers of shards.
    #[error("{} is shard {index}/{count} but {} is one of {expected}", .dir.display(), .first.display())]
    ShardCount {
        /// The shard that differs.
        dir: PathBuf,
        /// Its index.
        index: u64,
        /// Its count.
        count: u64,
        /// The first shard given.
        first: PathBuf,
        /// The first shard's count.
        expected: u64,
    },
    /// A shard is given twice.
    #[error("shard {index}/{count} is given twice: {} and {}", .first.display(), .second.display())]
    Duplicate {
        /// The shard.
        index: u64,
        /// The shard count.
        count: u64,
        /// Its first directory.
        first: PathBuf,
        /// Its second directory.
        second: PathBuf,
    },
    /// Shards are missing.
    #[error("missing shard(s) {} of {count}", .missing.iter().map(u64::to_string).collect::<Vec<_>>().join(", "))]
    Missing {
        /// The missing shards.
        missing: Vec<u64>,
        /// The shard count.
        count: u64,
    },
    /// The shards' rows are not the study's samples.
    #[error("the shards hold {rows} rows where the study has {samples} samples")]
    Rows {
        /// Rows found.
        rows: u64,
        /// Samples of the study.
        samples: u64,
    },
}

/// The three kinds of [`StudyError`], from which the exit status follows: the input
/// (the study file, a flag) and the directory (refused, or not a study's) are 2 and
/// nothing is written; a failure to run is 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// The study or a flag is invalid.
    Input,
    /// The output or results directory is refused: in use, another study's, unfinished.
    Directory,
    /// The run failed: a write, a read of our own tables, a stop, every sample failing.
    Run,
}

/// Why a study could not be read, expanded, run or written.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study is invalid; `path` names the field (`random.parameters.bit.friction.std`).
    #[error("{}{message}", if path.is_empty() { String::new() } else { format!("{path}: ") })]
    Invalid {
        /// Dotted path of the offending field (empty for the file as a whole).
        path: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A shard is not `K/N` with 0 <= K < N.
    #[error("must be K/N with 0 <= K < N, got `{0}`")]
    BadShard(String),
    /// The thread pool could not be built.
    #[error("cannot start {threads} threads: {message}")]
    Threads {
        /// Threads asked for (0: one per core).
        threads: usize,
        /// rayon's reason.
        message: String,
    },
    /// A table file's name does not end in a format stickslip writes.
    #[error("{}: the file must end in .parquet or .csv", .0.display())]
    TableFormat(PathBuf),
    /// The output directory cannot be created or written.
    #[error("output.dir: cannot write to {}: {source}", .dir.display())]
    NotWritable {
        /// The directory.
        dir: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// Another run of stickslip holds the directory.
    #[error("output.dir: {} is in use by another run of stickslip (pid {})", .dir.display(), .pid.as_deref().unwrap_or("unknown"))]
    InUse {
        /// The directory.
        dir: PathBuf,
        /// The holder's pid, as its lock file says.
        pid: Option<String>,
    },
    /// The directory (or its lock file) was removed under a running run: another run
    /// may be writing there now.
    #[error(
        "output.dir: {} was removed, or its lock file deleted, while this run held it; this run stopped \
         and writes nothing more there (another run may own it now)",
        .dir.display()
    )]
    Replaced {
        /// The directory.
        dir: PathBuf,
    },
    /// A journal part's bytes are not those it was written with.
    #[error("journal part {name} {why}; it is set aside as {name}.damaged: --resume recomputes its samples")]
    DamagedPart {
        /// The part's file name.
        name: String,
        /// What is wrong with it.
        why: String,
    },
    /// The directory holds final tables that stickslip did not write.
    #[error("output.dir: {} holds {} that stickslip did not write", .dir.display(), .files.join(", "))]
    Foreign {
        /// The directory.
        dir: PathBuf,
        /// The files.
        files: Vec<String>,
    },
    /// The directory holds the results or journal of another study.
    #[error(
        "output.dir: {} holds {} of another study ({})",
        .dir.display(),
        match .held { Held::Interrupted => "an interrupted run", Held::Finished => "the results" },
        if .differences.is_empty() { "its identity differs".to_string() } else { .differences.join("; ") }
    )]
    OtherStudy {
        /// The directory.
        dir: PathBuf,
        /// What it holds.
        held: Held,
        /// What differs, one line each.
        differences: Vec<String>,
    },
    /// The directory holds an interrupted run of this study, and the run neither
    /// resumes nor replaces it.
    #[error("output.dir: {} holds an interrupted run of this study", .dir.display())]
    Interrupted {
        /// The directory.
        dir: PathBuf,
    },
    /// The directory holds an interrupted run of another build of stickslip.
    #[error("output.dir: {} holds an interrupted run of stickslip {found}; this is stickslip {wanted}", .dir.display())]
    OtherBuild {
        /// The directory.
        dir: PathBuf,
        /// The journal's engine.
        found: String,
        /// This engine.
        wanted: String,
    },
    /// The directory holds journal parts without the journal's identity.
    #[error("output.dir: {} holds journal parts without their identity.json: whose they are cannot be told", .dir.display())]
    JournalWithoutIdentity {
        /// The directory.
        dir: PathBuf,
    },
    /// Finished results were asked for where a run is going on.
    #[error(
        "{} is being written by a running run of stickslip (pid {}): its results are there once it finishes",
        .dir.display(),
        .pid.as_deref().unwrap_or("unknown")
    )]
    Running {
        /// The directory.
        dir: PathBuf,
        /// The holder's pid, as its lock file says.
        pid: Option<String>,
    },
    /// Finished results were asked for where a run is unfinished.
    #[error("{} holds an unfinished run (its journal is there)", .dir.display())]
    Unfinished {
        /// The directory.
        dir: PathBuf,
    },
    /// Finished results were asked for where there are none.
    #[error(
        "{}: no study.json, so no finished results here ({source}); a directory that `stickslip run` wrote \
         holds them (a clone's committed results/ keep only some tables and figures: `stickslip run \
         studies/<name>.json` makes the rest)",
        .dir.display()
    )]
    NoResults {
        /// The directory.
        dir: PathBuf,
        /// Why study.json could not be read.
        source: std::io::Error,
    },
    /// A study.json that stickslip did not write.
    #[error("{}: not written by a run of stickslip", .path.display())]
    NotOurs {
        /// The file.
        path: PathBuf,
    },
    /// Shard directories could not be merged.
    #[error("merge: {0}")]
    Merge(#[from] MergeError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// polars could not build, read or write a table.
    #[error("{path}: {source}")]
    Table {
        /// The table's file.
        path: String,
        /// polars' reason.
        source: polars::error::PolarsError,
    },
    /// The run stopped at a failed sample, as asked.
    #[error("sample {sample} failed: {reason}")]
    FailFast {
        /// The failed sample.
        sample: u64,
        /// Its reason.
        reason: String,
    },
    /// The journal could not be written (the disk is full, say): the run stopped there.
    #[error("{source}; stopped after {ran} of {total} samples: what was journaled is kept")]
    JournalFailed {
        /// Samples computed before the pool stopped.
        ran: u64,
        /// Samples of the round.
        total: u64,
        /// The write that failed.
        source: Box<StudyError>,
    },
    /// The run was cancelled (a signal): what ran is in the journal.
    #[error("stopped: {done} of {total} samples are in the journal of {}", .dir.display())]
    Cancelled {
        /// Samples journaled.
        done: u64,
        /// Samples of the run.
        total: u64,
        /// The results directory.
        dir: PathBuf,
    },
    /// The run ended with samples missing from the journal.
    #[error("only {done} of {total} samples are in the journal")]
    Incomplete {
        /// Samples journaled.
        done: u64,
        /// Samples of the run.
        total: u64,
    },
    /// Every sample of the study failed.
    #[error("all {count} samples failed; the first (sample {sample}): {reason}")]
    AllFailed {
        /// Number of samples.
        count: u64,
        /// Index of the first failed sample.
        sample: u64,
        /// Its reason.
        reason: String,
    },
}

/// What a stopped run has safe in its journal, in words: `done` of `total` samples, or
/// for a boundary study (`boundary`) its runs alone (issue 26: "162 of 162 samples"
/// for a study of 228 runs: its bisections are asked for as the regimes are found, so
/// their number is not known until they are).
pub fn safe_in_journal(done: u64, total: u64, boundary: bool) -> String {
    if boundary {
        format!("{done} runs are safe (a boundary study's bisections are known only as it goes)")
    } else {
        format!("{done} of {total} samples are safe")
    }
}

impl StudyError {
    /// An invalid-input error at `path`.
    pub fn invalid(path: impl Into<String>, message: impl Into<String>) -> StudyError {
        StudyError::Invalid { path: path.into(), message: stickslip_dynamics::short_numbers(&message.into()) }
    }

    /// Maps an I/O error on `path` (`.map_err(StudyError::io(&path))`).
    pub fn io(path: &std::path::Path) -> impl Fn(std::io::Error) -> StudyError + '_ {
        move |source| StudyError::Io { path: path.display().to_string(), source }
    }

    /// Maps a polars error on the table at `path`.
    pub fn table(path: &std::path::Path) -> impl Fn(polars::error::PolarsError) -> StudyError + '_ {
        move |source| StudyError::Table { path: path.display().to_string(), source }
    }

    /// Which group the error belongs to. The match names every variant, so a new one
    /// must be placed in a group (and so given its exit status) where it is added.
    pub fn group(&self) -> Group {
        use StudyError as E;
        match self {
            E::Invalid { .. } | E::BadShard(_) | E::Threads { .. } | E::TableFormat(_) => Group::Input,
            E::NotWritable { .. }
            | E::InUse { .. }
            | E::Foreign { .. }
            | E::OtherStudy { .. }
            | E::Interrupted { .. }
            | E::OtherBuild { .. }
            | E::JournalWithoutIdentity { .. }
            | E::Running { .. }
            | E::Unfinished { .. }
            | E::NoResults { .. }
            | E::NotOurs { .. }
            | E::Merge(_) => Group::Directory,
            E::Io { .. }
            | E::Table { .. }
            | E::FailFast { .. }
            | E::Incomplete { .. }
            | E::Cancelled { .. }
            | E::JournalFailed { .. }
            | E::AllFailed { .. }
            | E::Replaced { .. }
            | E::DamagedPart { .. } => Group::Run,
        }
    }

    /// Whether this is invalid input or a refused directory (exit status 2, nothing
    /// written) rather than a failure to run (1).
    pub fn is_invalid(&self) -> bool {
        self.group() != Group::Run
    }
}

/// Why a sample has no metrics (its `error` column is this, displayed).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampleError {
    /// The sample's values do not make a valid model.
    #[error("invalid parameters: {0}")]
    Parameters(String),
    /// The simulation failed, at a time and in a field.
    #[error(transparent)]
    Simulation(#[from] SimError),
    /// The simulation panicked: a bug, which fails this sample and not the study.
    #[error("internal error (please report it): the simulation panicked: {0}")]
    Panic(String),
}

/// The panic of a simulation as a sample's error.
pub(crate) fn panicked(panic: Box<dyn std::any::Any + Send>) -> SampleError {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_default();
    SampleError::Panic(what)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 22: the exit status follows from the error's group, which every variant
    /// names (a new variant no longer becomes exit status 2 by default).
    #[test]
    fn the_exit_status_follows_from_the_group() {
        let input = StudyError::invalid("bit.friction", "must be > 0");
        assert_eq!(input.group(), Group::Input);
        let dir = StudyError::InUse { dir: "out".into(), pid: None };
        assert_eq!(dir.group(), Group::Directory);
        let run = StudyError::Io { path: "out".into(), source: std::io::Error::other("disk full") };
        assert_eq!(run.group(), Group::Run);
        assert!(input.is_invalid() && dir.is_invalid() && !run.is_invalid());
    }
}
