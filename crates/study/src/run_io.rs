//! What a run of a study is given ([`RunConfig`]) and what it tells and gives back
//! ([`Progress`], [`Begin`], [`Ran`], [`Report`]): shared by `run`, `calibrate` and
//! the front ends.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::results::Mode;
use crate::shard::Shard;

/// How to run a study.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// The output directory (default: the study's `output.dir`, else `results/<name>/`).
    pub out: Option<PathBuf>,
    /// Threads (0: one per core).
    pub threads: usize,
    /// What to make of results already in the directory.
    pub mode: Mode,
    /// Run only this shard of the samples (into `shard-K-of-N/` of the directory).
    pub shard: Option<Shard>,
    /// Stop at the first failed sample.
    pub fail_fast: bool,
    /// How often the writer thread journals what it has, at the latest.
    pub journal_interval: Duration,
    /// How the run was made, recorded in study.json (none: nothing recorded).
    pub provenance: Option<crate::provenance::Provenance>,
    /// Set (by a signal handler, say) to stop: no sample starts after it, what ran is
    /// journaled, and the run ends with [`crate::StudyError::Cancelled`].
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            out: None,
            threads: 0,
            mode: Mode::New,
            shard: None,
            fail_fast: false,
            journal_interval: Duration::from_secs(2),
            provenance: None,
            cancel: None,
        }
    }
}

/// What a run says before its first sample.
#[derive(Clone, Debug)]
pub struct Begin<'a> {
    /// The results directory.
    pub dir: &'a Path,
    /// Samples of this run (the shard's, for a shard).
    pub samples: u64,
    /// Of those, the samples already in the journal.
    pub done: u64,
    /// Threads of the pool, as it reports them.
    pub threads: usize,
    /// What the claim of the directory found that the user should know.
    pub notes: &'a [String],
}

/// Who watches a run: told when it begins, and after every sample.
pub trait Progress: Sync {
    /// The directory is claimed and the pool built; no sample has run yet.
    fn begin(&self, _begin: &Begin) {}
    /// A sample is done.
    fn sample(&self) {}
    /// A new round adds `runs` to the run (a boundary study's bisections).
    fn more(&self, _runs: u64) {}
}

/// Nobody watches.
pub struct Silent;

impl Progress for Silent {}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct Report {
    /// Samples of this run (the shard's, for a shard), bisections included.
    pub samples: u64,
    /// Samples run now (the others came from the journal).
    pub ran: u64,
    /// What a boundary study's runs were.
    pub boundary: Option<BoundaryRuns>,
    /// Samples that failed, over all of them.
    pub failed: u64,
    /// The first failed sample and its reason.
    pub first_failure: Option<(u64, String)>,
    /// Where the tables are.
    pub out_dir: PathBuf,
    /// runs.parquet, with the `status` and `error` of every sample.
    pub runs_path: PathBuf,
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
    /// What the run found that its reader sees first (a calibration's posterior).
    pub notes: Vec<String>,
    /// Threads of the pool, as it reports them.
    pub threads: usize,
}

/// The runs of a boundary study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundaryRuns {
    /// Runs of the scan.
    pub scan: u64,
    /// Runs of the bisections.
    pub bisect: u64,
    /// The runs a grid at the boundary's tolerance would have taken.
    pub grid_equivalent: u64,
}

/// How a run ended.
#[derive(Clone, Debug)]
pub enum Ran {
    /// The directory already held this study's finished results: nothing was done.
    AlreadyComplete(PathBuf),
    /// The samples ran and the final tables are written.
    Finished(Report),
}
