//! Combining the parts of a sharded study (`stickslip run --shard K/N`) into the tables
//! of a single-machine run.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::design::Plan;
use crate::error::{MergeError, StudyError};
use crate::identity::Identity;
use crate::results::{Mode, ResultsDir, Table};
use crate::spec::Study;
use crate::tables;

/// What a merge wrote.
#[derive(Clone, Debug)]
pub struct Merged {
    /// Where the tables went.
    pub dir: PathBuf,
    /// Samples of the study.
    pub samples: u64,
    /// What a reader of the tables should know (as [`crate::Report`]'s).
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
    let first_dir = dirs.first().ok_or(MergeError::NoShards)?;
    let mut shards: BTreeMap<u64, (&PathBuf, ResultsDir)> = BTreeMap::new();
    let mut first: Option<Identity> = None;
    for dir in dirs {
        let (results, id) = ResultsDir::open(dir)?;
        let shard = id.shard.ok_or_else(|| MergeError::WholeStudy(dir.clone()))?;
        let first = first.get_or_insert_with(|| id.clone());
        let expected = first.shard.expect("a shard").count;
        if id.hash != first.hash || id.study != first.study {
            let differences = first.differences(&Identity { shard: first.shard, ..id.clone() }, 4);
            return Err(MergeError::DifferentStudies {
                first: first_dir.clone(),
                other: dir.clone(),
                differences,
            }
            .into());
        }
        if id.other_build(first) {
            return Err(MergeError::DifferentBuilds {
                first: first_dir.clone(),
                other: dir.clone(),
                a: first.engine.clone().unwrap_or_default(),
                b: id.engine.clone().unwrap_or_default(),
            }
            .into());
        }
        if shard.count != expected {
            return Err(MergeError::ShardCount {
                dir: dir.clone(),
                index: shard.index,
                count: shard.count,
                first: first_dir.clone(),
                expected,
            }
            .into());
        }
        if let Some((other, _)) = shards.insert(shard.index, (dir, results)) {
            return Err(MergeError::Duplicate {
                index: shard.index,
                count: expected,
                first: other.clone(),
                second: dir.clone(),
            }
            .into());
        }
    }
    let first = first.expect("at least one shard");
    let count = first.shard.expect("a shard").count;
    let missing: Vec<u64> = (0..count).filter(|k| !shards.contains_key(k)).collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing { missing, count }.into());
    }

    let plan = Plan::new(Study::from_json(&first.study.to_string())?)?;
    let parts: Vec<PathBuf> = shards.values().map(|(_, r)| r.table_path(Table::Runs)).collect();
    let runs = tables::read_stacked(&parts, Path::new("the merged runs"))?;
    let samples = tables::read_indices(&runs, crate::columns::SAMPLE)
        .map_err(StudyError::table(Path::new("the merged runs")))?;
    // The shards' rows, sorted, are exactly the study's runs: every sample, or every run
    // a boundary study's lines ask for given the regimes found.
    let table = StudyError::table(Path::new("the merged runs"));
    let expected: Vec<u64> = match &plan.boundary {
        None => (0..plan.samples()).collect(),
        Some(b) => crate::boundary::asked(b, 0..b.lines, &crate::boundary::known(&runs).map_err(&table)?),
    };
    if samples != expected {
        return Err(MergeError::Rows { rows: samples.len() as u64, samples: expected.len() as u64 }.into());
    }

    let out = match out {
        Some(o) => o.to_path_buf(),
        None => first_dir.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf),
    };
    // A merge resumes its own interruption: a kill while it committed left this
    // study's journal identity beside some of the tables, and a rerun of the merge
    // completes them. The journal (its identity alone) marks the tables as ours until
    // study.json is in place.
    let engine = first.engine.clone();
    let (target, _) = ResultsDir::claim(&plan, &out, None, Mode::Resume, engine.clone())?;
    let identity = Identity::of(&plan, None).built_by(engine);
    target.journal(&identity)?;
    for (_, shard) in shards.values() {
        target.copy_series_from(shard)?;
    }
    let refinement = match &plan.study.convergence {
        Some(c) => Some(crate::convergence::refine(
            &plan,
            c,
            &crate::runner::pool(crate::runner::default_threads())?,
        )),
        None => None,
    };
    let provenance = provenance.map(|p| p.finish(1));
    let warnings = crate::finish::finish(&target, &plan, runs, &identity, provenance, refinement.as_ref())?;
    Ok(Merged { dir: out, samples: plan.samples(), warnings })
}
