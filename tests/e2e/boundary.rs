//! The boundary finder: against a dense grid, on one and two threads, across shards,
//! and through a kill -9 and --resume.

use polars::prelude::DataFrame;

use super::util::*;

/// Two lines (WOB amplitude 0 and 15 kN), table speed 30-90 rpm: a scan of 5 points
/// (15 rpm apart) bisected to 1 rpm (4 depths).
const FINDER: &str = r#"{
  "name": "finder",
  "simulation": { "duration_s": 16, "skip_s": 6, "elements": 5 },
  "grid": { "wob.amplitude_n": [0, 15000] },
  "boundary": { "axis": "table.speed_rpm", "from": 30, "to": 90, "scan": 5, "tolerance": 1 }
}"#;

/// The same lines on a grid 0.5 rpm apart.
const DENSE: &str = r#"{
  "name": "dense",
  "simulation": { "duration_s": 16, "skip_s": 6, "elements": 5 },
  "grid": { "wob.amplitude_n": [0, 15000], "table.speed_rpm": { "from": 30, "to": 90, "step": 0.5 } }
}"#;

/// Lines with replicates, for threads, shards and resume.
const REPLICATED: &str = r#"{
  "name": "replicated",
  "simulation": { "duration_s": 20, "skip_s": 8, "elements": 10 },
  "grid": { "wob.amplitude_n": [0, 15000] },
  "boundary": { "axis": "table.speed_rpm", "from": 30, "to": 150, "scan": 7, "tolerance": 0.5 },
  "random": { "samples": 12, "seed": 4, "method": "latin_hypercube",
    "parameters": { "bit.friction": { "dist": "uniform", "min": 0.4, "max": 0.6 } } }
}"#;

fn without_wall_time(df: DataFrame) -> DataFrame {
    if df.get_column_names().iter().any(|c| c.as_str() == "wall_time_s") {
        df.drop("wall_time_s").unwrap()
    } else {
        df
    }
}

fn tables(dir: &std::path::Path) -> Vec<DataFrame> {
    ["runs.parquet", "summary.parquet", "boundary.parquet", "boundary_summary.parquet"]
        .iter()
        .map(|t| without_wall_time(read(&dir.join(t))))
        .collect()
}

#[test]
fn each_transition_is_bracketed_and_a_dense_grids_changes_are_found_within_the_tolerance() {
    let dir = scratch("finder");
    let finder = dir.join("finder");
    let dense = dir.join("dense");
    let study = study_file(&dir, "finder.json", FINDER);
    let out = stickslip(&["run", study.to_str().unwrap(), "--out", finder.to_str().unwrap(), "--no-plot"]);
    assert_ok(&out);
    let stderr = status(&out).2;
    assert!(stderr.contains("boundary: ") && stderr.contains("a grid at the tolerance"), "{stderr}");
    let study = study_file(&dir, "dense.json", DENSE);
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        dense.to_str().unwrap(),
        "--no-plot",
        "--quiet",
    ]));

    let runs = read(&finder.join("runs.parquet"));
    let (wob, speed, regime, stage) = (
        floats(&runs, "wob.amplitude_n"),
        floats(&runs, "table.speed_rpm"),
        strings(&runs, "regime"),
        strings(&runs, "stage"),
    );
    assert_eq!(stage.iter().filter(|s| s.as_deref() == Some("scan")).count(), 10);
    let regime_at = |w: f64, x: f64| -> String {
        let i = (0..runs.height())
            .find(|&i| wob[i] == w && speed[i] == x)
            .unwrap_or_else(|| panic!("no run at {w} N, {x} rpm"));
        regime[i].clone().unwrap()
    };
    let found = read(&finder.join("boundary.parquet"));
    let (fw, lower, upper, critical) = (
        floats(&found, "wob.amplitude_n"),
        floats(&found, "lower_rpm"),
        floats(&found, "upper_rpm"),
        floats(&found, "critical_rpm"),
    );
    let (from, to) = (strings(&found, "from_regime"), strings(&found, "to_regime"));
    assert!(found.height() > 0, "no transition found");
    for t in 0..found.height() {
        assert!(upper[t] - lower[t] <= 1.0 && lower[t] < critical[t] && critical[t] < upper[t], "row {t}");
        let (a, b) = (regime_at(fw[t], lower[t]), regime_at(fw[t], upper[t]));
        assert_ne!(a, b, "row {t}: the regimes at lower and upper are the same");
        assert_eq!((Some(a), Some(b)), (from[t].clone(), to[t].clone()), "row {t}");
    }

    // Every change of regime between neighbours of the dense grid is found.
    let grid = read(&dense.join("runs.parquet"));
    let (gw, gx, gr) =
        (floats(&grid, "wob.amplitude_n"), floats(&grid, "table.speed_rpm"), strings(&grid, "regime"));
    let mut changes = 0;
    for i in 1..grid.height() {
        if gw[i] == gw[i - 1] && gr[i] != gr[i - 1] {
            changes += 1;
            let mid = 0.5 * (gx[i] + gx[i - 1]);
            let near = (0..found.height()).any(|t| fw[t] == gw[i] && (critical[t] - mid).abs() <= 1.0);
            assert!(
                near,
                "the dense grid changes from {:?} to {:?} at {mid} rpm ({} N): not found",
                gr[i - 1],
                gr[i],
                gw[i]
            );
        }
    }
    assert_eq!(changes, found.height(), "as many transitions as the dense grid shows");

    let summary = read(&finder.join("boundary_summary.parquet"));
    assert_eq!(summary.height(), 2);
    assert_eq!(floats(&summary, "replicates"), vec![1.0, 1.0]);

    // inspect and the report show the boundary.
    let (code, stdout, stderr) = status(&stickslip(&["inspect", finder.to_str().unwrap()]));
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("boundary.parquet: ") && stdout.contains("the boundary (critical table.speed_rpm)"),
        "{stdout}"
    );
    assert_ok(&stickslip(&["report", finder.to_str().unwrap()]));
    let report = std::fs::read_to_string(finder.join("report.html")).unwrap();
    assert!(
        report.contains("<h2>The boundary</h2>")
            && report.contains("critical table speed (rpm): median [95%]")
            && report
                .find("id=\"answer-boundary\"")
                .is_some_and(|a| a < report.find("<h2>The study</h2>").unwrap()),
        "the report lacks the boundary"
    );
}

#[test]
fn a_boundary_study_is_the_same_on_one_and_two_threads_and_across_shards() {
    let dir = scratch("finder-threads");
    let study = study_file(&dir, "replicated.json", REPLICATED);
    let s = study.to_str().unwrap();
    let one = dir.join("one");
    let two = dir.join("two");
    assert_ok(&stickslip(&[
        "run",
        s,
        "--out",
        one.to_str().unwrap(),
        "--threads",
        "1",
        "--no-plot",
        "--quiet",
    ]));
    assert_ok(&stickslip(&[
        "run",
        s,
        "--out",
        two.to_str().unwrap(),
        "--threads",
        "2",
        "--no-plot",
        "--quiet",
    ]));
    let sharded = dir.join("sharded");
    for k in 0..3 {
        let shard = format!("{k}/3");
        assert_ok(&stickslip(&["run", s, "--out", sharded.to_str().unwrap(), "--shard", &shard, "--quiet"]));
    }
    let parts: Vec<String> =
        (0..3).map(|k| sharded.join(format!("shard-{k}-of-3")).display().to_string()).collect();
    let mut args = vec!["merge"];
    args.extend(parts.iter().map(String::as_str));
    assert_ok(&stickslip(&args));
    let (a, b, c) = (tables(&one), tables(&two), tables(&sharded));
    for (k, name) in ["runs", "summary", "boundary", "boundary_summary"].iter().enumerate() {
        assert!(a[k].equals_missing(&b[k]), "{name} differs between 1 and 2 threads");
        assert!(a[k].equals_missing(&c[k]), "{name} differs between one run and three merged shards");
    }
    assert!(a[2].height() > 0);
}

#[test]
fn a_boundary_study_killed_part_way_resumes_to_the_tables_of_an_uninterrupted_run() {
    let dir = scratch("finder-kill");
    let study = study_file(&dir, "replicated.json", REPLICATED);
    let s = study.to_str().unwrap();
    let killed = dir.join("killed");
    let mut child =
        command(&["run", s, "--out", killed.to_str().unwrap(), "--threads", "2", "--quiet", "--no-plot"])
            .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.02")
            .spawn()
            .unwrap();
    wait_for_parts(&mut child, &killed, 2);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.join("boundary.parquet").exists(), "the run finished before it was killed");
    assert_ok(&stickslip(&["run", s, "--out", killed.to_str().unwrap(), "--resume", "--no-plot", "--quiet"]));
    let whole = dir.join("whole");
    assert_ok(&stickslip(&["run", s, "--out", whole.to_str().unwrap(), "--no-plot", "--quiet"]));
    let (a, b) = (tables(&killed), tables(&whole));
    for (k, name) in ["runs", "summary", "boundary", "boundary_summary"].iter().enumerate() {
        assert!(a[k].equals_missing(&b[k]), "{name} differs after the resume");
    }
}

/// Issue 24, defect 3: a window of stick-slip (84.75 to 88.5 rpm on a 0.25 rpm grid)
/// inside a scan interval (80 to 90 rpm) whose ends both rotate. The finder reported a
/// critical speed of 78.98 rpm and no second transition; with its default probes it
/// finds the window and the critical speed at its top, in fewer than a quarter of the
/// runs of a grid at the tolerance, and lists the stretches it did not explore.
#[test]
fn the_finder_sees_a_window_inside_a_scan_interval_and_says_where_it_did_not_look() {
    let dir = scratch("window");
    let study = study_file(
        &dir,
        "window.json",
        r#"{"name":"window","model":{"bit":{"law":"stribeck"},"wob":{"static_n":40000,"amplitude_n":5000}},
            "simulation":{"duration_s":20,"dt_s":0.001,"skip_s":8,"elements":8},
            "boundary":{"axis":"table.speed_rpm","from":30,"to":150,"scan":13,"tolerance":0.25}}"#,
    );
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let found = read(&out.join("boundary.parquet"));
    let (lower, upper) = (floats(&found, "lower_rpm"), floats(&found, "upper_rpm"));
    assert_eq!(found.height(), 3, "{lower:?} {upper:?}");
    for ((lo, hi), edge) in lower.iter().zip(&upper).zip([(78.75, 79.0), (84.5, 84.75), (88.5, 88.75)]) {
        // Each bracket overlaps the dense grid's change and is within the tolerance.
        assert!(*lo <= edge.1 && *hi >= edge.0 && hi - lo <= 0.25, "[{lo}, {hi}] against {edge:?}");
    }
    let summary = read(&out.join("boundary_summary.parquet"));
    let critical = floats(&summary, "critical_rpm_mean")[0];
    assert!((88.5..=88.75).contains(&critical), "critical {critical}");
    assert_eq!(floats(&summary, "multiple_transitions"), vec![1.0]);
    let runs = read(&out.join("runs.parquet")).height();
    assert!(runs * 4 <= 481, "{runs} runs against a grid's 481");
    assert!(floats(&summary, "suspected_windows")[0] >= 1.0);
    let listed = strings(&summary, "suspected")[0].clone().unwrap();
    assert!(listed.starts_with("replicate 0: ") && listed.contains("(beside a change)"), "{listed}");
}

/// Issue 24, defect 3's remainder: islands of one grid point that the finder neither
/// found nor flagged (threshold law, 40 kN, one draw of a ten-study measurement). At
/// 0 kN a stick-slip run of one onset at 34 rpm between rotating ones; at 5 kN a
/// rotating run at 31.75 rpm between stick-slip ones, beside a stick-slip scan run of 2
/// onsets at 30 rpm. The runs beside them are marginal (a rotating run stuck part of
/// its window, a stick-slip run with at most two onsets): whether a neighbour's window
/// holds one more stall is chance. Each island is found, or lies in a stretch of its
/// line suspected for being beside a marginal run.
#[test]
fn an_island_beside_a_marginal_run_is_found_or_flagged() {
    let dir = scratch("islands");
    let model = r#""model":{"bit":{"law":"threshold","friction":0.504342193114749,"static_torque_nm":5641.841907777081},"wob":{"static_n":40000}},
        "simulation":{"duration_s":20,"dt_s":0.001,"skip_s":8,"elements":8}"#;
    // The islands, on a grid at the tolerance around them.
    let grid = study_file(
        &dir,
        "grid.json",
        &format!(
            r#"{{"name":"islands-grid",{model},"grid":{{"wob.amplitude_n":[0,5000],"table.speed_rpm":[31.5,31.75,32.0,33.75,34.0,34.25]}}}}"#
        ),
    );
    let dense = dir.join("dense");
    run_ok(&grid, &dense, &[]);
    let regimes: Vec<String> =
        strings(&read(&dense.join("runs.parquet")), "regime").into_iter().map(Option::unwrap).collect();
    let island = |k: usize, inside: &str, outside: &str| {
        regimes[k] == inside && regimes[k - 1] == outside && regimes[k + 1] == outside
    };
    assert!(island(4, "stick_slip", "rotating") && island(7, "rotating", "stick_slip"), "{regimes:?}");

    let study = study_file(
        &dir,
        "islands.json",
        &format!(
            r#"{{"name":"islands",{model},"grid":{{"wob.amplitude_n":[0,5000]}},
            "boundary":{{"axis":"table.speed_rpm","from":30,"to":150,"scan":13,"tolerance":0.25}}}}"#
        ),
    );
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let found = read(&out.join("boundary.parquet"));
    let (grid_point, lower, upper) =
        (floats(&found, "grid_point"), floats(&found, "lower_rpm"), floats(&found, "upper_rpm"));
    let summary = read(&out.join("boundary_summary.parquet"));
    let listed = strings(&summary, "suspected");
    for (g, at) in [(0, 34.0), (1, 31.75)] {
        let bracketed = (0..found.height())
            .any(|t| grid_point[t] == g as f64 && lower[t] < at + 0.25 && upper[t] > at - 0.25);
        let flagged = listed[g].as_deref().unwrap_or("").split("; ").any(|s| {
            let (_, stretch) = s.split_once(": ").unwrap();
            let (range, why) = stretch.split_once(" (").unwrap();
            let (lo, hi) = range.split_once(" to ").unwrap();
            let (lo, hi): (f64, f64) = (lo.parse().unwrap(), hi.parse().unwrap());
            lo < at && hi > at && why.starts_with("beside a marginal run")
        });
        assert!(bracketed || flagged, "grid point {g}: {at} rpm neither found nor flagged: {:?}", listed[g]);
    }
}

/// Issue 26, defect 1: `validate` and `design` counted a boundary study's scan as its
/// samples (1456 on 91 grid points for studies/critical-speed.json, which ran 2140 on 7),
/// and the report said "1456 samples". They count lines and the runs a line takes now:
/// its scan and probes at least, every node of its tree at most; the report counts the
/// runs that ran.
#[test]
fn a_boundary_study_is_counted_in_lines_and_runs() {
    let dir = scratch("boundary-count");
    let study = study_file(&dir, "finder.json", FINDER);
    let (code, stdout, stderr) = status(&stickslip(&["validate", study.to_str().unwrap()]));
    assert_eq!(code, 0, "{stderr}");
    // 2 lines; 5 scan points, 4 intervals probed 2 depths down (3 runs each): 17 runs a
    // line at least; the whole tree to 1 rpm (4 depths, 15 nodes an interval): 65.
    assert!(
        stdout.contains("a boundary study of 2 lines (2 grid point(s) x 1 replicate(s)), 34 to 130 runs"),
        "{stdout}"
    );
    let (code, _, stderr) = status(&stickslip(&["design", study.to_str().unwrap()]));
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("the 10 scan runs known up front") && stderr.contains("34 to 130 runs"),
        "{stderr}"
    );
    let out = dir.join("out");
    let (code, _, stderr) =
        status(&stickslip(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{stderr}");
    // The done line names every table written (it named runs and summary only).
    assert!(
        stderr.contains(
            "runs.parquet, summary.parquet, boundary.parquet, boundary_summary.parquet, study.json"
        ),
        "{stderr}"
    );
    let runs = read(&out.join("runs.parquet")).height();
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains(&format!("{runs} runs on 2 lines")), "the report counts the runs that ran");
    assert!(!report.contains("10 samples"), "the scan is not the study's sample count");
}
