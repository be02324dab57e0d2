//! Shards: deterministic parts of a study's samples, run apart and merged.

use serde::{Deserialize, Serialize};

use crate::error::StudyError;

/// One of N deterministic parts of a study's samples: those with index % count == index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, from 0.
    pub index: u64,
    /// N.
    pub count: u64,
}

impl Shard {
    /// Parses `K/N` (0 <= K < N).
    pub fn parse(text: &str) -> Result<Shard, StudyError> {
        let bad = || StudyError::BadShard(text.to_string());
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (k.trim().parse::<u64>().map_err(|_| bad())?, n.trim().parse::<u64>().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether sample `i` belongs to this shard.
    pub fn holds(&self, i: u64) -> bool {
        i % self.count == self.index
    }
}
