//! `stickslip run`: the tables of docs/study.md section 2, read back and checked.

use super::util::*;

const METRICS: [&str; 33] = [
    "regime",
    "stick_slip_period_s",
    "stick_slip_cycles",
    "stick_fraction",
    "peak_bit_torque_nm",
    "peak_surface_torque_nm",
    "severity",
    "max_bit_speed_rpm",
    "min_bit_speed_rpm",
    "mean_bit_speed_rpm",
    "peak_wob_n",
    "min_wob_n",
    "bounce_fraction",
    "first_slip_s",
    "mean_drive_torque_nm",
    "peak_drive_torque_nm",
    "min_drive_torque_nm",
    "torque_saturation_fraction",
    "mean_drive_speed_rpm",
    "max_drive_speed_rpm",
    "min_drive_speed_rpm",
    "mean_wob_n",
    "mean_bit_torque_nm",
    "backward_rotation_fraction",
    "rop_m_per_h",
    "depth_drilled_m",
    "mean_depth_of_cut_m",
    "mse_bit_pa",
    "mse_surface_pa",
    "axial_stick_fraction",
    "steady",
    "window_start_s",
    "window_end_s",
];

#[test]
fn the_smoke_study_writes_every_table_with_its_rows_and_columns() {
    let dir = scratch("smoke");
    let out = stickslip(&[
        "run",
        "studies/ci-smoke.json",
        "--out",
        dir.to_str().unwrap(),
        "--threads",
        "2",
        "--quiet",
    ]);
    assert_ok(&out);

    let runs = read(&dir.join("runs.parquet"));
    assert_eq!(runs.height(), 18);
    let mut expected: Vec<&str> =
        vec!["sample", "grid_point", "replicate", "table.speed_rpm", "wob.amplitude_n", "bit.friction"];
    expected.extend(METRICS);
    expected.extend(["status", "error", "wall_time_s"]);
    let names: Vec<String> = runs.get_column_names().iter().map(|c| c.to_string()).collect();
    assert_eq!(names, expected);
    assert_eq!(floats(&runs, "sample"), (0..18).map(f64::from).collect::<Vec<_>>());
    // Sample = grid_point * 3 + replicate; the first axis varies slowest.
    assert_eq!(floats(&runs, "grid_point")[7], 2.0);
    assert_eq!(floats(&runs, "replicate")[7], 1.0);
    assert_eq!(floats(&runs, "table.speed_rpm")[7], 80.0);
    assert_eq!(floats(&runs, "wob.amplitude_n")[7], 0.0);
    // Common random numbers: replicate 1 draws the same friction at every grid point.
    let friction = floats(&runs, "bit.friction");
    assert!((0..6).all(|g| friction[g * 3 + 1] == friction[1]));
    assert!(friction.iter().all(|f| (0.35..=0.65).contains(f)));
    assert!(strings(&runs, "status").iter().all(|s| s.as_deref() == Some("ok")));
    assert!(strings(&runs, "error").iter().all(Option::is_none));
    // 40 rpm with the harmonic WOB sticks and slips; 120 rpm rotates.
    let regime = strings(&runs, "regime");
    assert!(regime[3..6].iter().all(|r| r.as_deref() == Some("stick_slip")), "{regime:?}");
    assert!(regime[12..18].iter().all(|r| r.as_deref() == Some("rotating")), "{regime:?}");
    let periods = floats(&runs, "stick_slip_period_s");
    assert!(periods[3..6].iter().all(|p| (3.0..6.0).contains(p)), "{periods:?}");
    // The table turns at its speed: the drive's speed is the table's, never saturated,
    // and its torque is the string's (above the kinetic bit torque on average).
    let speeds = floats(&runs, "table.speed_rpm");
    for (mean, speed) in floats(&runs, "mean_drive_speed_rpm").iter().zip(&speeds) {
        assert!((mean - speed).abs() < 1e-12 * speed, "{mean} vs {speed}");
    }
    assert!(floats(&runs, "torque_saturation_fraction").iter().all(|f| *f == 0.0));
    assert!(floats(&runs, "mean_drive_torque_nm").iter().all(|t| *t > 1000.0));

    let summary = read(&dir.join("summary.parquet"));
    assert_eq!(summary.height(), 6);
    assert_eq!(floats(&summary, "samples"), vec![3.0; 6]);
    assert_eq!(floats(&summary, "failed"), vec![0.0; 6]);
    assert_eq!(floats(&summary, "table.speed_rpm"), vec![40.0, 40.0, 80.0, 80.0, 120.0, 120.0]);
    let probability = floats(&summary, "stick_slip_probability");
    assert_eq!(probability[1], 1.0);
    assert_eq!(probability[5], 0.0);
    for m in [
        "stick_slip_period_s",
        "peak_bit_torque_nm",
        "peak_surface_torque_nm",
        "severity",
        "stick_fraction",
        "peak_drive_torque_nm",
        "torque_saturation_fraction",
        "rop_m_per_h",
        "mse_bit_pa",
    ] {
        for s in ["n", "mean", "std", "p05", "p50", "p50_lo", "p50_hi", "p95", "p95_lo", "p95_hi"] {
            assert!(summary.column(&format!("{m}_{s}")).is_ok(), "{m}_{s}");
        }
    }
    // The summary agrees with the runs: mean and median of the peak torque at grid point 1.
    let peaks = &floats(&runs, "peak_surface_torque_nm")[3..6];
    let mean = peaks.iter().sum::<f64>() / 3.0;
    assert!((floats(&summary, "peak_surface_torque_nm_mean")[1] - mean).abs() < 1e-9 * mean);
    let mut sorted = peaks.to_vec();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(floats(&summary, "peak_surface_torque_nm_p50")[1], sorted[1]);

    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    assert_eq!(study["engine_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(study["samples"], 18);
    assert_eq!(study["study"]["model"]["sections"][0]["length_m"], 3000.0);
    assert_eq!(study["study"]["simulation"]["elements"], 10);

    for sample in [0, 17] {
        let ts = read(&dir.join(format!("timeseries/sample-{sample}.parquet")));
        assert_eq!(ts.height(), 20000 / 10 + 1);
        let names: Vec<String> = ts.get_column_names().iter().map(|c| c.to_string()).collect();
        assert_eq!(
            names,
            [
                "sample",
                "t_s",
                "table_angle_rad",
                "bit_angle_rad",
                "bit_speed_rpm",
                "bit_torque_nm",
                "surface_torque_nm",
                "drive_speed_rpm",
                "drive_torque_nm",
                "wob_n",
                "bit_axial_displacement_m",
                "depth_of_cut_m",
                "cutting_force_n",
                "wear_flat_force_n",
                "hole_depth_m",
                "stuck"
            ]
        );
        let t = floats(&ts, "t_s");
        assert_eq!((t[0], t[1], *t.last().unwrap()), (0.0, 0.01, 20.0));
    }
    assert!(!dir.join("timeseries/sample-1.parquet").exists());
}

fn runs_without_wall_time(dir: &std::path::Path) -> polars::prelude::DataFrame {
    read(&dir.join("runs.parquet")).drop("wall_time_s").unwrap()
}

#[test]
fn runs_are_identical_bit_for_bit_on_one_and_two_threads() {
    let dir = scratch("threads");
    let study = study_file(
        &dir,
        "mc.json",
        r#"{
          "name": "threads",
          "simulation": { "duration_s": 12, "skip_s": 4, "elements": 6 },
          "grid": { "table.speed_rpm": [40, 90] },
          "random": { "samples": 5, "seed": 99, "method": "monte_carlo",
            "parameters": {
              "bit.friction": { "dist": "normal", "mean": 0.5, "std": 0.08 },
              "wob.amplitude_n": { "dist": "uniform", "min": 0, "max": 15000 }
            } }
        }"#,
    );
    let one = dir.join("one");
    let two = dir.join("two");
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        one.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ]));
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        two.to_str().unwrap(),
        "--threads",
        "2",
        "--quiet",
    ]));
    let (a, b) = (runs_without_wall_time(&one), runs_without_wall_time(&two));
    assert_eq!(a.height(), 10);
    for name in a.get_column_names() {
        let (x, y) = (a.column(name).unwrap(), b.column(name).unwrap());
        if x.dtype() == &polars::prelude::DataType::Float64 {
            let bits = |c: &polars::prelude::Column| -> Vec<Option<u64>> {
                c.f64().unwrap().iter().map(|v| v.map(f64::to_bits)).collect()
            };
            assert_eq!(bits(x), bits(y), "column {name}");
        } else {
            assert!(x.as_materialized_series().equals_missing(y.as_materialized_series()), "column {name}");
        }
    }
    assert!(read(&one.join("summary.parquet")).equals_missing(&read(&two.join("summary.parquet"))));
}

#[test]
fn a_resolved_study_json_reruns_to_the_same_tables() {
    let dir = scratch("rerun");
    let first = dir.join("first");
    let again = dir.join("again");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", first.to_str().unwrap(), "--quiet"]));
    let resolved = first.join("study.json");
    assert_ok(&stickslip(&["run", resolved.to_str().unwrap(), "--out", again.to_str().unwrap(), "--quiet"]));
    assert!(runs_without_wall_time(&first).equals_missing(&runs_without_wall_time(&again)));
}

#[test]
fn a_pure_grid_and_a_pure_random_study_have_the_right_shape() {
    let dir = scratch("shapes");
    let grid = study_file(
        &dir,
        "grid.json",
        r#"{ "name": "g", "simulation": { "duration_s": 6, "skip_s": 2, "elements": 4 },
             "grid": { "table.speed_rpm": { "from": 40, "to": 80, "step": 20 }, "simulation.elements": [2, 4] } }"#,
    );
    let out = dir.join("grid");
    assert_ok(&stickslip(&["run", grid.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let runs = read(&out.join("runs.parquet"));
    assert_eq!(runs.height(), 6);
    assert_eq!(floats(&runs, "replicate"), vec![0.0; 6]);
    assert_eq!(runs.column("simulation.elements").unwrap().dtype(), &polars::prelude::DataType::Int64);
    assert_eq!(read(&out.join("summary.parquet")).height(), 6);

    let random = study_file(
        &dir,
        "random.json",
        r#"{ "name": "r", "simulation": { "duration_s": 6, "skip_s": 2, "elements": 4 },
             "random": { "samples": 8, "seed": 3, "method": "sobol",
                         "parameters": { "table.speed_rpm": { "dist": "uniform", "min": 40, "max": 120 } } } }"#,
    );
    let out = dir.join("random");
    assert_ok(&stickslip(&["run", random.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let runs = read(&out.join("runs.parquet"));
    let mut speeds = floats(&runs, "table.speed_rpm");
    speeds.sort_by(f64::total_cmp);
    // Sobol' points under the seed's digital shift: one point in each eighth of [40, 120].
    let strata: Vec<u64> = speeds.iter().map(|s| ((s - 40.0) / 10.0).floor() as u64).collect();
    assert_eq!(strata, (0..8).collect::<Vec<_>>(), "{speeds:?}");
    let summary = read(&out.join("summary.parquet"));
    assert_eq!(summary.height(), 1);
    assert_eq!(floats(&summary, "samples"), vec![8.0]);
}

#[test]
fn samples_whose_draws_are_impossible_are_failed_rows() {
    let dir = scratch("failed");
    let study = study_file(
        &dir,
        "bad-draws.json",
        r#"{ "name": "f", "simulation": { "duration_s": 6, "skip_s": 2, "elements": 4 },
             "random": { "samples": 16, "seed": 5, "method": "latin_hypercube",
                         "parameters": { "bit.friction": { "dist": "normal", "mean": 0.0, "std": 0.3 } } } }"#,
    );
    let out =
        stickslip(&["run", study.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap(), "--quiet"]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("samples failed"), "{stderr}");
    let runs = read(&dir.join("out/runs.parquet"));
    let friction = floats(&runs, "bit.friction");
    let status_col = strings(&runs, "status");
    let errors = strings(&runs, "error");
    let regime = strings(&runs, "regime");
    for i in 0..16 {
        if friction[i] < 0.0 {
            assert_eq!(status_col[i].as_deref(), Some("failed"));
            assert_eq!(regime[i].as_deref(), Some("failed"));
            assert!(errors[i].as_deref().unwrap().contains("bit.friction: must be >= 0"), "{:?}", errors[i]);
            assert!(floats(&runs, "severity")[i].is_nan());
        } else {
            assert_eq!(status_col[i].as_deref(), Some("ok"));
        }
    }
    let failed = friction.iter().filter(|f| **f < 0.0).count() as f64;
    assert!(failed > 0.0);
    assert_eq!(floats(&read(&dir.join("out/summary.parquet")), "failed"), vec![failed]);

    // `export` writes the tables as CSV through polars' writer: the error messages, which
    // hold commas, come back whole.
    assert_ok(&stickslip(&["export", dir.join("out").to_str().unwrap()]));
    use polars::prelude::SerReader;
    let csv = polars::prelude::CsvReadOptions::default()
        .with_has_header(true)
        .try_into_reader_with_file_path(Some(dir.join("out/csv/runs.csv")))
        .unwrap()
        .finish()
        .unwrap();
    assert_eq!(csv.height(), 16);
    assert_eq!(strings(&csv, "error"), errors);
    assert!(errors.iter().flatten().any(|e| e.contains(',')), "{errors:?}");
    assert!(dir.join("out/csv/summary.csv").exists());
}

/// Issue 11: every estimate in the summary carries its count and, where the sample
/// count allows one, its 95% interval; a window too short for the period is counted and
/// warned about, not dropped without a word.
#[test]
fn the_summary_gives_counts_and_intervals_and_warns_of_missing_periods() {
    let dir = scratch("intervals");
    // 80 samples per grid point; 6 s with the window from 2 s is too short for a period
    // at 30 rpm (one stick onset or none), long enough at 60 rpm.
    let study = study_file(
        &dir,
        "ci.json",
        r#"{ "name": "ci", "simulation": { "duration_s": 6, "skip_s": 2, "elements": 4 },
             "grid": { "table.speed_rpm": [30, 60] },
             "random": { "samples": 80, "seed": 5, "method": "latin_hypercube", "parameters": {
               "bit.friction": { "dist": "uniform", "min": 0.3, "max": 0.7 } } } }"#,
    );
    let out = stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]);
    assert_ok(&out);
    let (_, _, stderr) = status(&out);
    let runs = read(&dir.join("out/runs.parquet"));
    let summary = read(&dir.join("out/summary.parquet"));
    let regime = strings(&runs, "regime");
    let periods = floats(&runs, "stick_slip_period_s");
    for g in 0..2 {
        let rows = g * 80..(g + 1) * 80;
        let stick_slip: Vec<usize> = rows.filter(|&i| regime[i].as_deref() == Some("stick_slip")).collect();
        let with_period = stick_slip.iter().filter(|&&i| periods[i].is_finite()).count();
        // `_n` counts what the statistics used.
        assert_eq!(floats(&summary, "stick_slip_period_s_n")[g], with_period as f64, "grid point {g}");
        assert_eq!(floats(&summary, "severity_n")[g], 80.0);
        let missing = stick_slip.len() - with_period;
        let warned = stderr.contains(&format!("warning: grid point {g} (table.speed_rpm = "));
        assert_eq!(
            warned,
            missing * 10 > stick_slip.len(),
            "grid point {g}: {missing} of {}: {stderr}",
            stick_slip.len()
        );
        // Wilson's interval holds the probability.
        let (p, lo, hi) = (
            floats(&summary, "stick_slip_probability")[g],
            floats(&summary, "stick_slip_probability_lo")[g],
            floats(&summary, "stick_slip_probability_hi")[g],
        );
        assert!(lo <= p && p <= hi && hi - lo > 0.0 && hi - lo < 0.25, "{lo} {p} {hi}");
        // With 80 samples the median and p95 of severity have order-statistic intervals,
        // and each bound is a sample's value.
        let severity = floats(&runs, "severity")[g * 80..(g + 1) * 80].to_vec();
        for q in ["p50", "p95"] {
            let (lo, mid, hi) = (
                floats(&summary, &format!("severity_{q}_lo"))[g],
                floats(&summary, &format!("severity_{q}"))[g],
                floats(&summary, &format!("severity_{q}_hi"))[g],
            );
            assert!(lo <= mid && mid <= hi, "{q}: {lo} {mid} {hi}");
            assert!(severity.contains(&lo) && severity.contains(&hi), "{q}");
        }
    }
    assert!(stderr.contains("warning: grid point 0 (table.speed_rpm = 30)"), "{stderr}");
    // Too few samples for an interval: null, not a made-up number.
    let few = dir.join("few");
    let study = study_file(
        &dir,
        "few.json",
        r#"{ "name": "few", "simulation": { "duration_s": 4, "skip_s": 2, "elements": 4 },
             "random": { "samples": 5, "seed": 5, "parameters": {
               "bit.friction": { "dist": "uniform", "min": 0.3, "max": 0.7 } } } }"#,
    );
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        few.to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]));
    let summary = read(&few.join("summary.parquet"));
    for c in ["severity_p50_lo", "severity_p50_hi", "severity_p95_lo", "severity_p95_hi"] {
        assert!(floats(&summary, c)[0].is_nan(), "{c} should be null with 5 samples");
    }
}

/// Issue 11: a sensitivity study runs Saltelli's design crossed with the grid, says in
/// runs.parquet where each run sits, and writes Sobol' indices that anyone can
/// recompute from that table; the same on 1 and 2 threads.
#[test]
fn a_sensitivity_study_writes_indices_that_the_runs_table_reproduces() {
    let dir = scratch("sensitivity");
    let text = r#"{ "name": "sens", "simulation": { "duration_s": 6, "skip_s": 2, "elements": 4 },
        "grid": { "table.speed_rpm": [40, 140] },
        "sensitivity": { "samples": 8, "seed": 7, "bootstrap": 50,
          "metrics": ["severity", "stick_slip", "stick_slip_period_s"],
          "parameters": {
            "bit.friction": { "dist": "uniform", "min": 0.3, "max": 0.7 },
            "bit.static_torque_nm": { "dist": "lognormal", "median": 5400, "sigma_ln": 0.1 } } } }"#;
    let study = study_file(&dir, "sens.json", text);
    let (one, two) = (dir.join("one"), dir.join("two"));
    for (out, threads) in [(&one, "1"), (&two, "2")] {
        assert_ok(&stickslip(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
            "--quiet",
            "--no-plot",
        ]));
    }
    for table in ["runs.parquet", "sensitivity.parquet"] {
        let (a, b) = (read(&one.join(table)), read(&two.join(table)));
        let a = a.drop("wall_time_s").unwrap_or(a);
        let b = b.drop("wall_time_s").unwrap_or(b);
        assert!(a.equals_missing(&b), "{table} differs between 1 and 2 threads");
    }

    // N (d + 2) = 8 * 4 runs per grid point, in SALib's order A, AB_0, AB_1, B per row.
    let runs = read(&one.join("runs.parquet"));
    assert_eq!(runs.height(), 64);
    let block = strings(&runs, "design_block");
    let column = floats(&runs, "design_column");
    let row = floats(&runs, "design_row");
    let friction = floats(&runs, "bit.friction");
    let torque = floats(&runs, "bit.static_torque_nm");
    for g in 0..2 {
        for j in 0..8 {
            let at = |k: usize| g * 32 + j * 4 + k;
            let blocks: Vec<_> = (0..4).map(|k| block[at(k)].as_deref().unwrap().to_string()).collect();
            assert_eq!(blocks, ["A", "AB", "AB", "B"]);
            assert!((0..4).all(|k| row[at(k)] == j as f64));
            assert!(
                column[at(0)].is_nan()
                    && column[at(1)] == 0.0
                    && column[at(2)] == 1.0
                    && column[at(3)].is_nan()
            );
            // AB_i is A with column i taken from B.
            assert_eq!((friction[at(1)], torque[at(1)]), (friction[at(3)], torque[at(0)]));
            assert_eq!((friction[at(2)], torque[at(2)]), (friction[at(0)], torque[at(3)]));
            // Common random numbers across the grid.
            assert_eq!(friction[at(0)], friction[j * 4]);
        }
    }

    // Issue 24, defect 4: the summary is of the independent rows, A and B (2N = 16 per
    // grid point), not of all N (d + 2) = 32, whose AB rows repeat A's but for one value.
    let summary = read(&one.join("summary.parquet"));
    assert_eq!(floats(&summary, "samples"), [16.0, 16.0]);
    let regime = strings(&runs, "regime");
    for g in 0..2 {
        let independent: Vec<usize> = (g * 32..(g + 1) * 32)
            .filter(|&i| matches!(block[i].as_deref(), Some("A") | Some("B")))
            .collect();
        let k = independent.iter().filter(|&&i| regime[i].as_deref() == Some("stick_slip")).count();
        assert_eq!(floats(&summary, "stick_slip_probability")[g], k as f64 / 16.0, "grid point {g}");
    }

    let s = read(&one.join("sensitivity.parquet"));
    let names: Vec<String> = s.get_column_names().iter().map(|c| c.to_string()).collect();
    assert_eq!(
        names,
        [
            "grid_point",
            "table.speed_rpm",
            "metric",
            "parameter",
            "S1",
            "S1_lo",
            "S1_hi",
            "ST",
            "ST_lo",
            "ST_hi",
            "S1_N4",
            "ST_N4",
            "S1_N2",
            "ST_N2",
            "n",
            "missing",
            "note"
        ]
    );
    assert_eq!(s.height(), 2 * 3 * 2);
    let (metric, parameter, note) = (strings(&s, "metric"), strings(&s, "parameter"), strings(&s, "note"));
    let (s1, lo, hi) = (floats(&s, "S1"), floats(&s, "S1_lo"), floats(&s, "S1_hi"));
    assert!(floats(&s, "n").iter().all(|&n| n == 8.0));

    // Recompute S1 of severity at 40 rpm from the runs table, as SALib would.
    let severity = floats(&runs, "severity");
    let y: Vec<f64> = severity[..32].to_vec();
    let mean_all = y.iter().sum::<f64>() / 32.0;
    let c: Vec<f64> = y.iter().map(|v| v - mean_all).collect();
    let (a, b): (Vec<f64>, Vec<f64>) =
        ((0..8).map(|j| c[j * 4]).collect(), (0..8).map(|j| c[j * 4 + 3]).collect());
    let m = a.iter().chain(&b).sum::<f64>() / 16.0;
    let var = a.iter().chain(&b).map(|v| (v - m) * (v - m)).sum::<f64>() / 16.0;
    for i in 0..2 {
        let want = (0..8).map(|j| b[j] * (c[j * 4 + 1 + i] - a[j])).sum::<f64>() / 8.0 / var;
        let r = (0..s.height())
            .find(|&r| {
                floats(&s, "grid_point")[r] == 0.0
                    && metric[r].as_deref() == Some("severity")
                    && parameter[r].as_deref() == Some(["bit.friction", "bit.static_torque_nm"][i])
            })
            .unwrap();
        assert!((s1[r] - want).abs() < 1e-12, "S1 {} vs {want}", s1[r]);
        assert!(lo[r] <= hi[r]);
        // At N = 8 an estimate may be impossible for exact indices (S1 above ST): the
        // note says so then, and only then (issue 26).
        let st = floats(&s, "ST")[r];
        let flagged = s1[r] - st > 0.05 || s1[r] > 1.05 || st > 1.05;
        match note[r].as_deref() {
            None => assert!(!flagged, "S1 {} ST {st} unflagged", s1[r]),
            Some(n) => assert!(flagged && n.starts_with("impossible for exact indices"), "{n}"),
        }
    }
    // At 140 rpm the string rotates in every run: stick_slip does not vary, and the
    // period exists nowhere; both get null indices and the table says why.
    for r in 0..s.height() {
        if floats(&s, "grid_point")[r] == 1.0 {
            match metric[r].as_deref() {
                Some("stick_slip") => {
                    assert!(
                        s1[r].is_nan() && note[r].as_deref().unwrap().contains("does not vary"),
                        "{:?}",
                        note[r]
                    )
                }
                Some("stick_slip_period_s") => {
                    assert!(s1[r].is_nan() && floats(&s, "missing")[r] == 32.0);
                    assert!(
                        note[r].as_deref().unwrap().contains("32 of 32 runs have no value"),
                        "{:?}",
                        note[r]
                    );
                }
                _ => assert!(s1[r].is_finite()),
            }
        }
    }

    // The figure: S1 and ST against table speed, one panel per metric.
    assert_ok(&stickslip(&["plot", one.to_str().unwrap()]));
    let svg = std::fs::read_to_string(one.join("figures/sensitivity.svg")).unwrap();
    for text in [
        "indices S1 (dots) and ST (triangles)",
        "table speed (rpm)",
        "S1 bit friction",
        "ST bit static torque (kN m)",
        "stick-slip (0/1)",
    ] {
        assert!(svg.contains(text), "sensitivity.svg lacks `{text}`");
    }

    // `design` writes the same sample columns without running anything.
    let design = dir.join("design.parquet");
    let out = stickslip(&["design", study.to_str().unwrap(), "--out", design.to_str().unwrap()]);
    assert_ok(&out);
    assert!(status(&out).2.contains("estimated run time"), "{}", status(&out).2);
    let table = read(&design);
    let names: Vec<String> = table.get_column_names().iter().map(|c| c.to_string()).collect();
    assert_eq!(
        names,
        [
            "sample",
            "grid_point",
            "replicate",
            "design_block",
            "design_column",
            "design_row",
            "table.speed_rpm",
            "bit.friction",
            "bit.static_torque_nm"
        ]
    );
    let leading = runs.select(names.iter().map(String::as_str)).unwrap();
    assert!(leading.equals_missing(&table), "the design differs from the runs' own columns");
    let (code, csv, _) = status(&stickslip(&["design", study.to_str().unwrap()]));
    assert_eq!(code, 0);
    assert_eq!(csv.lines().count(), 65);
    assert!(csv.starts_with("sample,grid_point,replicate,design_block,design_column,design_row,"), "{csv}");
    assert!(csv.lines().nth(1).unwrap().starts_with("0,0,0,A,,0,40.0,"), "{csv}");

    // Bad sections are refused with the field named.
    for (bad, expect) in [
        (text.replace(r#""samples": 8"#, r#""samples": 12"#), "sensitivity.samples: the base matrices need a power of two"),
        (text.replace(r#""stick_slip", "#, r#""stick_slp", "#), "sensitivity.metrics.1: `stick_slp` is not a metric; did you mean `stick_slip`?"),
        (
            text.replace(r#""grid": "#, r#""random": {"samples": 2, "seed": 1, "parameters": {"wob.amplitude_n": {"dist": "uniform", "min": 0, "max": 1}}}, "grid": "#),
            "sensitivity: a study has either `random` or `sensitivity`",
        ),
    ] {
        let file = study_file(&dir, "bad.json", &bad);
        let (code, _, stderr) = status(&stickslip(&["validate", file.to_str().unwrap()]));
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains(expect), "expected `{expect}` in {stderr}");
    }
}

/// Issue 15: every table writes indices and counts as signed 64-bit integers (Spark reads
/// UINT_64 as decimal(20, 0)); no table has an unsigned column.
#[test]
fn every_table_writes_signed_integers() {
    let dir = scratch("signed");
    assert_ok(&stickslip(&[
        "run",
        "studies/ci-smoke.json",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]));
    let sens = dir.join("sens");
    let study = study_file(
        &dir,
        "s.json",
        r#"{ "name": "s", "simulation": { "duration_s": 4, "skip_s": 2, "elements": 2 },
             "sensitivity": { "samples": 2, "seed": 1, "bootstrap": 5, "metrics": ["severity"],
               "parameters": { "bit.friction": { "dist": "uniform", "min": 0.3, "max": 0.7 } } } }"#,
    );
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        sens.to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]));
    let tables = [
        dir.join("runs.parquet"),
        dir.join("summary.parquet"),
        dir.join("timeseries/sample-0.parquet"),
        sens.join("runs.parquet"),
        sens.join("sensitivity.parquet"),
    ];
    for path in tables {
        let df = read(&path);
        for c in df.columns() {
            let dtype = c.dtype();
            assert!(!dtype.is_unsigned_integer(), "{}: {} is {dtype}", path.display(), c.name());
        }
        let sample = df.column(if path.ends_with("sample-0.parquet") {
            "t_s"
        } else {
            df.get_column_names()[0].as_str()
        });
        assert!(sample.is_ok());
    }
    for (table, column) in
        [("runs.parquet", "sample"), ("summary.parquet", "samples"), ("runs.parquet", "stick_slip_cycles")]
    {
        assert_eq!(
            read(&dir.join(table)).column(column).unwrap().dtype(),
            &polars::prelude::DataType::Int64,
            "{column}"
        );
    }
}

/// Grid axes vary in the order written, the first slowest, whatever their names: a
/// grid written out of alphabetical order keeps its order in study.json (a rerun of
/// study.json numbers its samples as the first run did), and the same grid in another
/// order is another study (its samples are other points), not a finished one.
#[test]
fn a_grid_keeps_its_order_through_study_json_and_its_identity() {
    let dir = scratch("order");
    let grid = |first: &str, second: &str| {
        format!(
            r#"{{
              "name": "order",
              "simulation": {{ "duration_s": 4, "skip_s": 2, "elements": 4 }},
              "grid": {{ {first}, {second} }}
            }}"#
        )
    };
    let (wob, speed) = (r#""wob.amplitude_n": [0, 15000]"#, r#""table.speed_rpm": [40, 80, 120]"#);
    let study = study_file(&dir, "order.json", &grid(wob, speed));
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let runs = read(&out.join("runs.parquet"));
    // WOB amplitude first, so slowest.
    assert_eq!(floats(&runs, "wob.amplitude_n"), [0.0, 0.0, 0.0, 15000.0, 15000.0, 15000.0]);

    let again = dir.join("again");
    run_ok(&out.join("study.json"), &again, &[]);
    assert_eq!(runs_without_wall_time(&again), runs_without_wall_time(&out));

    let swapped = study_file(&dir, "swapped.json", &grid(speed, wob));
    let (code, _, stderr) =
        status(&stickslip(&["run", swapped.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    assert_ne!(code, 0, "a grid in another order was taken for the finished study: {stderr}");
}

/// Samples run in batches of consecutive indices; a grid over the simulation itself (a
/// convergence study) gives each sample its own elements and step, so every row must be
/// the run `simulate --sample` gives alone.
#[test]
fn a_grid_over_the_simulation_runs_each_sample_with_its_own() {
    let dir = scratch("convergence");
    let study = study_file(
        &dir,
        "convergence.json",
        r#"{
          "name": "convergence",
          "simulation": { "duration_s": 4, "skip_s": 2, "elements": 4 },
          "grid": { "simulation.elements": [4, 6, 8, 10], "simulation.dt_s": [0.001, 0.0005] }
        }"#,
    );
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let runs = read(&out.join("runs.parquet"));
    let peaks = floats(&runs, "peak_surface_torque_nm");
    for (i, peak) in peaks.iter().enumerate() {
        let alone = stickslip(&["simulate", study.to_str().unwrap(), "--sample", &i.to_string()]);
        assert_ok(&alone);
        let report: serde_json::Value = serde_json::from_slice(&alone.stdout).unwrap();
        let want = report["metrics"]["peak_surface_torque_nm"].as_f64().unwrap();
        assert_eq!(peak.to_bits(), want.to_bits(), "sample {i}: {peak} in the table, {want} alone");
    }
}

/// Issue 26: every time series file says which sample it is, so that the files read
/// together (`read_parquet('timeseries/*.parquet')`) are one table.
#[test]
fn time_series_files_carry_their_sample() {
    let dir = scratch("series-sample");
    run_ok(std::path::Path::new("studies/ci-smoke.json"), &dir, &[]);
    for i in [0u64, 17] {
        let df = read(&dir.join(format!("timeseries/sample-{i}.parquet")));
        let sample = floats(&df, "sample");
        assert!(!sample.is_empty() && sample.iter().all(|&s| s == i as f64), "sample-{i}.parquet");
        assert_eq!(df.get_column_names()[0].as_str(), "sample");
    }
}
