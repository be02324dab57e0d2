//! `validate`, `simulate`, `schema`, `inspect`, and the exit statuses of bad input.

use super::util::*;

#[test]
fn validate_prints_the_samples_and_steps() {
    let out = stickslip(&["validate", "studies/table-speed-map.json"]);
    assert_ok(&out);
    let (_, stdout, _) = status(&out);
    assert!(
        stdout.contains("1200 samples (75 grid point(s) x 16 replicate(s)), at most 200000 steps per sample"),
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
            assert!(text.starts_with("sample,t_s,table_angle_rad,bit_angle_rad,bit_speed_rpm"));
            assert!(text.lines().nth(1).unwrap().starts_with("4,"), "the series says its sample");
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
    assert!(stdout.contains("runs.parquet: 18 rows x 42 columns"), "{stdout}");
    assert!(stdout.contains("summary.parquet: 6 rows x 100 columns"), "{stdout}");
    // A file of the user's among the time series is neither read nor listed (issue 13).
    std::fs::write(dir.join("timeseries/notes.txt"), "mine").unwrap();
    let out = stickslip(&["inspect", dir.to_str().unwrap()]);
    assert_ok(&out);
    assert!(!status(&out).1.contains("notes.txt"));
    // Issue 26: `inspect --json`, the same description for a program: every table's
    // shape and the summary's rows, their numbers those of summary.parquet.
    let out = stickslip(&["inspect", dir.to_str().unwrap(), "--json"]);
    assert_ok(&out);
    let json: serde_json::Value = serde_json::from_str(&status(&out).1).expect("inspect --json is JSON");
    assert_eq!(json["study"], "ci-smoke");
    assert_eq!(json["kind"], "samples");
    let tables = json["tables"].as_array().unwrap();
    let shape = |name: &str| {
        let t = tables.iter().find(|t| t["name"] == name).unwrap_or_else(|| panic!("{name} in {tables:?}"));
        (t["rows"].as_u64().unwrap(), t["columns"].as_u64().unwrap())
    };
    assert_eq!(shape("runs.parquet"), (18, 42));
    assert_eq!(shape("summary.parquet"), (6, 100));
    assert_eq!(shape("timeseries/sample-17.parquet"), (2001, 16));
    let summary = read(&dir.join("summary.parquet"));
    let rows = json["summary"].as_array().unwrap();
    assert_eq!(rows.len(), summary.height());
    let probability = floats(&summary, "stick_slip_probability");
    for (row, p) in rows.iter().zip(&probability) {
        assert_eq!(row["stick_slip_probability"].as_f64(), Some(*p));
        assert!(row["table.speed_rpm"].is_number() && row["samples"].is_u64(), "{row}");
    }
    assert!(json["identity"]["hash"].is_string(), "{}", json["identity"]);
    assert!(json["provenance"]["command"].is_array());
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

/// The catalogue of bad input (issue 5): each case is a study file that `run` refuses
/// with exit status 2, a message naming the field by its path and what is allowed, and
/// nothing written.
#[test]
fn the_catalogue_of_bad_input_is_refused_with_the_field_named() {
    let u = r#""bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}"#;
    let cases: Vec<(String, Vec<&str>)> = vec![
        ("{\"name\": \"x\",\n \"grid\": {,}}".into(), vec!["malformed JSON at line 2, column"]),
        (r#"{"name": "x", "model": {"bit": {"frction": 0.4}}}"#.into(), vec!["model.bit.frction", "did you mean `friction`", "allowed:"]),
        (r#"{"name": "x", "simulation": {"duration_s": "sixty"}}"#.into(), vec!["simulation.duration_s", "must be a number, got the text \"sixty\""]),
        (r#"{"model": {}}"#.into(), vec!["name: required field is missing"]),
        (r#"{"name": "x", "model": {"sections": [{"inner_diameter_m": 0.3}]}}"#.into(), vec!["model.sections.0.inner_diameter_m: must be below outer_diameter_m (0.1397), got 0.3"]),
        (r#"{"name": "x", "model": {"sections": [{"length_m": 0}]}}"#.into(), vec!["model.sections.0.length_m: must be > 0, got 0"]),
        (r#"{"name": "x", "model": {"sections": [{"youngs_modulus_pa": -2e11}]}}"#.into(), vec!["model.sections.0.youngs_modulus_pa: must be > 0"]),
        (r#"{"name": "x", "model": {"sections": [{"shear_modulus_pa": 0}]}}"#.into(), vec!["model.sections.0.shear_modulus_pa: must be > 0"]),
        (r#"{"name": "x", "model": {"sections": [{"density_kg_m3": 0}]}}"#.into(), vec!["model.sections.0.density_kg_m3: must be > 0"]),
        (r#"{"name": "x", "model": {"bit": {"radius_m": 0}}}"#.into(), vec!["model.bit.radius_m: must be > 0, got 0"]),
        (r#"{"name": "x", "simulation": {"dt_s": 0}}"#.into(), vec!["simulation.dt_s: must be > 0, got 0"]),
        (r#"{"name": "x", "model": {"bit": {"friction": -0.1}}}"#.into(), vec!["model.bit.friction: must be >= 0, got -0.1"]),
        (r#"{"name": "x", "model": {"damping": {"torsional_ratio": -0.01}}}"#.into(), vec!["model.damping.torsional_ratio: must be >= 0"]),
        (r#"{"name": "x", "simulation": {"skip_s": 60}}"#.into(), vec!["simulation.skip_s: must be below duration_s (60), got 60"]),
        (r#"{"name": "x", "simulation": {"elements": 0}}"#.into(), vec!["simulation.elements: must be at least 1, got 0"]),
        (r#"{"name": "x", "model": {"wall": {"inclination_deg": 120}}}"#.into(), vec!["model.wall.inclination_deg: must be between 0 and 90"]),
        (r#"{"name": "x", "model": {"bit": {"law": "coulomb"}}}"#.into(), vec!["model.bit.law", "unknown value `coulomb`", "`threshold`", "`stribeck`"]),
        (r#"{"name": "x", "grid": {"bit.frction": [0.4]}}"#.into(), vec!["grid.bit.frction: unknown parameter path", "did you mean `bit.friction`"]),
        (r#"{"name": "x", "grid": {"bit.law": [1]}}"#.into(), vec!["grid.bit.law", "is not a numeric field (it is a string)"]),
        (r#"{"name": "x", "random": {"samples": 4, "seed": 1, "parameters": {"simulation.elements": {"dist": "uniform", "min": 4, "max": 8}}}}"#.into(), vec!["random.parameters.simulation.elements", "integer field", "put it in `grid`"]),
        (format!(r#"{{"name": "x", "grid": {{"bit.friction": [0.5]}}, "random": {{"samples": 4, "seed": 1, "parameters": {{{u}}}}}}}"#), vec!["random.parameters.bit.friction", "also a grid axis"]),
        (r#"{"name": "x", "grid": {"table.speed_rpm": []}}"#.into(), vec!["grid.table.speed_rpm: an empty list: give at least one value"]),
        (r#"{"name": "x", "grid": {"table.speed_rpm": {"from": 30, "to": 90, "steps": 0}}}"#.into(), vec!["grid.table.speed_rpm.steps: must be between 1 and"]),
        (r#"{"name": "x", "grid": {"table.speed_rpm": {"from": 100, "to": 50, "step": 10}}}"#.into(), vec!["grid.table.speed_rpm.step: must lead from `from` (100) towards `to` (50)"]),
        (r#"{"name": "x", "random": {"samples": 4, "seed": 1, "parameters": {"bit.friction": {"dist": "uniform", "min": 0.6, "max": 0.4}}}}"#.into(), vec!["random.parameters.bit.friction.min: must not exceed max (0.4), got 0.6"]),
        (r#"{"name": "x", "random": {"samples": 4, "seed": 1, "parameters": {"bit.friction": {"dist": "normal", "mean": 0.5, "std": -0.05}}}}"#.into(), vec!["random.parameters.bit.friction.std: must be > 0, got -0.05"]),
        (format!(r#"{{"name": "x", "random": {{"samples": 6, "seed": 1, "method": "sobol", "parameters": {{{u}}}}}}}"#), vec!["random.samples: Sobol' needs a power of two, got 6; use 4 or 8"]),
        (format!(r#"{{"name": "x", "random": {{"samples": 6, "parameters": {{{u}}}}}}}"#), vec!["random.seed: required when `random` is present"]),
        (r#"{"name": "x", "random": {"samples": 4, "seed": 1, "parameters": {"bit.friction": {"dist": "gauss", "mean": 0.5}}}}"#.into(), vec!["random.parameters.bit.friction", "unknown value `gauss`", "`normal`"]),
        (r#"{"name": "x", "output": {"timeseries": {"samples": [5]}}}"#.into(), vec!["output.timeseries.samples: sample 5 does not exist: the study has samples 0 to 0"]),
    ];
    assert!(cases.len() >= 25);
    for (json, expect) in &cases {
        refused(json, expect);
    }
}

/// Issue 13 (part): names that lead outside results/, an output directory that is the
/// root, text after the study's object, and a top level that is no object are refused
/// with exit status 2 and nothing written.
#[test]
fn names_directories_and_stray_text_are_refused() {
    let name = "must be a plain directory name (no path separator, not `.` or `..`)";
    let cases: Vec<(&str, Vec<&str>)> = vec![
        (r#"{"name": ""}"#, vec!["name: ", name]),
        (r#"{"name": "."}"#, vec!["name: ", name]),
        (r#"{"name": ".."}"#, vec!["name: ", name]),
        (r#"{"name": "../../x"}"#, vec!["name: ", name, "got `../../x`"]),
        (r#"{"name": "/tmp/x"}"#, vec!["name: ", name]),
        (r#"{"name": "a\\b"}"#, vec!["name: ", name]),
        (r#"{"name": "x", "output": {"dir": "/"}}"#, vec!["output.dir: `/` is no directory of its own"]),
        (r#"{"name": "x"} trailing"#, vec!["text after the study's JSON object at line 1"]),
        (r#"{"name": "x"}{"name": "y"}"#, vec!["text after the study's JSON object"]),
        (r#"[{"name": "x"}]"#, vec!["a study file holds one JSON object, got a list"]),
        (r#""x""#, vec!["a study file holds one JSON object, got a string"]),
        (
            r#"{"name": "x", "simulation": {"elements": 4294967295}}"#,
            vec!["simulation.elements: must be at most 100000"],
        ),
        (
            r#"{"name": "x", "grid": {"sections.0.length_m": [1000, 2000], "sections.00.length_m": [3000]}}"#,
            vec!["grid.sections.00.length_m: names the same field as `sections.0.length_m` in grid"],
        ),
        (
            r#"{"name": "x", "grid": {"sections.0.length_m": [1000]}, "random": {"samples": 2, "seed": 1, "parameters": {"sections.00.length_m": {"dist": "uniform", "min": 1, "max": 2}}}}"#,
            vec![
                "random.parameters.sections.00.length_m: names the same field as `sections.0.length_m` in grid",
            ],
        ),
        (
            r#"{"name": "x", "random": {"samples": 1099511627776, "seed": 1, "method": "latin_hypercube", "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}}}"#,
            vec!["random.samples: a Latin hypercube of 1099511627776 samples"],
        ),
        (
            r#"{"name": "x", "simulation": {"duration_s": 1e9, "dt_s": 0.001}, "output": {"timeseries": {"samples": [0]}}}"#,
            vec![
                "output.timeseries.every: keeps 1 series, the longest of 1000000000001 points",
                "more than the 512 MB",
            ],
        ),
        // Issue 28: 64 series of 19,999,999 points were accepted (12 GB a thread); a
        // thread holds up to 8 at once, and those must fit 512 MB, each at its own time
        // step (a grid over it counts).
        (
            r#"{"name": "x", "grid": {"simulation.dt_s": [1e-3, 1e-6]}, "simulation": {"duration_s": 60, "skip_s": 10},
                "output": {"timeseries": {"samples": [1]}}}"#,
            vec!["keeps 1 series, the longest of 60000001 points"],
        ),
        (
            r#"{"name": "x", "simulation": {"duration_s": 1000, "skip_s": 10, "dt_s": 0.001},
                "random": {"samples": 64, "seed": 1, "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}},
                "output": {"timeseries": {"samples": [0, 1, 2, 3, 4, 5, 6, 7, 8], "every": 1}}}"#,
            vec![
                "keeps 9 series, the longest of 1000001 points (114 MB",
                "may hold 8 at once (its SIMD lanes), 916 MB",
                "set `every` to 2 or more",
            ],
        ),
    ];
    for (json, expect) in &cases {
        refused(json, expect);
    }
}

#[test]
fn a_missing_or_unreadable_study_file_and_an_unwritable_output_are_invalid_input() {
    let dir = scratch("unreadable");
    let out = stickslip(&["run", "studies/no-such-study.json", "--out", dir.join("out").to_str().unwrap()]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("studies/no-such-study.json: cannot read the study file"), "{stderr}");
    assert!(!dir.join("out").exists());
    // A directory is not a readable study file.
    let (code, _, stderr) = status(&stickslip(&["run", dir.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("cannot read the study file"), "{stderr}");
    // An output directory below a file cannot be made.
    let file = study_file(&dir, "a-file", "not a directory");
    let (code, _, stderr) =
        status(&stickslip(&["run", "studies/ci-smoke.json", "--out", file.join("out").to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--out: cannot write to"), "{stderr}");
}

#[test]
fn a_missing_study_file_is_invalid_input() {
    let out = stickslip(&["validate", "studies/no-such-study.json"]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 2);
    assert!(stderr.contains("no-such-study.json: cannot read the study file"), "{stderr}");
}

/// Every study shipped in studies/ is valid as it is.
#[test]
fn every_shipped_study_validates() {
    let mut count = 0;
    for entry in std::fs::read_dir(root().join("studies")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let out = stickslip(&["validate", path.to_str().unwrap()]);
            let (code, stdout, stderr) = status(&out);
            assert_eq!(code, 0, "{}: {stderr}", path.display());
            assert!(stdout.contains("is valid"), "{stdout}");
            count += 1;
        }
    }
    assert!(count >= 5, "{count} studies");
}

/// docs/study.schema.json is what `stickslip schema` prints, so that an editor that
/// follows a study's `"$schema"` key checks it against the real types; every shipped
/// study names it, and the key is accepted (and changes no identity).
#[test]
fn the_committed_schema_is_the_one_the_binary_prints() {
    let out = stickslip(&["schema"]);
    assert_ok(&out);
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let committed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("docs/study.schema.json")).unwrap())
            .unwrap();
    assert_eq!(
        printed, committed,
        "docs/study.schema.json is stale: run `stickslip schema > docs/study.schema.json`"
    );
    assert!(printed["properties"]["$schema"].is_object());
    for entry in std::fs::read_dir(root().join("studies")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let study: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(study["$schema"], "../docs/study.schema.json", "{}", path.display());
    }
    // The key is not part of what identifies a study's results.
    let dir = scratch("schema-key");
    let with = study_file(
        &dir,
        "with.json",
        r#"{"$schema": "x.json", "name": "k", "simulation": {"duration_s": 2, "skip_s": 1, "elements": 2}}"#,
    );
    let without = study_file(
        &dir,
        "without.json",
        r#"{"name": "k", "simulation": {"duration_s": 2, "skip_s": 1, "elements": 2}}"#,
    );
    let out_dir = dir.join("out");
    assert_ok(&stickslip(&[
        "run",
        with.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]));
    let (code, _, stderr) = status(&stickslip(&[
        "run",
        without.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--resume",
        "--quiet",
        "--no-plot",
    ]));
    assert_eq!(code, 0, "{stderr}");
}

/// The journal interval comes through clap (`--journal-interval-s` or
/// STICKSLIP_JOURNAL_INTERVAL_S, shown in --help); a value that is not a positive finite
/// number of seconds is refused with exit status 2 and nothing written (1e300 used to
/// panic, and a word was silently ignored).
#[test]
fn a_bad_journal_interval_is_refused() {
    let dir = scratch("interval");
    for bad in ["1e300", "0", "-1", "soon", "NaN"] {
        let out = command(&["run", "studies/ci-smoke.json", "--out", dir.join("out").to_str().unwrap()])
            .env("STICKSLIP_JOURNAL_INTERVAL_S", bad)
            .output()
            .unwrap();
        let (code, _, stderr) = status(&out);
        assert_eq!(code, 2, "{bad}: {stderr}");
        assert!(stderr.contains("must be a positive number of seconds up to 1e6"), "{bad}: {stderr}");
        assert!(!dir.join("out").exists());
    }
    let (_, help, _) = status(&stickslip(&["run", "--help"]));
    assert!(help.contains("[env: STICKSLIP_JOURNAL_INTERVAL_S="), "{help}");
}

/// `stickslip completions bash` prints a script that bash completes commands and flags
/// with (clap_complete).
#[test]
fn bash_completes_commands_and_flags() {
    let dir = scratch("completions");
    let out = stickslip(&["completions", "bash"]);
    assert_ok(&out);
    let script = dir.join("stickslip.bash");
    std::fs::write(&script, &out.stdout).unwrap();
    let complete = |words: &str, cword: usize| {
        let line = format!(
            "source {}; COMP_WORDS=({words}); COMP_CWORD={cword}; COMP_LINE='{words}'; COMP_POINT=${{#COMP_LINE}}; \
             _stickslip stickslip \"${{COMP_WORDS[$COMP_CWORD]}}\" \"${{COMP_WORDS[$COMP_CWORD-1]}}\"; echo \"${{COMPREPLY[@]}}\"",
            script.display()
        );
        let out = std::process::Command::new("bash").args(["-c", &line]).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    assert!(complete("stickslip r", 1).split_whitespace().any(|w| w == "run"));
    assert!(complete("stickslip run --jo", 2).contains("--journal-interval-s"));
    let (code, _, _) = status(&stickslip(&["completions", "nosuchshell"]));
    assert_eq!(code, 2);
}

/// Every results directory records how it was made (study.json's `provenance`), with the
/// thread count as the pool reports it: RAYON_NUM_THREADS counts, not the core count;
/// `inspect` prints it.
#[test]
fn the_results_record_their_provenance() {
    let dir = scratch("provenance");
    let out = command(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--no-plot"])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert_ok(&out);
    let (_, _, stderr) = status(&out);
    assert!(stderr.contains("on 1 threads"), "{stderr}");
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    let p = &study["provenance"];
    assert_eq!(p["threads"], 1);
    assert_eq!(p["engine_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["command"][1], "run");
    assert_eq!(p["command"][2], "studies/ci-smoke.json");
    for key in ["started", "finished"] {
        let t = p[key].as_str().unwrap();
        assert!(t.len() == 24 && t.ends_with('Z') && t.as_bytes()[10] == b'T', "{key}: {t}");
    }
    assert!(p["started"].as_str() <= p["finished"].as_str());
    assert!(p["wall_time_s"].as_f64().unwrap() > 0.0 && p["cpu_time_s"].as_f64().unwrap() >= 0.0);
    let (_, report, _) = status(&stickslip(&["inspect", dir.to_str().unwrap()]));
    assert!(report.contains("made by: stickslip ") && report.contains(", 1 thread(s)"), "{report}");
}

/// Issue 13: `validate` of a grid of 10^12 points answers at once (it once checked
/// every point, for hours), and still refuses an invalid value of any axis.
#[test]
fn validate_of_a_grid_of_10_to_the_12_points_answers_at_once() {
    let dir = scratch("huge-grid");
    let grid = |friction_from: f64| {
        format!(
            r#"{{"name": "huge-grid", "grid": {{
                "table.speed_rpm": {{"from": 30, "to": 150, "steps": 1000}},
                "bit.friction": {{"from": {friction_from}, "to": 0.7, "steps": 1000}},
                "wob.amplitude_n": {{"from": 0, "to": 15000, "steps": 1000}},
                "bit.static_torque_nm": {{"from": 4000, "to": 6000, "steps": 1000}}}}}}"#
        )
    };
    let run = |json: &str| {
        let path = study_file(&dir, "grid.json", json);
        let mut child = command(&["validate", path.to_str().unwrap()])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let started = std::time::Instant::now();
        while child.try_wait().unwrap().is_none() {
            if started.elapsed() > std::time::Duration::from_secs(20) {
                child.kill().unwrap();
                panic!("validate of 10^12 grid points did not answer in 20 s");
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        status(&child.wait_with_output().unwrap())
    };
    let (code, stdout, stderr) = run(&grid(0.3));
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("1000000000000 samples"), "{stdout}");
    let (code, _, stderr) = run(&grid(-0.3));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("bit.friction") || stderr.contains("friction"), "{stderr}");
}

/// Issue 26: `--set PATH=VALUE` on run, validate, design and simulate: the same study,
/// tables and identity as the edited file; the same checks; `simulate` without a study
/// is the default model.
#[test]
fn overrides_from_the_command_line_equal_an_edited_file() {
    let dir = scratch("set");
    let base = r#"{"name": "set", "simulation": {"duration_s": 4, "skip_s": 2, "elements": 4},
        "grid": {"wob.amplitude_n": [0, 15000], "table.speed_rpm": [40]}}"#;
    let study = study_file(&dir, "base.json", base);
    let edited = study_file(
        &dir,
        "edited.json",
        r#"{"name": "set", "model": {"bit": {"friction": 0.45}},
            "simulation": {"duration_s": 4, "skip_s": 2, "elements": 6},
            "grid": {"wob.amplitude_n": [0, 15000], "table.speed_rpm": [40, 90]}}"#,
    );
    let set = [
        "--set",
        "bit.friction=0.45",
        "--set",
        "simulation.elements=6",
        "--set",
        "grid.table.speed_rpm=[40, 90]",
    ];
    let (with, by_file) = (dir.join("with"), dir.join("file"));
    let mut args =
        vec!["run", study.to_str().unwrap(), "--out", with.to_str().unwrap(), "--quiet", "--no-plot"];
    args.extend(set);
    assert_ok(&stickslip(&args));
    run_ok(&edited, &by_file, &[]);
    let runs = |d: &std::path::Path| read(&d.join("runs.parquet")).drop("wall_time_s").unwrap();
    assert_eq!(runs(&with), runs(&by_file));
    assert_eq!(runs(&with).height(), 4, "the grid's order is kept: wob first");
    let identity = |d: &std::path::Path| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("study.json")).unwrap()).unwrap();
        v["identity"]["hash"].clone()
    };
    assert_eq!(identity(&with), identity(&by_file));
    let text = std::fs::read_to_string(with.join("study.json")).unwrap();
    assert!(text.contains("--set") && text.contains("bit.friction=0.45"), "the provenance has the overrides");
    // validate and design count what the overrides make.
    let (code, stdout, _) =
        status(&stickslip(&["validate", study.to_str().unwrap(), "--set", "grid.table.speed_rpm=[1, 2, 3]"]));
    assert_eq!(code, 0);
    assert!(stdout.contains("6 samples (6 grid point(s)"), "{stdout}");
    let (code, stdout, _) =
        status(&stickslip(&["design", study.to_str().unwrap(), "--set", "grid.table.speed_rpm=[50]"]));
    assert_eq!(code, 0);
    assert_eq!(stdout.lines().count(), 3, "{stdout}");
    // The same checks and messages as the file.
    let (code, _, stderr) =
        status(&stickslip(&["validate", study.to_str().unwrap(), "--set", "bit.frction=0.4"]));
    assert_eq!(code, 2);
    assert!(stderr.contains("model.bit.frction") && stderr.contains("did you mean `friction`"), "{stderr}");
    let (code, _, stderr) =
        status(&stickslip(&["validate", study.to_str().unwrap(), "--set", "bit.friction=-1"]));
    assert_eq!(code, 2);
    assert!(stderr.contains("bit.friction: must be >= 0"), "{stderr}");
    // simulate with no study: the default model, a point in, metrics out.
    let point = [
        "--set",
        "table.speed_rpm=120",
        "--set",
        "simulation.duration_s=4",
        "--set",
        "simulation.skip_s=2",
        "--set",
        "simulation.elements=4",
    ];
    let mut args = vec!["simulate"];
    args.extend(point);
    let out = stickslip(&args);
    assert_ok(&out);
    let alone: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let file = study_file(
        &dir,
        "point.json",
        r#"{"name": "point", "model": {"table": {"speed_rpm": 120}},
            "simulation": {"duration_s": 4, "skip_s": 2, "elements": 4}}"#,
    );
    let out = stickslip(&["simulate", file.to_str().unwrap()]);
    assert_ok(&out);
    let by_file: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(alone["metrics"], by_file["metrics"]);
}

/// Issue 26: `validate --json` is machine-readable, and says an invalid study in JSON
/// too (exit status 2).
#[test]
fn validate_speaks_json_when_asked() {
    let out = stickslip(&["validate", "studies/ci-smoke.json", "--json"]);
    assert_ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["valid"], true);
    assert_eq!(v["kind"], "samples");
    assert_eq!(
        (v["samples"].as_u64(), v["grid_points"].as_u64(), v["replicates"].as_u64()),
        (Some(18), Some(6), Some(3))
    );
    assert_eq!(v["steps_per_sample"], 20000);
    assert!(v["estimate"]["most_s"].as_f64().unwrap() > 0.0);
    let out = stickslip(&["validate", "studies/ci-smoke.json", "--json", "--set", "bit.friction=-1"]);
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["valid"], false);
    assert!(v["error"].as_str().unwrap().contains("bit.friction: must be >= 0"), "{v}");
}

/// Issue 26, defect 9: `validate -` reads the study from standard input.
#[test]
fn a_study_can_come_from_standard_input() {
    use std::io::Write;
    let mut child = command(&["validate", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let text = std::fs::read_to_string(root().join("studies/ci-smoke.json")).unwrap();
    child.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("study `ci-smoke` is valid: 18 samples"));
}

/// Issue 26, defect 9: `inspect` of a committed results directory in a fresh clone (its
/// figures and README, no study.json) said "No such file or directory (os error 2)";
/// it names the file it needs and what makes it.
#[test]
fn a_directory_without_results_says_which_file_and_what_to_do() {
    let dir = scratch("no-results");
    std::fs::create_dir_all(dir.join("figures")).unwrap();
    std::fs::write(dir.join("README.md"), "figures only\n").unwrap();
    let (code, _, stderr) = status(&stickslip(&["inspect", dir.to_str().unwrap()]));
    assert_eq!(code, 2);
    assert!(stderr.contains("no study.json"), "{stderr}");
    assert!(stderr.contains("stickslip run"), "{stderr}");
}

/// The README's commands run in a fresh clone: a shipped study's committed results
/// either are whole (with their study.json, so the run finds them complete) or keep
/// their tables out of the directory's own names (in evidence/), which a run would
/// refuse as files stickslip did not write (the main study's did, since issue 23).
#[test]
fn committed_results_leave_every_shipped_study_free_to_run() {
    let Ok(listed) =
        std::process::Command::new("git").args(["ls-files", "results"]).current_dir(root()).output()
    else {
        return;
    };
    let tracked: Vec<String> = String::from_utf8_lossy(&listed.stdout).lines().map(str::to_string).collect();
    for entry in std::fs::read_dir(root().join("studies")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let study: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let dir = study["output"]["dir"]
            .as_str()
            .map_or_else(|| format!("results/{}", study["name"].as_str().unwrap()), str::to_string);
        let own: Vec<&String> = tracked
            .iter()
            .filter(|f| f.strip_prefix(&format!("{dir}/")).is_some_and(|rest| !rest.contains('/')))
            .collect();
        if own.iter().any(|f| f.ends_with("/study.json")) {
            continue;
        }
        let tables: Vec<&&String> = own.iter().filter(|f| f.ends_with(".parquet")).collect();
        assert!(tables.is_empty(), "{}: {dir} commits {tables:?} without its study.json", path.display());
    }
}
