//! Combining the parts of a sharded study (`stickslip run --shard K/N`) into the tables
//! of a single-machine run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use polars::prelude::*;

use crate::design::Plan;
use crate::error::StudyError;
use crate::execution::{RunConfig, finish, prepare};
use crate::identity::Identity;
use crate::spec::Study;
use crate::tables;

fn invalid(message: String) -> StudyError {
    StudyError::invalid("merge", message)
}

fn identity_of(dir: &Path) -> Result<Identity, StudyError> {
    if dir.join(".journal").exists() {
        return Err(invalid(format!(
            "{} is an unfinished shard: finish it with `run --shard ... --resume`",
            dir.display()
        )));
    }
    let path = dir.join("study.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| invalid(format!("{}: no finished shard here ({e})", dir.display())))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| invalid(format!("{}: {e}", path.display())))?;
    let identity: Identity = value
        .get("identity")
        .cloned()
        .and_then(|v| serde_json::from_value(v).ok())
        .ok_or_else(|| invalid(format!("{}: not written by a run of stickslip", path.display())))?;
    if identity.shard.is_none() {
        return Err(invalid(format!("{} holds a whole study, not a shard", dir.display())));
    }
    Ok(identity)
}

/// What a merge wrote.
#[derive(Clone, Debug)]
pub struct Merged {
    /// Where the tables went.
    pub dir: PathBuf,
    /// Samples of the study.
    pub samples: u64,
    /// What a reader of the tables should know (as [`crate::execution::Report`]'s).
    pub warnings: Vec<String>,
}

/// Merges the shard directories `dirs` into `out` (default: the directory that holds
/// the first shard). Refuses parts of different studies, missing shards and duplicates,
/// naming them.
pub fn merge(
    dirs: &[PathBuf],
    out: Option<&Path>,
    provenance: Option<&crate::provenance::Provenance>,
) -> Result<Merged, StudyError> {
    let first_dir = dirs.first().ok_or_else(|| invalid("give the shard directories to merge".into()))?;
    let first = identity_of(first_dir)?;
    let count = first.shard.expect("checked").count;
    let mut seen: BTreeMap<u64, &PathBuf> = BTreeMap::new();
    for dir in dirs {
        let id = identity_of(dir)?;
        if id.hash != first.hash || id.study != first.study {
            let diffs = first.differences(&Identity { shard: first.shard, ..id.clone() }, 4);
            return Err(invalid(format!(
                "{} and {} are parts of different studies ({})",
                first_dir.display(),
                dir.display(),
                diffs.join("; ")
            )));
        }
        let shard = id.shard.expect("checked");
        if shard.count != count {
            return Err(invalid(format!(
                "{} is shard {}/{} but {} is one of {count}",
                dir.display(),
                shard.index,
                shard.count,
                first_dir.display()
            )));
        }
        if let Some(other) = seen.insert(shard.index, dir) {
            return Err(invalid(format!(
                "shard {}/{count} is given twice: {} and {}",
                shard.index,
                other.display(),
                dir.display()
            )));
        }
    }
    let missing: Vec<String> = (0..count).filter(|k| !seen.contains_key(k)).map(|k| k.to_string()).collect();
    if !missing.is_empty() {
        return Err(invalid(format!("missing shard(s) {} of {count}", missing.join(", "))));
    }

    let study = Study::from_json(&first.study.to_string())?;
    let plan = Plan::new(study)?;
    let mut runs: Option<DataFrame> = None;
    for dir in seen.values() {
        let part = tables::read_parquet(&dir.join("runs.parquet"))?;
        match runs.as_mut() {
            None => runs = Some(part),
            Some(all) => {
                all.vstack_mut(&part).map_err(StudyError::table(dir))?;
            }
        }
    }
    let table = |source| StudyError::Table { path: "merged runs".into(), source };
    let runs =
        runs.expect("at least one shard").sort(["sample"], SortMultipleOptions::default()).map_err(table)?;
    let samples: Vec<u64> = tables::read_indices(&runs, "sample").map_err(table)?;
    if samples != (0..plan.samples()).collect::<Vec<_>>() {
        return Err(invalid(format!(
            "the shards hold {} rows where the study has {} samples",
            samples.len(),
            plan.samples()
        )));
    }

    let out = match out {
        Some(o) => o.to_path_buf(),
        None => first_dir.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf),
    };
    let (_, _lock) = prepare(&plan, &out, &RunConfig { force: false, ..RunConfig::default() })?;
    for dir in seen.values() {
        let series = dir.join("timeseries");
        if let Ok(entries) = std::fs::read_dir(&series) {
            let target = out.join("timeseries");
            std::fs::create_dir_all(&target).map_err(StudyError::io(&target))?;
            for e in entries.flatten() {
                if e.path().extension().is_some_and(|x| x == "parquet") {
                    let to = target.join(e.file_name());
                    std::fs::copy(e.path(), &to).map_err(StudyError::io(&to))?;
                }
            }
        }
    }
    let warnings = finish(&plan, runs, &out, &Identity::of(&plan, None), provenance.map(|p| p.finish(1)))?;
    Ok(Merged { dir: out, samples: plan.samples(), warnings })
}
