//! Numerical error bars: a study's `convergence` section and `stickslip converge DIR`
//! (docs/study.md section 5): convergence.parquet recomputed from its own levels, its
//! levels against separate runs at those settings, and the summary's columns.

use super::util::*;

/// Two table speeds, two replicates, a short fixed window and few elements, so that
/// three levels (8, 16, 32 elements) run in seconds.
const STUDY: &str = r#"{
  "name": "converge",
  "simulation": { "duration_s": 12, "skip_s": 4, "elements": 8 },
  "grid": { "table.speed_rpm": [60, 120] },
  "random": { "samples": 2, "seed": 3, "method": "monte_carlo",
    "parameters": { "bit.friction": { "dist": "uniform", "min": 0.45, "max": 0.55 } } },
  "convergence": { "samples": 1, "levels": 2, "dt": true }
}"#;

const SUMMARISED: usize = 9;

#[test]
fn the_convergence_table_holds_its_levels_and_what_they_say() {
    let dir = scratch("converge");
    let study = study_file(&dir, "converge.json", STUDY);
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let table = read(&out.join("convergence.parquet"));
    // 2 grid points x 1 sample x 9 metrics x 3 levels.
    assert_eq!(table.height(), 2 * SUMMARISED * 3);
    let (level, elements, dt) = (floats(&table, "level"), floats(&table, "elements"), floats(&table, "dt_s"));
    for i in 0..table.height() {
        assert_eq!(elements[i], 8.0 * 2f64.powf(level[i]), "row {i}");
        assert!((dt[i] - 1e-3 / 2f64.powf(level[i])).abs() < 1e-18, "row {i}");
    }
    // Recomputed from the table's own levels: the order, Richardson and the base error.
    let (metric, sample) = (strings(&table, "metric"), floats(&table, "sample"));
    let (value, order, richardson, error) = (
        floats(&table, "value"),
        floats(&table, "observed_order"),
        floats(&table, "richardson"),
        floats(&table, "relative_error"),
    );
    let mut checked = 0;
    for i in (0..table.height()).step_by(3) {
        assert_eq!((metric[i].clone(), sample[i]), (metric[i + 2].clone(), sample[i + 2]));
        let (f0, f1, f2) = (value[i], value[i + 1], value[i + 2]);
        if order[i].is_finite() {
            let p = ((f0 - f1) / (f1 - f2)).abs().ln() / 2f64.ln();
            assert!(
                (order[i] - p).abs() < 1e-9 * p.abs().max(1.0),
                "row {i}: order {} against {p}",
                order[i]
            );
            let fr = f2 + (f2 - f1) / (2f64.powf(p) - 1.0);
            assert!((richardson[i] - fr).abs() <= 1e-9 * fr.abs(), "row {i}");
            assert!((error[i] - (f0 - fr) / fr.abs()).abs() <= 1e-9, "row {i}");
            checked += 1;
        }
    }
    assert!(checked > 0, "no metric had an observed order");
    // Level 0 is the study's own run: runs.parquet's value, bit for bit.
    let runs = read(&out.join("runs.parquet"));
    let severity_at = |s: f64, l: f64| {
        (0..table.height())
            .find(|&i| metric[i].as_deref() == Some("severity") && sample[i] == s && level[i] == l)
            .map(|i| value[i])
            .unwrap()
    };
    assert_eq!(severity_at(2.0, 0.0).to_bits(), floats(&runs, "severity")[2].to_bits());
    // Level 2 is a plain run at 32 elements and dt 2.5e-4.
    let mut fine: serde_json::Value = serde_json::from_str(STUDY).unwrap();
    fine.as_object_mut().unwrap().remove("convergence");
    fine["simulation"]["elements"] = 32.into();
    fine["simulation"]["dt_s"] = 0.00025.into();
    let fine = study_file(&dir, "fine.json", &fine.to_string());
    let fine_out = dir.join("fine");
    run_ok(&fine, &fine_out, &[]);
    let fine_runs = read(&fine_out.join("runs.parquet"));
    assert_eq!(severity_at(2.0, 2.0).to_bits(), floats(&fine_runs, "severity")[2].to_bits());
    // The summary carries the largest estimated error per grid point.
    let summary = read(&out.join("summary.parquet"));
    let worst = floats(&summary, "severity_discretisation_error");
    assert_eq!(worst.len(), 2);
    assert!(worst.iter().all(|w| w.is_finite() && *w >= 0.0), "{worst:?}");
}

#[test]
fn converge_adds_error_bars_to_a_finished_study() {
    let dir = scratch("converge-command");
    let mut plain: serde_json::Value = serde_json::from_str(STUDY).unwrap();
    plain.as_object_mut().unwrap().remove("convergence");
    let study = study_file(&dir, "plain.json", &plain.to_string());
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    assert!(!out.join("convergence.parquet").exists());
    let runs_before = std::fs::read(out.join("runs.parquet")).unwrap();
    let result = stickslip(&["converge", out.to_str().unwrap(), "--samples", "2", "--levels", "1"]);
    assert_ok(&result);
    let table = read(&out.join("convergence.parquet"));
    assert_eq!(table.height(), 2 * 2 * SUMMARISED * 2);
    assert_eq!(
        std::fs::read(out.join("runs.parquet")).unwrap(),
        runs_before,
        "converge changed runs.parquet"
    );
    assert!(read(&out.join("summary.parquet")).column("peak_surface_torque_nm_discretisation_error").is_ok());
    // The report says what the error bars found.
    assert_ok(&stickslip(&["report", out.to_str().unwrap()]));
    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(page.contains("<h2>Numerical error bars</h2>"), "no section in the report");
    // A count beyond the replicates is refused, naming the option.
    let bad = stickslip(&["converge", out.to_str().unwrap(), "--samples", "3"]);
    let (code, _, stderr) = status(&bad);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("convergence.samples"), "{stderr}");
}
