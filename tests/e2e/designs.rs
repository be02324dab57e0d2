//! Issue 24's designs through the binary: imported designs (CSV and Parquet), correlated
//! inputs, and studies that grow.

use polars::prelude::*;

use super::util::*;

const SIM: &str = r#""simulation": { "duration_s": 6, "skip_s": 2, "elements": 4 }"#;

fn without_wall_time(dir: &std::path::Path) -> DataFrame {
    read(&dir.join("runs.parquet")).drop("wall_time_s").unwrap()
}

/// `random.import`: the file's rows are the replicates, in file order, crossed with the
/// grid; study.json carries the values (a rerun from it needs no file); a CSV and a
/// Parquet file of the same values give the same runs; a changed file is another study;
/// a bad file is refused with its row and column named.
#[test]
fn an_imported_design_runs_its_rows_in_file_order() {
    let dir = scratch("import");
    std::fs::create_dir_all(dir.join("designs")).unwrap();
    let rows = [[0.42, 1000.0], [0.55, 12000.0], [0.61, 0.0]];
    let csv: String = std::iter::once("bit.friction,wob.amplitude_n\n".to_string())
        .chain(rows.iter().map(|r| format!("{},{}\n", r[0], r[1])))
        .collect();
    std::fs::write(dir.join("designs/d.csv"), &csv).unwrap();
    let study = |file: &str| {
        format!(
            r#"{{ "name": "imp", {SIM}, "grid": {{ "table.speed_rpm": [60, 90] }},
                 "random": {{ "import": "designs/{file}" }} }}"#
        )
    };
    let from_csv = study_file(&dir, "csv.json", &study("d.csv"));
    let out = dir.join("csv");
    run_ok(&from_csv, &out, &[]);
    let runs = read(&out.join("runs.parquet"));
    assert_eq!(runs.height(), 6);
    assert_eq!(floats(&runs, "replicate"), vec![0.0, 1.0, 2.0, 0.0, 1.0, 2.0]);
    assert_eq!(floats(&runs, "table.speed_rpm"), vec![60.0, 60.0, 60.0, 90.0, 90.0, 90.0]);
    let friction: Vec<f64> = rows.iter().chain(&rows).map(|r| r[0]).collect();
    let amplitude: Vec<f64> = rows.iter().chain(&rows).map(|r| r[1]).collect();
    assert_eq!(floats(&runs, "bit.friction"), friction);
    assert_eq!(floats(&runs, "wob.amplitude_n"), amplitude);
    assert_eq!(read(&out.join("summary.parquet")).height(), 2);

    // study.json holds the values: a rerun from it, elsewhere, needs no file.
    let again = dir.join("again");
    run_ok(&out.join("study.json"), &again, &[]);
    assert!(without_wall_time(&out).equals_missing(&without_wall_time(&again)));

    // The same values from Parquet.
    let mut df = DataFrame::new(
        3,
        vec![
            Column::new("bit.friction".into(), rows.iter().map(|r| r[0]).collect::<Vec<f64>>()),
            Column::new("wob.amplitude_n".into(), rows.iter().map(|r| r[1]).collect::<Vec<f64>>()),
        ],
    )
    .unwrap();
    ParquetWriter::new(std::fs::File::create(dir.join("designs/d.parquet")).unwrap())
        .finish(&mut df)
        .unwrap();
    let pq = dir.join("parquet");
    run_ok(&study_file(&dir, "pq.json", &study("d.parquet")), &pq, &[]);
    assert!(without_wall_time(&out).equals_missing(&without_wall_time(&pq)));

    // A changed file is another study: refused into the same directory.
    std::fs::write(dir.join("designs/d.csv"), csv.replace("0.61", "0.62")).unwrap();
    let (code, _, stderr) =
        status(&stickslip(&["run", from_csv.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    assert_ne!(code, 0, "{stderr}");
    assert!(stderr.contains("random.import"), "{stderr}");

    // Bad files: the row and column named, exit 2, nothing written.
    for (text, expect) in [
        (
            "bit.friction,wob.amplitude_n\n0.4,1\n0.5,x\n",
            "row 1, column `wob.amplitude_n`: `x` is not a number",
        ),
        ("bit.friction,wob.amplitud_n\n0.4,1\n", "column `wob.amplitud_n` of designs/bad.csv"),
        ("bit.friction\n0.5\n-0.4\n", "bit.friction"),
    ] {
        std::fs::write(dir.join("designs/bad.csv"), text).unwrap();
        let bad = study_file(&dir, "bad.json", &study("bad.csv"));
        let out = dir.join("bad");
        let (code, _, stderr) =
            status(&stickslip(&["run", bad.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
        if expect == "bit.friction" {
            // A value the model refuses is a failed row, as an impossible draw is.
            assert_eq!(code, 0, "{stderr}");
            let status = strings(&read(&out.join("runs.parquet")), "status");
            assert_eq!(status[1].as_deref(), Some("failed"), "{status:?}");
            continue;
        }
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains(expect), "expected `{expect}` in: {stderr}");
        assert!(!out.exists());
    }
    let missing = study_file(&dir, "missing.json", &study("none.csv"));
    let (code, _, stderr) = status(&stickslip(&["validate", missing.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("random.import: cannot read `designs/none.csv`"), "{stderr}");
}

/// `random.correlation` through the binary: the drawn values carry the rank correlation
/// (a Latin hypercube of 256 points, target 0.7).
#[test]
fn a_correlated_design_runs_with_its_rank_correlation() {
    let dir = scratch("correlated");
    let study = study_file(
        &dir,
        "c.json",
        &format!(
            r#"{{ "name": "c", {SIM},
                 "random": {{ "samples": 256, "seed": 9, "method": "latin_hypercube",
                   "parameters": {{ "bit.friction": {{ "dist": "uniform", "min": 0.4, "max": 0.6 }},
                                   "bit.static_torque_nm": {{ "dist": "normal", "mean": 5400, "std": 300 }} }},
                   "correlation": [["bit.friction", "bit.static_torque_nm", 0.7]] }} }}"#
        ),
    );
    let design = stickslip(&[
        "design",
        study.to_str().unwrap(),
        "--out",
        dir.join("design.parquet").to_str().unwrap(),
    ]);
    assert_ok(&design);
    let df = read(&dir.join("design.parquet"));
    let (x, y) = (floats(&df, "bit.friction"), floats(&df, "bit.static_torque_nm"));
    let rank = |v: &[f64]| {
        let mut order: Vec<usize> = (0..v.len()).collect();
        order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let mut r = vec![0.0; v.len()];
        order.iter().enumerate().for_each(|(k, &i)| r[i] = k as f64);
        r
    };
    let (rx, ry) = (rank(&x), rank(&y));
    let m = (x.len() as f64 - 1.0) / 2.0;
    let rho = rx.iter().zip(&ry).map(|(a, b)| (a - m) * (b - m)).sum::<f64>()
        / rx.iter().map(|a| (a - m) * (a - m)).sum::<f64>();
    assert!((rho - 0.7).abs() < 0.05, "rank correlation {rho}");
    // Strata kept: one friction in each 256th of [0.4, 0.6].
    let mut strata: Vec<usize> = x.iter().map(|f| ((f - 0.4) / 0.2 * 256.0).floor() as usize).collect();
    strata.sort_unstable();
    assert_eq!(strata, (0..256).collect::<Vec<_>>());
}

/// Studies that grow: a finished Monte Carlo, Sobol' or sensitivity study rerun into its
/// directory with a larger `samples` runs only the new samples (the kept rows carry their
/// old wall times) and its tables equal a fresh run's at the larger size, bit for bit but
/// `wall_time_s`; its kept time series are those of the fresh run.
#[test]
fn a_study_grown_in_place_equals_a_fresh_run_at_the_larger_size() {
    let dir = scratch("grow");
    let random = |method: &str, samples: u64| {
        format!(
            r#"{{ "name": "g", {SIM}, "grid": {{ "table.speed_rpm": [60, 90] }},
                 "output": {{ "timeseries": {{ "samples": [1, 7], "every": 50 }} }},
                 "random": {{ "samples": {samples}, "seed": 4, "method": "{method}",
                   "parameters": {{ "bit.friction": {{ "dist": "uniform", "min": 0.4, "max": 0.65 }},
                                   "wob.amplitude_n": {{ "dist": "uniform", "min": 0, "max": 15000 }} }} }} }}"#
        )
    };
    let sensitivity = |_: &str, samples: u64| {
        format!(
            r#"{{ "name": "g", {SIM}, "grid": {{ "table.speed_rpm": [70] }},
                 "sensitivity": {{ "samples": {samples}, "seed": 4, "bootstrap": 200,
                   "metrics": ["stick_slip", "max_bit_speed_rpm"],
                   "parameters": {{ "bit.friction": {{ "dist": "uniform", "min": 0.4, "max": 0.65 }},
                                   "wob.amplitude_n": {{ "dist": "uniform", "min": 0, "max": 15000 }} }} }} }}"#
        )
    };
    type Make = dyn Fn(&str, u64) -> String;
    let cases: [(&str, &Make, u64, u64, &[&str]); 3] = [
        ("monte_carlo", &random, 5, 12, &["runs", "summary"]),
        ("sobol", &random, 4, 16, &["runs", "summary"]),
        ("saltelli", &sensitivity, 4, 16, &["runs", "summary", "sensitivity"]),
    ];
    for (method, make, small, large, tables) in cases {
        let grown = dir.join(format!("{method}-grown"));
        let fresh = dir.join(format!("{method}-fresh"));
        run_ok(&study_file(&dir, &format!("{method}-small.json"), &make(method, small)), &grown, &[]);
        let before = read(&grown.join("runs.parquet"));
        let small_sensitivity = (method == "saltelli").then(|| read(&grown.join("sensitivity.parquet")));
        let big = study_file(&dir, &format!("{method}-large.json"), &make(method, large));
        run_ok(&big, &grown, &[]);
        run_ok(&big, &fresh, &[]);
        for table in tables {
            let read_table = |d: &std::path::Path| {
                let df = read(&d.join(format!("{table}.parquet")));
                if *table == "runs" { df.drop("wall_time_s").unwrap() } else { df }
            };
            assert!(
                read_table(&grown).equals_missing(&read_table(&fresh)),
                "{method}: {table}.parquet differs"
            );
        }
        // sensitivity.parquet at N gives the indices at N/4: those of the study of N/4.
        if let Some(small) = small_sensitivity {
            let big = read(&grown.join("sensitivity.parquet"));
            for (at_quarter, at_small) in [("S1_N4", "S1"), ("ST_N4", "ST")] {
                let bits =
                    |df: &DataFrame, c: &str| floats(df, c).iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&big, at_quarter), bits(&small, at_small), "{at_quarter}");
            }
        }
        // The kept runs were not run again: their wall times are the finished study's.
        let after = read(&grown.join("runs.parquet"));
        let per_point = floats(&before, "replicate").iter().fold(0.0f64, |m, &r| m.max(r)) as u64 + 1;
        let grown_per_point = floats(&after, "replicate").iter().fold(0.0f64, |m, &r| m.max(r)) as u64 + 1;
        let (old_wall, new_wall) = (floats(&before, "wall_time_s"), floats(&after, "wall_time_s"));
        let kept_series = [1u64, 7];
        for (i, w) in old_wall.iter().enumerate() {
            let i = i as u64;
            let j = (i / per_point) * grown_per_point + i % per_point;
            if method != "saltelli" && kept_series.contains(&j) {
                continue;
            }
            assert_eq!(new_wall[j as usize], *w, "{method}: sample {i} (now {j}) ran again");
        }
        if method != "saltelli" {
            for s in kept_series {
                let series = |d: &std::path::Path| read(&d.join(format!("timeseries/sample-{s}.parquet")));
                assert!(series(&grown).equals_missing(&series(&fresh)), "{method}: series {s}");
            }
        }
    }
    // A Latin hypercube does not grow, and says so.
    let lhs = |n: u64| study_file(&dir, &format!("lhs-{n}.json"), &random("latin_hypercube", n));
    let out = dir.join("lhs");
    run_ok(&lhs(4), &out, &[]);
    let (code, _, stderr) =
        status(&stickslip(&["run", lhs(8).to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    assert_ne!(code, 0);
    assert!(stderr.contains("a Latin hypercube does not grow"), "{stderr}");
}
