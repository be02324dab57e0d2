//! `random.posterior`: a study whose replicates are draws from a finished calibration's
//! posterior (docs/study.md, "Calibration on a log"). The last generation's weighted particles are
//! resampled with the study's seed, each draw keeping its parameters together (their
//! correlation) and its model; the draws become the study's imported design, so that
//! its study.json carries them and the study reruns exactly.

use std::path::Path;

use rand::RngExt;

use crate::columns;
use crate::error::StudyError;
use crate::results::{ResultsDir, Table};
use crate::spec::{Import, ImportedTable, OrderedMap, Study};
use crate::tables::{read_indices, runs_numbers, runs_strings};

/// Reads the posterior that `random.posterior` names, relative to `dir` (the study
/// file's directory), into `random.import`.
pub fn read_posterior(study: &mut Study, dir: &Path) -> Result<(), StudyError> {
    let Some(random) = study.random.as_mut() else { return Ok(()) };
    let Some(from) = random.posterior.clone() else { return Ok(()) };
    if random.import.is_some() {
        // Read before (a study.json rerun), or given twice.
        return match &random.import {
            Some(Import::Table(t)) if t.file.as_deref() == Some(&shown(&from)) => Ok(()),
            _ => Err(StudyError::invalid("random.import", "give `posterior` or `import`, not both")),
        };
    }
    let at = "random.posterior";
    let Some(samples) = random.samples else {
        return Err(StudyError::invalid("random.samples", "required with `posterior`: the number of draws"));
    };
    if samples == 0 {
        return Err(StudyError::invalid("random.samples", "must be at least 1 with `posterior`"));
    }
    let seed = random.seed.expect("the keys' check requires a seed without `import`");
    let place = dir.join(&from);
    let (results, _) = ResultsDir::open(&place).map_err(|e| StudyError::invalid(at, e.to_string()))?;
    if !results.has(Table::Posterior) {
        return Err(StudyError::invalid(
            at,
            format!("{} holds no calibration's results (no posterior.parquet)", place.display()),
        ));
    }
    let plan = results.plan()?;
    let c = plan.calibration.as_ref().expect("a directory with a posterior holds a calibration");
    let table = results.read(Table::Posterior)?;
    let path = results.table_path(Table::Posterior);
    let err = StudyError::table(&path);
    let generation = read_indices(&table, columns::GENERATION).map_err(&err)?;
    let last = generation.iter().copied().max().unwrap_or(0);
    let weights = runs_numbers(&table, columns::WEIGHT).map_err(&err)?;
    let models = runs_strings(&table, columns::MODEL).map_err(&err)?;
    let values: Vec<Vec<Option<f64>>> =
        c.params.iter().map(|p| runs_numbers(&table, &p.path)).collect::<Result<_, _>>().map_err(&err)?;
    let rows: Vec<usize> = (0..generation.len()).filter(|&i| generation[i] == last).collect();
    let mut rng = crate::rng::stream(seed, u64::MAX - 13);
    let mut drawn = Vec::with_capacity(samples as usize);
    for _ in 0..samples {
        let i = rows[crate::abc::categorical(rows.iter().map(|&i| weights[i].unwrap_or(0.0)), rng.random())];
        let model = c.models.iter().find(|m| Some(&m.label) == models[i].as_ref()).ok_or_else(|| {
            StudyError::invalid(at, format!("row {i} of posterior.parquet names no model of its calibration"))
        })?;
        let mut row: Vec<f64> = values.iter().map(|v| v[i].unwrap_or(f64::NAN)).collect();
        row.extend(&model.values);
        drawn.push(row);
    }
    let mut names: Vec<String> = c.params.iter().map(|p| p.path.clone()).collect();
    names.extend(c.choices.iter().map(|p| p.path.clone()));
    let choices = OrderedMap(c.choices.iter().map(|p| (p.path.clone(), p.choices().to_vec())).collect());
    random.import =
        Some(Import::Table(ImportedTable { file: Some(shown(&from)), columns: names, rows: drawn, choices }));
    random.samples = None;
    random.seed = None;
    Ok(())
}

/// How an imported design drawn from the posterior in `from` names its file.
fn shown(from: &str) -> String {
    format!("{}/posterior.parquet", from.trim_end_matches('/'))
}
