//! `STICKSLIP_LANES` (docs/model.md section 5.7): forcing the lane width changes how the
//! samples are stepped, never what they give.

use super::util::*;

/// Every table of `dir` but the wall times.
fn tables(dir: &std::path::Path) -> Vec<(String, polars::prelude::DataFrame)> {
    ["runs.parquet", "summary.parquet"]
        .iter()
        .map(|t| {
            let df = read(&dir.join(t));
            let df = if df.get_column_names().iter().any(|c| c.as_str() == "wall_time_s") {
                df.drop("wall_time_s").unwrap()
            } else {
                df
            };
            (t.to_string(), df)
        })
        .collect()
}

/// The same studies with one lane (every sample alone, the scalar step) and with the
/// lanes the CPU is best at give the same tables, bit for bit: the threshold law with the
/// axial field, a PI drive that saturates, and the RGD law.
#[test]
fn one_lane_and_the_default_give_the_same_tables() {
    let dir = scratch("lanes");
    let random = r#""random": {"samples": 5, "seed": 3, "method": "latin_hypercube",
        "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6},
                       "wob.amplitude_n": {"dist": "uniform", "min": 0, "max": 20000}}}"#;
    let studies = [
        ("threshold", r#""model": {}"#),
        ("pi", r#""model": {"top_drive": {"mode": "pi", "torque_limit_nm": 4500}}"#),
        ("rgd", r#""model": {"bit": {"law": "rgd"}, "wob": {"amplitude_n": 0}}"#),
    ];
    for (name, model) in studies {
        let json = format!(
            r#"{{"name": "lanes-{name}", {model},
                "simulation": {{"duration_s": 6, "dt_s": 0.001, "skip_s": 2, "elements": 12}},
                "grid": {{"table.speed_rpm": [50, 110]}}, {random}}}"#
        );
        let study = study_file(&dir, &format!("{name}.json"), &json);
        let mut outs = Vec::new();
        for lanes in ["1", ""] {
            let out = dir.join(format!("{name}-{}", if lanes.is_empty() { "default" } else { lanes }));
            let ran = command(&[
                "run",
                study.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--no-plot",
                "--quiet",
            ])
            .env("STICKSLIP_LANES", lanes)
            .output()
            .unwrap();
            assert_ok(&ran);
            outs.push(tables(&out));
        }
        assert_eq!(outs[0], outs[1], "{name}: one lane and the default differ");
        let runs = &outs[0][0].1;
        assert_eq!(runs.height(), 10, "{name}");
        let regimes = strings(runs, "regime");
        assert!(
            regimes.iter().any(|r| r.as_deref() == Some("stick_slip")),
            "{name}: no stick-slip: {regimes:?}"
        );
        if name == "pi" {
            assert!(
                floats(runs, "torque_saturation_fraction").iter().any(|&f| f > 0.0),
                "pi: never saturated"
            );
        }
    }
}

/// A width the engine does not have is refused by name, before anything runs.
#[test]
fn a_width_the_engine_does_not_have_is_refused() {
    for bad in ["3", "four", "0"] {
        let out =
            command(&["simulate", "studies/ci-smoke.json"]).env("STICKSLIP_LANES", bad).output().unwrap();
        let (code, _, stderr) = status(&out);
        assert_eq!(code, 2, "{bad}: {stderr}");
        assert!(stderr.contains("STICKSLIP_LANES") && stderr.contains("1, 2, 4 or 8"), "{bad}: {stderr}");
    }
    // Commands that run nothing do not care.
    let out = command(&["validate", "studies/ci-smoke.json"]).env("STICKSLIP_LANES", "3").output().unwrap();
    assert_ok(&out);
}
