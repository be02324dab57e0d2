//! Studies that grow (docs/study.md section 3): a finished study run again into its
//! directory with a larger `samples` of a nested design (Monte Carlo, Sobol', or a
//! sensitivity study's Saltelli design, whose first points at the larger size are the
//! points at the smaller) keeps the runs it has and runs only the new samples. The kept
//! rows go into the new run's journal under their new sample indices, so that the
//! finished tables are those of a fresh run at the larger size, bit for bit (but
//! `wall_time_s`), and a run killed while it grows resumes like any other.

use std::collections::BTreeSet;

use polars::prelude::*;

use crate::columns;
use crate::design::Plan;
use crate::identity::Identity;
use crate::journal::Journal;
use crate::random::Design;
use crate::spec::Study;
use crate::tables::{index_column, keep_rows, read_indices};

/// A finished study that `plan` grows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Growth {
    /// Replicates per grid point of the finished study.
    pub from: u64,
    /// Replicates per grid point of `plan`.
    pub to: u64,
}

impl Growth {
    /// Whether `found` (finished results) is `wanted` (of `plan`) at fewer samples of a
    /// design that grows. `Ok(None)`: the two differ otherwise; `Err`: they differ only
    /// in `samples`, but this study cannot grow, and why.
    pub(crate) fn of(found: &Identity, wanted: &Identity, plan: &Plan) -> Result<Option<Growth>, String> {
        let section = if plan.study.sensitivity.is_some() { "sensitivity" } else { "random" };
        let samples =
            |v: &serde_json::Value| v.get(section).and_then(|s| s.get("samples")).and_then(|n| n.as_u64());
        let (Some(old), Some(new)) = (samples(&found.study), samples(&wanted.study)) else {
            return Ok(None);
        };
        let mut grown = found.study.clone();
        grown[section]["samples"] = new.into();
        if old == new || grown != wanted.study {
            return Ok(None);
        }
        let cannot = |why: &str| {
            Err(format!("{section}.samples: {old} there, {new} here, but {why}; --force recomputes"))
        };
        if old > new {
            return cannot("a finished study does not shrink (its other samples would be thrown away)");
        }
        if found.shard.is_some() || wanted.shard.is_some() {
            return cannot("a shard does not grow (grow the merged study)");
        }
        if plan.boundary.is_some() {
            return cannot("a boundary study does not grow (its bisections follow its lines)");
        }
        if matches!(plan.random.as_ref().map(|r| &r.design), Some(Design::LatinHypercube(_))) {
            return cannot("a Latin hypercube does not grow (its strata change with the number of samples)");
        }
        if found.other_build(wanted) {
            return cannot(&format!(
                "its results are another build's ({}): growing would mix two engines' runs in one table",
                found.engine.as_deref().unwrap_or_default()
            ));
        }
        let before = Study::from_json(&found.study.to_string())
            .and_then(Plan::new)
            .map_err(|e| format!("the finished study does not read: {e}"))?;
        Ok(Some(Growth { from: before.replicates, to: plan.replicates }))
    }

    /// The sample index, in the grown study, of sample `i` of the finished one.
    pub(crate) fn index(&self, i: u64) -> u64 {
        (i / self.from) * self.to + i % self.from
    }

    /// Starts the grown run's journal (with `identity`) from the finished `runs`: every
    /// row under its new index, but those whose time series `plan` keeps (they run
    /// again, to write their series under the new numbering). Returns the samples kept.
    pub(crate) fn seed(
        &self,
        plan: &Plan,
        mut runs: DataFrame,
        journal: &mut Journal,
    ) -> PolarsResult<BTreeSet<u64>> {
        let new: Vec<u64> =
            read_indices(&runs, columns::SAMPLE)?.into_iter().map(|i| self.index(i)).collect();
        let keep: Vec<bool> = new.iter().map(|i| plan.timeseries.binary_search(i).is_err()).collect();
        runs.with_column(index_column(columns::SAMPLE, new.iter().copied()))?;
        let mut kept = keep_rows(&runs, &keep)?;
        if kept.height() > 0 {
            journal.append_rows(&mut kept).map_err(|e| PolarsError::ComputeError(e.to_string().into()))?;
        }
        Ok(new.into_iter().zip(keep).filter(|(_, k)| *k).map(|(i, _)| i).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity(text: &str) -> (Identity, Plan) {
        let plan = Plan::new(Study::from_json(text).unwrap()).unwrap();
        (Identity::of(&plan, None), plan)
    }

    fn random(method: &str, samples: u64) -> String {
        format!(
            r#"{{"name": "x", "grid": {{"table.speed_rpm": [40, 80]}}, "random": {{"samples": {samples}, "seed": 3,
                "method": "{method}", "parameters": {{"bit.friction": {{"dist": "uniform", "min": 0.4, "max": 0.6}}}}}}}}"#
        )
    }

    #[test]
    fn nested_designs_grow_and_others_say_why_not() {
        let (small, _) = identity(&random("sobol", 4));
        let (large, plan) = identity(&random("sobol", 16));
        let g = Growth::of(&small, &large, &plan).unwrap().unwrap();
        assert_eq!(g, Growth { from: 4, to: 16 });
        // Grid point 1, replicate 3: sample 7 of 8, sample 19 of 32.
        assert_eq!(g.index(7), 19);
        // The grown study's values at the new index are the old ones.
        let (_, before) = identity(&random("sobol", 4));
        assert_eq!(before.values(7), plan.values(19));
        // Smaller: refused with the reason; another change besides: another study.
        assert!(Growth::of(&large, &small, &before).unwrap_err().contains("does not shrink"));
        let (other, _) = identity(&random("monte_carlo", 4));
        assert_eq!(Growth::of(&other, &large, &plan), Ok(None));
        let (lhs_small, _) = identity(&random("latin_hypercube", 4));
        let (lhs_large, lhs) = identity(&random("latin_hypercube", 8));
        let e = Growth::of(&lhs_small, &lhs_large, &lhs).unwrap_err();
        assert!(e.contains("a Latin hypercube does not grow"), "{e}");
    }
}
