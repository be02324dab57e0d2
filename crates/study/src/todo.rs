//! The work list of a round of a run: what the orchestration (`run`) hands the pool
//! (`runner`).

use std::collections::BTreeSet;

use crate::shard::Shard;

/// The samples of a round: every sample of the run not done yet (a range, never held
/// in memory), or a list (a boundary study's bisections).
pub(crate) enum Todo {
    /// Samples 0..end of the shard, but those done.
    Range {
        /// One past the last sample.
        end: u64,
        /// The shard, if any.
        shard: Option<Shard>,
        /// Samples already journaled.
        done: BTreeSet<u64>,
        /// How many that leaves.
        count: u64,
    },
    /// These samples.
    List(Vec<u64>),
}

impl Todo {
    /// The samples to run.
    pub(crate) fn len(&self) -> u64 {
        match self {
            Todo::Range { count, .. } => *count,
            Todo::List(list) => list.len() as u64,
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
