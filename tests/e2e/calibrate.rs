//! Calibration studies (docs/study.md section 1.5): a log the engine wrote, calibrated
//! back; a kill and --resume, and one thread against two, give the same posterior bit
//! for bit; a study drawn from the posterior; bad logs refused with the row named.

use std::path::{Path, PathBuf};

use super::util::*;

/// The truth: threshold law, friction 0.45, static torque 5000 N m, at 50 rpm, on a
/// short coarse run (stick-slip from 2.6 s, a cycle of about 4 s).
const TRUTH: &str = r#"{"name": "truth", "model": {"table": {"speed_rpm": 50},
    "bit": {"friction": 0.45, "static_torque_nm": 5000}},
    "simulation": {"duration_s": 40, "skip_s": 8, "dt_s": 0.002, "elements": 6}}"#;

/// A series of the truth written by the engine, which is a valid log as it is.
fn log(dir: &Path) -> PathBuf {
    let truth = study_file(dir, "truth.json", TRUTH);
    let series = dir.join("series.parquet");
    assert_ok(&stickslip(&["simulate", truth.to_str().unwrap(), "--out", series.to_str().unwrap()]));
    series
}

fn calibration(data: &str, particles: u64, generations: u32) -> String {
    format!(
        r#"{{"name": "calibrate", "model": {{"table": {{"speed_rpm": 50}}}},
        "simulation": {{"skip_s": 8, "dt_s": 0.002, "elements": 6}},
        "calibration": {{"data": "{data}", "observed": ["surface_torque_nm"],
          "parameters": {{"bit.friction": {{"dist": "uniform", "min": 0.3, "max": 0.7}},
                          "bit.static_torque_nm": {{"dist": "uniform", "min": 4000, "max": 7000}}}},
          "particles": {particles}, "generations": {generations}, "seed": 7}}}}"#
    )
}

/// The weighted 5 and 95% quantiles of `values`.
fn interval(values: &[f64], weights: &[f64]) -> (f64, f64) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let total: f64 = weights.iter().sum();
    let at = |q: f64| {
        let mut sum = 0.0;
        for &i in &order {
            sum += weights[i];
            if sum >= q * total {
                return values[i];
            }
        }
        values[*order.last().unwrap()]
    };
    (at(0.05), at(0.95))
}

/// Recovery: the truth lies in every parameter's 90% interval, and each interval is
/// at most a third of its prior's; the tables have their columns.
#[test]
fn a_log_the_engine_wrote_is_calibrated_back_to_its_parameters() {
    let dir = scratch("calibrate");
    log(&dir);
    let study = study_file(&dir, "calibrate.json", &calibration("series.parquet", 100, 6));
    let out = dir.join("out");
    run_ok(&study, &out, &["--threads", "2"]);
    let posterior = read(&out.join("posterior.parquet"));
    let generation = floats(&posterior, "generation");
    let last = generation.iter().cloned().fold(0.0, f64::max);
    assert_eq!(last, 5.0);
    let rows: Vec<usize> = (0..generation.len()).filter(|&i| generation[i] == last).collect();
    assert_eq!(rows.len(), 100);
    let weights: Vec<f64> = rows.iter().map(|&i| floats(&posterior, "weight")[i]).collect();
    assert!((weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    for (path, truth, prior) in [("bit.friction", 0.45, 0.36), ("bit.static_torque_nm", 5000.0, 2700.0)] {
        let all = floats(&posterior, path);
        let values: Vec<f64> = rows.iter().map(|&i| all[i]).collect();
        let (lo, hi) = interval(&values, &weights);
        assert!(lo <= truth && truth <= hi, "{path}: {truth} outside [{lo}, {hi}]");
        assert!(hi - lo <= prior / 3.0, "{path}: [{lo}, {hi}] is not a third of the prior's {prior}");
    }
    let summary = read(&out.join("calibration.parquet"));
    let kinds = strings(&summary, "kind");
    assert_eq!(kinds.iter().filter(|k| k.as_deref() == Some("generation")).count(), 6);
    assert_eq!(kinds.iter().filter(|k| k.as_deref() == Some("parameter")).count(), 2);
    let runs = read(&out.join("runs.parquet"));
    for name in ["sample", "generation", "proposal", "model", "distance", "accepted", "surface_torque_nm_p95"]
    {
        assert!(runs.column(name).is_ok(), "runs.parquet has no {name}");
    }
    let predictive = read(&out.join("predictive.parquet"));
    let source = strings(&predictive, "source");
    assert!(source.iter().any(|s| s.as_deref() == Some("observed")));
    assert!(source.iter().any(|s| s.as_deref() == Some("posterior")));
}

/// Killed after two journal parts and resumed, or on one thread: the same posterior,
/// runs and summary, bit for bit (wall times aside).
#[test]
fn a_killed_calibration_resumes_to_the_same_posterior_as_one_thread() {
    let dir = scratch("calibrate-resume");
    log(&dir);
    let study = study_file(&dir, "calibrate.json", &calibration("series.parquet", 40, 3));
    let whole = dir.join("whole");
    run_ok(&study, &whole, &["--threads", "1"]);
    let killed = dir.join("killed");
    killed_with_parts(&study, &killed);
    assert!(!killed.join("posterior.parquet").exists(), "the run finished before it was killed");
    run_ok(&study, &killed, &["--resume"]);
    for table in ["posterior.parquet", "calibration.parquet", "predictive.parquet"] {
        assert_eq!(read(&whole.join(table)), read(&killed.join(table)), "{table}");
    }
    let without_time = |p: &Path| read(p).drop("wall_time_s").unwrap();
    assert_eq!(without_time(&whole.join("runs.parquet")), without_time(&killed.join("runs.parquet")));
    // A study drawn from the posterior: its replicates are the last generation's particles.
    let posterior = read(&whole.join("posterior.parquet"));
    let friction = floats(&posterior, "bit.friction");
    let draws = study_file(
        &dir,
        "draws.json",
        r#"{"name": "draws", "simulation": {"duration_s": 4, "skip_s": 2, "dt_s": 0.002, "elements": 6},
            "grid": {"table.speed_rpm": [50, 120]},
            "random": {"posterior": "whole", "samples": 6, "seed": 3}}"#,
    );
    let drawn = dir.join("drawn");
    run_ok(&draws, &drawn, &[]);
    let runs = read(&drawn.join("runs.parquet"));
    assert_eq!(runs.height(), 12);
    for f in floats(&runs, "bit.friction") {
        assert!(friction.contains(&f), "{f} is no particle's");
    }
    let study_json = std::fs::read_to_string(drawn.join("study.json")).unwrap();
    assert!(study_json.contains("whole/posterior.parquet"), "{study_json}");
}

#[test]
fn bad_logs_and_settings_are_refused_with_where() {
    let dir = scratch("calibrate-bad");
    std::fs::write(dir.join("back.csv"), "t_s,surface_torque_nm\n0,1\n0.1,2\n0.05,3\n0.2,4\n").unwrap();
    let study = study_file(&dir, "c.json", &calibration("back.csv", 40, 3));
    let (code, _, stderr) = status(&stickslip(&["validate", study.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("row 2 of back.csv: t_s = 0.05 does not come after"), "{stderr}");
    log(&dir);
    let text = calibration("series.parquet", 40, 3).replace("\"surface_torque_nm\"]", "\"surface_torque\"]");
    let study = study_file(&dir, "typo.json", &text);
    let (code, _, stderr) = status(&stickslip(&["validate", study.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("calibration.observed.0") && stderr.contains("did you mean `surface_torque_nm`"),
        "{stderr}"
    );
    let study = study_file(&dir, "ok.json", &calibration("series.parquet", 40, 3));
    let (code, stdout, _) = status(&stickslip(&["validate", study.to_str().unwrap()]));
    assert_eq!(code, 0);
    assert!(stdout.contains("a calibration of 2 parameter(s) and 1 model(s), 40 particles"), "{stdout}");
}
