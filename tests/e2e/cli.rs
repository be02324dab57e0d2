//! `validate`, `simulate`, `schema`, `inspect`, and the exit statuses of bad input.

use super::util::*;

#[test]
fn validate_prints_the_samples_and_steps() {
    let out = stickslip(&["validate", "studies/table-speed-map.json"]);
    assert_ok(&out);
    let (_, stdout, _) = status(&out);
    assert!(
        stdout.contains("1200 samples (75 grid point(s) x 16 replicate(s)), 60000 steps per sample"),
        "{stdout}"
    );
}

#[test]
fn simulate_prints_metrics_and_writes_the_time_series() {
    let dir = scratch("simulate");
    for ext in ["csv", "parquet"] {
        let file = dir.join(format!("sample-4.{ext}"));
        let out = stickslip(&[
            "simulate",
            "studies/ci-smoke.json",
            "--sample",
            "4",
            "--out",
            file.to_str().unwrap(),
        ]);
        assert_ok(&out);
        let (_, stdout, _) = status(&out);
        let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert_eq!(report["sample"], 4);
        assert_eq!(report["grid_point"], 1);
        assert_eq!(report["parameters"]["wob.amplitude_n"], 15000.0);
        assert_eq!(report["metrics"]["regime"], "stick_slip");
        assert!(report["metrics"]["peak_surface_torque_nm"].as_f64().unwrap() > 5000.0);
        let rows = if ext == "csv" {
            let text = std::fs::read_to_string(&file).unwrap();
            assert!(text.starts_with("t_s,table_angle_rad,bit_angle_rad,bit_speed_rpm"));
            text.lines().count() - 1
        } else {
            read(&file).height()
        };
        // The study keeps every 10th step of 20000.
        assert_eq!(rows, 2001);
    }
    // The same sample run by `run` has the same metrics.
    let run_dir = dir.join("run");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", run_dir.to_str().unwrap(), "--quiet"]));
    let runs = read(&run_dir.join("runs.parquet"));
    let out = stickslip(&["simulate", "studies/ci-smoke.json", "--sample", "4"]);
    let report: serde_json::Value = serde_json::from_str(&status(&out).1).unwrap();
    assert_eq!(report["metrics"]["severity"].as_f64().unwrap(), floats(&runs, "severity")[4]);
}

#[test]
fn schema_is_json_schema_of_the_study_file() {
    let out = stickslip(&["schema"]);
    assert_ok(&out);
    let schema: serde_json::Value = serde_json::from_str(&status(&out).1).unwrap();
    assert_eq!(schema["title"], "Study");
    for field in ["name", "model", "simulation", "grid", "random", "output"] {
        assert!(schema["properties"][field].is_object(), "{field}");
    }
    assert_eq!(schema["required"], serde_json::json!(["name"]));
    let text = serde_json::to_string(&schema).unwrap();
    for word in ["latin_hypercube", "static_torque_nm", "lognormal", "two_thirds"] {
        assert!(text.contains(word), "{word}");
    }
}

#[test]
fn inspect_describes_a_finished_study() {
    let dir = scratch("inspect");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--quiet"]));
    let out = stickslip(&["inspect", dir.to_str().unwrap()]);
    assert_ok(&out);
    let (_, stdout, _) = status(&out);
    assert!(stdout.contains("runs.parquet: 18 rows x 23 columns"), "{stdout}");
    assert!(stdout.contains("summary.parquet: 6 rows x 31 columns"), "{stdout}");
}

/// Bad input: exit status 2, one message naming the field, nothing written.
fn refused(json: &str, expect: &[&str]) {
    let dir = scratch("refused");
    let study = study_file(&dir, "bad.json", json);
    let out_dir = dir.join("out");
    let out = stickslip(&["run", study.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 2, "stderr: {stderr}");
    for e in expect {
        assert!(stderr.contains(e), "expected `{e}` in: {stderr}");
    }
    assert!(!out_dir.exists(), "an invalid study wrote {}", out_dir.display());
}

#[test]
fn bad_studies_are_refused_with_the_field_named() {
    refused(
        r#"{"name": "x", "model": {"bit": {"frction": 0.4}}}"#,
        &["model.bit.frction", "did you mean `friction`"],
    );
    refused(
        r#"{"name": "x", "grid": {"bit.frction": [0.4]}}"#,
        &["grid.bit.frction", "did you mean `bit.friction`"],
    );
    refused(
        r#"{"name": "x", "random": {"samples": 4, "seed": 1, "parameters": {"bit.friction": {"dist": "normal", "mean": 0.5, "std": -0.05}}}}"#,
        &["random.parameters.bit.friction.std: must be > 0, got -0.05"],
    );
    refused(
        r#"{"name": "x", "random": {"samples": 6, "seed": 1, "method": "sobol", "parameters": {"bit.friction": {"dist": "uniform", "min": 0, "max": 1}}}}"#,
        &["random.samples", "power of two"],
    );
    refused(r#"{"name": "x", "random": {"samples": 6, "parameters": {}}}"#, &["random.seed"]);
    refused(
        r#"{"name": "x", "model": {"sections": [{"inner_diameter_m": 0.3}]}}"#,
        &["model.sections.0.inner_diameter_m", "below outer_diameter_m"],
    );
    refused("{\"name\": \"x\",\n \"grid\": {,}}", &["malformed JSON at line 2"]);
    refused(r#"{"name": "x", "grid": {"bit.law": [1]}}"#, &["grid.bit.law", "not a numeric field"]);
    refused(
        r#"{"name": "x", "grid": {"table.speed_rpm": {"from": 100, "to": 50, "step": 10}}}"#,
        &["grid.table.speed_rpm.step"],
    );
    refused(r#"{"model": {}}"#, &["name", "required"]);
}

#[test]
fn a_missing_study_file_is_invalid_input() {
    let out = stickslip(&["validate", "studies/no-such-study.json"]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 2);
    assert!(stderr.contains("no-such-study.json: cannot read the study file"), "{stderr}");
}
