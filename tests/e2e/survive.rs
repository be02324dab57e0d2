//! Studies that survive: kill -9 and --resume, shards and merge, failures as rows.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use super::util::*;

const LONG: &str = r#"{
  "name": "long",
  "simulation": { "duration_s": 20, "skip_s": 8, "elements": 10 },
  "grid": { "table.speed_rpm": { "from": 30, "to": 150, "steps": 25 }, "wob.amplitude_n": [0, 15000] },
  "random": { "samples": 16, "seed": 4, "method": "monte_carlo",
    "parameters": { "bit.friction": { "dist": "uniform", "min": 0.4, "max": 0.6 } } },
  "output": { "timeseries": { "samples": [0, 799], "every": 50 } }
}"#;

fn without_wall_time(dir: &std::path::Path, table: &str) -> polars::prelude::DataFrame {
    let df = read(&dir.join(table));
    if table == "runs.parquet" { df.drop("wall_time_s").unwrap() } else { df }
}

/// Asserts that runs.parquet (but `wall_time_s`) and summary.parquet of `a` and `b` are
/// equal; `what` says which case failed.
fn assert_same_tables(a: &Path, b: &Path, what: &str) {
    for table in ["runs.parquet", "summary.parquet"] {
        assert!(
            without_wall_time(a, table).equals_missing(&without_wall_time(b, table)),
            "{what}: {table} differs"
        );
    }
}

#[test]
fn a_run_killed_part_way_resumes_to_the_tables_of_an_uninterrupted_run() {
    let dir = scratch("kill");
    let study = study_file(&dir, "long.json", LONG);
    let killed = dir.join("killed");
    let mut child = command(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        killed.to_str().unwrap(),
        "--threads",
        "2",
        "--quiet",
    ])
    .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.05")
    .spawn()
    .unwrap();
    // Kill -9 as soon as the journal holds a part.
    let journal = killed.join(".journal");
    wait_for_parts(&mut child, &killed, 1);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.join("runs.parquet").exists(), "the run finished before it was killed");

    // Without --resume the interrupted run is not overwritten.
    let out = stickslip(&["run", study.to_str().unwrap(), "--out", killed.to_str().unwrap(), "--quiet"]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("holds an interrupted run of this study: --resume"), "{stderr}");

    let out = stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        killed.to_str().unwrap(),
        "--resume",
        "--threads",
        "2",
    ]);
    assert_ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let done: u64 = stderr
        .split("resuming: ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no resume line in: {stderr}"));
    assert!(done > 0 && done < 800, "{done} samples were journaled before the kill");
    assert!(!journal.exists(), "the journal is removed once the tables are written");

    let whole = dir.join("whole");
    assert_ok(&stickslip(&["run", study.to_str().unwrap(), "--out", whole.to_str().unwrap(), "--quiet"]));
    assert_same_tables(&killed, &whole, "");
    for sample in [0, 799] {
        let name = format!("timeseries/sample-{sample}.parquet");
        assert!(read(&killed.join(&name)).equals_missing(&read(&whole.join(&name))), "{name} differs");
    }
}

#[test]
fn a_changed_study_or_another_studys_directory_is_refused_with_what_differs() {
    let dir = scratch("identity");
    let out = dir.join("out");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", out.to_str().unwrap(), "--quiet"]));
    let changed = study_file(
        &dir,
        "changed.json",
        &std::fs::read_to_string(root().join("studies/ci-smoke.json"))
            .unwrap()
            .replace("\"duration_s\": 20", "\"duration_s\": 16"),
    );
    let refused = stickslip(&["run", changed.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"]);
    let (code, _, stderr) = status(&refused);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("simulation.duration_s: 20.0 there, 16.0 in this study"), "{stderr}");
    assert!(stderr.contains("--force"), "{stderr}");
    // --force starts over; --resume of the finished study has nothing to do.
    assert_ok(&stickslip(&[
        "run",
        changed.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
        "--quiet",
    ]));
    assert!(
        !out.join("timeseries/sample-17.parquet").exists()
            || read(&out.join("timeseries/sample-17.parquet")).height() == 1601
    );
    let again = stickslip(&["run", changed.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"]);
    assert_ok(&again);
    assert!(status(&again).2.contains("done: 0 samples"), "{}", status(&again).2);
}

/// Runs the smoke study as every shard K/`count` into `out`; returns the shard directories.
fn run_shards(out: &Path, count: u64) -> Vec<PathBuf> {
    (0..count)
        .map(|k| {
            let shard = format!("{k}/{count}");
            let args = [
                "run",
                "studies/ci-smoke.json",
                "--out",
                out.to_str().unwrap(),
                "--shard",
                &shard,
                "--quiet",
            ];
            assert_ok(&stickslip(&args));
            out.join(format!("shard-{k}-of-{count}"))
        })
        .collect()
}

#[test]
fn three_shards_merge_to_the_tables_of_a_one_shot_run() {
    let dir = scratch("shards");
    let sharded = dir.join("sharded");
    let parts = run_shards(&sharded, 3);
    for (k, part) in parts.iter().enumerate() {
        let part = read(&part.join("runs.parquet"));
        assert_eq!(part.height(), 6);
        assert!(floats(&part, "sample").iter().all(|s| *s as usize % 3 == k));
    }
    let shard_dirs: Vec<String> = parts.iter().map(|p| p.display().to_string()).collect();
    let args = |dirs: &[&String]| {
        let mut a = vec!["merge"];
        a.extend(dirs.iter().map(|d| d.as_str()));
        stickslip(&a)
    };
    // Missing, duplicated and foreign shards are refused, naming them.
    let (code, _, stderr) = status(&args(&[&shard_dirs[0], &shard_dirs[2]]));
    assert_eq!(code, 2);
    assert!(stderr.contains("missing shard(s) 1 of 3"), "{stderr}");
    let (code, _, stderr) = status(&args(&[&shard_dirs[0], &shard_dirs[1], &shard_dirs[1]]));
    assert_eq!(code, 2);
    assert!(stderr.contains("shard 1/3 is given twice"), "{stderr}");
    let other = dir.join("other");
    let changed = study_file(
        &dir,
        "other.json",
        &std::fs::read_to_string(root().join("studies/ci-smoke.json"))
            .unwrap()
            .replace("\"seed\": 11", "\"seed\": 12"),
    );
    assert_ok(&stickslip(&[
        "run",
        changed.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
        "--shard",
        "2/3",
        "--quiet",
    ]));
    let foreign = other.join("shard-2-of-3").display().to_string();
    let (code, _, stderr) = status(&args(&[&shard_dirs[0], &shard_dirs[1], &foreign]));
    assert_eq!(code, 2);
    assert!(stderr.contains("parts of different studies") && stderr.contains("random.seed"), "{stderr}");

    assert_ok(&args(&[&shard_dirs[0], &shard_dirs[1], &shard_dirs[2]]));
    let whole = dir.join("whole");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", whole.to_str().unwrap(), "--quiet"]));
    for table in
        ["runs.parquet", "summary.parquet", "timeseries/sample-0.parquet", "timeseries/sample-17.parquet"]
    {
        assert!(
            without_wall_time(&sharded, table).equals_missing(&without_wall_time(&whole, table)),
            "{table} differs"
        );
    }
}

const FAILING: &str = r#"{
  "name": "failing",
  "simulation": { "duration_s": 3, "skip_s": 1, "elements": 4 },
  "grid": { "table.speed_rpm": [60, 1e306], "wob.amplitude_n": [0, 1e300] },
  "random": { "samples": 8, "seed": 3, "method": "latin_hypercube",
    "parameters": { "bit.friction": { "dist": "normal", "mean": 0.1, "std": 0.2 } } }
}"#;

#[test]
fn each_kind_of_failure_is_a_row_and_the_study_finishes() {
    let dir = scratch("failures");
    let study = study_file(&dir, "failing.json", FAILING);
    let out_dir = dir.join("out");
    let out = stickslip(&["run", study.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("samples failed (first: sample"), "{stderr}");
    let runs = read(&out_dir.join("runs.parquet"));
    let errors = strings(&runs, "error");
    let friction = floats(&runs, "bit.friction");
    let (speed, amplitude) = (floats(&runs, "table.speed_rpm"), floats(&runs, "wob.amplitude_n"));
    let mut kinds = [0; 3];
    for i in 0..32 {
        let e = errors[i].clone().unwrap_or_default();
        if friction[i] < 0.0 {
            assert!(e.starts_with("invalid input: bit.friction: must be >= 0"), "{e}");
            kinds[0] += 1;
        } else if amplitude[i] > 1e200 && speed[i] > 1e300 {
            // Both at once: whichever field gives out first.
            assert!(e.contains("did not converge") || e.contains("non-finite"), "{i}: {e}");
        } else if amplitude[i] > 1e200 {
            assert!(e.contains("axial bit equation did not converge"), "{i}: {e}");
            kinds[1] += 1;
        } else if speed[i] > 1e300 {
            assert!(e.contains("torsional state became non-finite"), "{i}: {e}");
            kinds[2] += 1;
        } else {
            assert!(errors[i].is_none(), "{i}: {e}");
        }
    }
    assert!(kinds.iter().all(|&k| k > 0), "{kinds:?}");
    // The summary counts the failures per grid point.
    let summary = read(&out_dir.join("summary.parquet"));
    let failed = floats(&summary, "failed");
    let bad_draws = friction[..8].iter().filter(|f| **f < 0.0).count() as f64;
    assert_eq!(failed, vec![bad_draws, 8.0, 8.0, 8.0]);

    // --fail-fast stops at the first failure with exit status 1.
    let out = stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        dir.join("fast").to_str().unwrap(),
        "--fail-fast",
        "--threads",
        "1",
    ]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("stopped by --fail-fast"), "{stderr}");
}

#[test]
fn a_study_whose_samples_all_fail_exits_1_with_the_first_reason() {
    let dir = scratch("all-fail");
    let study = study_file(
        &dir,
        "all.json",
        r#"{ "name": "all", "simulation": { "duration_s": 3, "skip_s": 1, "elements": 4 },
             "grid": { "wob.amplitude_n": [1e300, 1e301] } }"#,
    );
    let out = stickslip(&["run", study.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    let (code, _, stderr) = status(&out);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr
            .contains("all 2 samples failed; the first (sample 0): the axial bit equation did not converge"),
        "{stderr}"
    );
}

/// The Slurm scripts, run as Slurm would run them (one task per shard, then the merge),
/// give the tables of a one-shot run.
#[test]
fn the_slurm_scripts_run_shards_and_merge() {
    let dir = scratch("slurm");
    let out = dir.join("out");
    let env = |cmd: &mut Command| {
        cmd.current_dir(root())
            .env("STICKSLIP", env!("CARGO_BIN_EXE_stickslip"))
            .env("STUDY", "studies/ci-smoke.json")
            .env("SHARDS", "2")
            .env("OUT", &out)
            .env("SLURM_CPUS_PER_TASK", "1");
    };
    for task in ["0", "1"] {
        let mut cmd = Command::new("bash");
        cmd.arg("scripts/slurm/shard.sbatch").env("SLURM_ARRAY_TASK_ID", task);
        env(&mut cmd);
        assert_ok(&cmd.output().unwrap());
    }
    // A requeued task whose shard had finished does not recompute it (issue 13).
    let shard_runs = out.join("shard-0-of-2/runs.parquet");
    let modified = std::fs::metadata(&shard_runs).unwrap().modified().unwrap();
    let mut again = Command::new("bash");
    again.arg("scripts/slurm/shard.sbatch").env("SLURM_ARRAY_TASK_ID", "0");
    env(&mut again);
    assert_ok(&again.output().unwrap());
    assert_eq!(
        std::fs::metadata(&shard_runs).unwrap().modified().unwrap(),
        modified,
        "the shard was recomputed"
    );
    let mut cmd = Command::new("bash");
    cmd.arg("scripts/slurm/merge.sbatch");
    env(&mut cmd);
    assert_ok(&cmd.output().unwrap());
    let whole = dir.join("whole");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", whole.to_str().unwrap(), "--quiet"]));
    assert!(
        without_wall_time(&out, "runs.parquet").equals_missing(&without_wall_time(&whole, "runs.parquet"))
    );
}

/// A directory whose files stickslip did not write is never cleared: here the output
/// directory holds the study file itself, named study.json, and other files of the user.
/// A run of `study` into `out`, with and without --force, is refused with `message`
/// (exit status 2).
fn refused_with_and_without_force(study: &Path, out: &Path, message: &str) {
    for force in [false, true] {
        let mut args = vec!["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"];
        if force {
            args.push("--force");
        }
        let (code, _, stderr) = status(&stickslip(&args));
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains(message), "{stderr}");
    }
}

#[test]
fn files_stickslip_did_not_write_are_never_removed() {
    let dir = scratch("foreign");
    let text = std::fs::read_to_string(root().join("studies/ci-smoke.json")).unwrap();
    let study = study_file(&dir, "study.json", &text);
    std::fs::create_dir_all(dir.join("timeseries")).unwrap();
    std::fs::write(dir.join("timeseries/notes.txt"), "mine").unwrap();
    refused_with_and_without_force(&study, &dir, "holds study.json that stickslip did not write");
    assert_eq!(std::fs::read_to_string(&study).unwrap(), text);
    // In a directory of its own the run succeeds, and a rerun with --force keeps the
    // user's other files.
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("timeseries")).unwrap();
    std::fs::write(out.join("timeseries/notes.txt"), "mine").unwrap();
    run_ok(&study, &out, &[]);
    run_ok(&study, &out, &["--force"]);
    assert_eq!(std::fs::read_to_string(out.join("timeseries/notes.txt")).unwrap(), "mine");
    assert!(out.join("timeseries/sample-0.parquet").exists());

    // Issue 13: a series by our name in a directory without results of ours is the
    // user's: refused, never overwritten or removed.
    let theirs = dir.join("theirs");
    std::fs::create_dir_all(theirs.join("timeseries")).unwrap();
    std::fs::write(theirs.join("timeseries/sample-0.parquet"), "mine").unwrap();
    refused_with_and_without_force(
        &study,
        &theirs,
        "holds timeseries/sample-0.parquet that stickslip did not write",
    );
    assert_eq!(std::fs::read_to_string(theirs.join("timeseries/sample-0.parquet")).unwrap(), "mine");
}

/// Issue 13 (part): a run of the same study into its finished directory, as
/// `stickslip run results/x/study.json` does, is a no-op that says the study is complete;
/// it used to clear the results first and recompute them. `--force` recomputes.
#[test]
fn a_rerun_of_a_finished_study_changes_nothing() {
    let dir = scratch("rerun");
    let out = dir.join("out");
    assert_ok(&stickslip(&[
        "run",
        "studies/ci-smoke.json",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]));
    let runs = out.join("runs.parquet");
    let (before, modified) =
        (std::fs::read(&runs).unwrap(), std::fs::metadata(&runs).unwrap().modified().unwrap());
    std::thread::sleep(std::time::Duration::from_millis(20));
    let again = stickslip(&["run", out.join("study.json").to_str().unwrap(), "--no-plot"]);
    assert_ok(&again);
    let (_, _, stderr) = status(&again);
    assert!(stderr.contains("is complete") && stderr.contains("nothing to do"), "{stderr}");
    assert_eq!(std::fs::read(&runs).unwrap(), before);
    assert_eq!(std::fs::metadata(&runs).unwrap().modified().unwrap(), modified, "the tables were rewritten");
    let forced = stickslip(&[
        "run",
        "studies/ci-smoke.json",
        "--out",
        out.to_str().unwrap(),
        "--force",
        "--quiet",
        "--no-plot",
    ]);
    assert_ok(&forced);
    assert_ne!(std::fs::metadata(&runs).unwrap().modified().unwrap(), modified, "--force recomputes");
}

/// Issue 13 (part): `submit.sh STUDY SHARDS [OUT] -- OPTIONS` passes the options to both
/// sbatch calls (an sbatch stand-in on PATH records what it is given).
#[test]
fn submit_passes_sbatch_options_to_both_jobs() {
    let dir = scratch("submit");
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let log = dir.join("sbatch.log");
    let fake = bin.join("sbatch");
    std::fs::write(&fake, format!("#!/usr/bin/env bash\necho \"$*\" >> {}\necho 42\n", log.display()))
        .unwrap();
    std::fs::set_permissions(&fake, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let run = |args: &[&str]| {
        Command::new("bash")
            .arg("scripts/slurm/submit.sh")
            .args(args)
            .current_dir(root())
            .env("PATH", &path)
            .output()
            .unwrap()
    };
    assert_ok(&run(&["studies/ci-smoke.json", "3", "out/x", "--", "--cpus-per-task=2", "--partition=short"]));
    let calls = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = calls.lines().collect();
    assert_eq!(lines.len(), 2, "{calls}");
    assert!(
        lines[0].contains("--array=0-2")
            && lines[0].ends_with("--cpus-per-task=2 --partition=short scripts/slurm/shard.sbatch"),
        "{calls}"
    );
    assert!(
        lines[1].contains("--dependency=afterok:42")
            && lines[1].ends_with("--cpus-per-task=2 --partition=short scripts/slurm/merge.sbatch"),
        "{calls}"
    );
    // Without OUT, and without options.
    std::fs::remove_file(&log).unwrap();
    let out = run(&["studies/ci-smoke.json", "2", "--", "--time=01:00:00"]);
    assert_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("results in results/ci-smoke"));
    assert!(std::fs::read_to_string(&log).unwrap().lines().all(|l| l.contains("--time=01:00:00")));
    std::fs::remove_file(&log).unwrap();
    assert_ok(&run(&["studies/ci-smoke.json", "2"]));
    assert_eq!(std::fs::read_to_string(&log).unwrap().lines().count(), 2);
}

/// Issue 13 (part): with more shards than samples, a shard with no sample finishes with
/// empty tables (it used to exit 1 and leave a journal no command finished), and merge
/// takes it: 20 shards of 18 samples merge to the one-shot run.
#[test]
fn more_shards_than_samples_merge_to_the_whole_run() {
    let dir = scratch("many-shards");
    let out = dir.join("out");
    let shards = run_shards(&out, 20);
    assert_eq!(read(&out.join("shard-19-of-20/runs.parquet")).height(), 0);
    assert!(!out.join("shard-19-of-20/.journal").exists());
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|s| s.display().to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    assert_ok(&stickslip(&args));
    let whole = dir.join("whole");
    assert_ok(&stickslip(&[
        "run",
        "studies/ci-smoke.json",
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]));
    assert!(
        without_wall_time(&out, "runs.parquet").equals_missing(&without_wall_time(&whole, "runs.parquet"))
    );
}

/// Issue 13 (part): a run holds its output directory's lock for its whole life; a second
/// run into the same directory is refused, naming the directory and the holder's pid,
/// and the first finishes with every sample once. (Two runs used to both exit 0 with
/// 2009-2010 rows for 2000 samples.)
#[test]
fn a_second_run_into_a_busy_directory_is_refused() {
    let dir = scratch("busy");
    let out = dir.join("out");
    let study = study_file(
        &dir,
        "busy.json",
        r#"{ "name": "busy", "simulation": { "duration_s": 60, "skip_s": 20, "elements": 20 },
             "random": { "samples": 120, "seed": 3, "parameters": {
               "table.speed_rpm": { "dist": "uniform", "min": 40, "max": 120 } } } }"#,
    );
    let mut first = command(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
        "--no-plot",
    ])
    .spawn()
    .unwrap();
    let lock = out.join(".stickslip.lock");
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&lock).map_or(true, |t| t.trim().is_empty()) {
        assert!(started.elapsed().as_secs() < 30, "the first run never took the lock");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let (code, _, stderr) = status(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]));
    let still_running = first.try_wait().unwrap().is_none();
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(&format!(
            "{} is in use by another run of stickslip (pid {})",
            out.display(),
            first.id()
        )),
        "{stderr}"
    );
    assert!(still_running, "the first run finished before the second tried: make the study longer");
    assert!(first.wait().unwrap().success());
    let runs = read(&out.join("runs.parquet"));
    assert_eq!(floats(&runs, "sample"), (0..120).map(f64::from).collect::<Vec<_>>());
    // The lock went with its process: a new run goes ahead.
    run_ok(&study, &out, &[]);
}

/// Issue 13 (part): a run killed between its final renames (runs.parquet in place,
/// study.json not yet, the journal still there) leaves a directory that `--resume`
/// completes. It used to refuse it, `--force` too: "holds runs.parquet that stickslip
/// did not write". (The state is made by a --fail-fast stop, which keeps the journal,
/// and the runs.parquet of a finished run of the same study.)
#[test]
fn a_kill_between_the_final_renames_resumes() {
    let dir = scratch("half-committed");
    let study = study_file(
        &dir,
        "f.json",
        r#"{ "name": "f", "simulation": { "duration_s": 4, "skip_s": 2, "elements": 4 },
             "random": { "samples": 8, "seed": 5, "parameters": {
               "bit.friction": { "dist": "normal", "mean": 0.0, "std": 0.3 } } } }"#,
    );
    let (cut, whole) = (dir.join("cut"), dir.join("whole"));
    let (code, _, stderr) = status(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        cut.to_str().unwrap(),
        "--fail-fast",
        "--quiet",
        "--no-plot",
    ]));
    assert_eq!(code, 1, "{stderr}");
    assert!(cut.join(".journal").exists() && !cut.join("study.json").exists());
    run_ok(&study, &whole, &[]);
    std::fs::copy(whole.join("runs.parquet"), cut.join("runs.parquet")).unwrap();
    let out = stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        cut.to_str().unwrap(),
        "--resume",
        "--quiet",
        "--no-plot",
    ]);
    assert_ok(&out);
    assert!(cut.join("study.json").exists() && !cut.join(".journal").exists());
    assert!(
        without_wall_time(&cut, "runs.parquet").equals_missing(&without_wall_time(&whole, "runs.parquet"))
    );
}

/// Sends `signal` (TERM, INT) to a process.
fn signal(pid: u32, signal: &str) {
    let status = Command::new("kill").args(["-s", signal, &pid.to_string()]).status().unwrap();
    assert!(status.success(), "kill -s {signal} {pid}");
}

/// Issue 13: Ctrl-C or a Slurm time limit flushes the journal, says how many samples
/// are safe and the command that continues, and exits 130 or 143; that command ends
/// with the tables of an uninterrupted run.
#[test]
fn sigterm_and_sigint_journal_what_ran_and_print_the_command_that_resumes() {
    let dir = scratch("signals");
    let study = study_file(&dir, "long.json", LONG);
    let whole = dir.join("whole");
    assert_ok(&stickslip(&["run", study.to_str().unwrap(), "--out", whole.to_str().unwrap(), "--quiet"]));
    for (name, status) in [("TERM", 143), ("INT", 130)] {
        let out = dir.join(name);
        let mut child =
            command(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "2"])
                .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.05")
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap();
        wait_for_parts(&mut child, &out, 1);
        signal(child.id(), name);
        let ended = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&ended.stderr).into_owned();
        assert_eq!(ended.status.code(), Some(status), "SIG{name}: {stderr}");
        assert!(stderr.contains(&format!("stopped by SIG{name}: ")), "{stderr}");
        assert!(!out.join("runs.parquet").exists(), "the run finished before the signal");
        let program = format!("{} run ", env!("CARGO_BIN_EXE_stickslip"));
        let resume = stderr.lines().find(|l| l.trim_start().starts_with(&program)).expect("a resume command");
        let args: Vec<&str> = resume.split_whitespace().skip(1).collect();
        assert_eq!(args.last(), Some(&"--resume"), "{resume}");
        assert_ok(&stickslip(&args));
        assert_same_tables(&out, &whole, &format!("SIG{name}, after the resume"));
    }
}

/// Issue 13: memory does not grow with the sample count. A Monte Carlo study of 2^40
/// samples, stopped after a few seconds, has held a few tens of MB.
#[test]
fn a_study_of_2_to_the_40_samples_runs_in_flat_memory() {
    let dir = scratch("huge");
    let study = study_file(
        &dir,
        "huge.json",
        r#"{"name": "huge", "simulation": {"duration_s": 1, "skip_s": 0.5, "elements": 2},
            "random": {"samples": 1099511627776, "seed": 1,
              "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}}}"#,
    );
    let out = dir.join("out");
    let mut child = command(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
        "--quiet",
    ])
    .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.5")
    .spawn()
    .unwrap();
    wait_for_parts(&mut child, &out, 1);
    std::thread::sleep(Duration::from_secs(3));
    let peak_kb = peak_kb(child.id());
    signal(child.id(), "TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert!(peak_kb < 150_000, "the run held {peak_kb} kB at its peak");
}

/// Issue 13: a full disk is noticed at the first failed write (here a file-size limit,
/// which fails the same way): the pool stops there instead of computing every sample
/// and throwing it away, the error is printed once, and --resume completes the run.
#[test]
fn a_failed_write_stops_the_run_at_once_and_the_journal_resumes() {
    let dir = scratch("full");
    let study = study_file(&dir, "long.json", LONG);
    let out = dir.join("out");
    let limited = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 8; exec {} run {} --out {} --threads 2",
            env!("CARGO_BIN_EXE_stickslip"),
            study.display(),
            out.display()
        ))
        .env("CI", "true")
        .output()
        .unwrap();
    let (code, _, stderr) = status(&limited);
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(stderr.lines().filter(|l| l.starts_with("error: ")).count(), 1, "{stderr}");
    assert!(stderr.contains("File too large"), "{stderr}");
    let ran: u64 = stderr
        .split("stopped after ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {stderr}"));
    // Samples run in batches of the lane width (a batch's outcomes are sent when all of
    // it is done), so a few batches per thread may finish before the writer's hang-up is
    // seen; before the stop, all 800 were computed.
    let in_flight = 5 * 2 * stickslip_dynamics::lane_width() as u64;
    assert!(ran <= in_flight, "{ran} of 800 samples were computed after the write failed");
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
    ]));
    let whole = dir.join("whole");
    assert_ok(&stickslip(&["run", study.to_str().unwrap(), "--out", whole.to_str().unwrap(), "--quiet"]));
    assert!(
        without_wall_time(&out, "runs.parquet").equals_missing(&without_wall_time(&whole, "runs.parquet"))
    );
}

/// Issue 13: `--force` removes nothing until the new tables are ready to replace the
/// old: killed part way, the old results are all there, byte for byte; finished, it
/// leaves nothing of the old run that the new one did not write.
#[test]
fn force_keeps_the_old_results_until_the_new_tables_replace_them() {
    let dir = scratch("force");
    let study = study_file(&dir, "long.json", LONG);
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let files = ["runs.parquet", "summary.parquet", "study.json", "timeseries/sample-799.parquet"];
    let before: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();

    let mut child =
        command(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force", "--quiet"])
            .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.05")
            .spawn()
            .unwrap();
    wait_for_parts(&mut child, &out, 1);
    child.kill().unwrap();
    child.wait().unwrap();
    for (f, bytes) in files.iter().zip(&before) {
        assert_eq!(
            &std::fs::read(out.join(f)).unwrap(),
            bytes,
            "{f} changed before the new tables were ready"
        );
    }

    // Another study into the same directory, keeping one series instead of two.
    let other = study_file(&dir, "other.json", &LONG.replace("\"samples\": [0, 799]", "\"samples\": [0]"));
    let (code, _, stderr) =
        status(&stickslip(&["run", other.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    assert_eq!(code, 2, "{stderr}");
    assert_ok(&stickslip(&[
        "run",
        other.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
        "--quiet",
    ]));
    assert!(out.join("timeseries/sample-0.parquet").exists());
    assert!(!out.join("timeseries/sample-799.parquet").exists(), "a series of the old run is left");
    assert!(!out.join(".journal").exists());
}

/// Issue 13: a damaged journal part is reported by name and set aside, its samples run
/// again, and the good parts are kept; parts whose identity is gone are refused (kept)
/// until --force, never silently discarded.
#[test]
fn damaged_journal_parts_are_named_and_recomputed_and_parts_without_identity_are_kept() {
    let dir = scratch("damaged");
    let study = study_file(&dir, "long.json", LONG);
    let whole = dir.join("whole");
    run_ok(&study, &whole, &[]);

    let out = dir.join("truncated");
    killed_with_parts(&study, &out);
    let first = parts(&out)[0].clone();
    let bytes = std::fs::read(&first).unwrap();
    std::fs::write(&first, &bytes[..bytes.len() / 2]).unwrap();
    let name = first.file_name().unwrap().to_string_lossy().into_owned();
    let resumed =
        stickslip(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume", "--no-plot"]);
    assert_ok(&resumed);
    let stderr = status(&resumed).2;
    // A truncated part no longer matches the checksum its name records.
    assert!(
        stderr.contains(&format!("warning: journal part {name} does not match its checksum")),
        "{stderr}"
    );
    assert!(stderr.contains(&format!("set aside as {name}.damaged")), "{stderr}");
    assert!(
        without_wall_time(&out, "runs.parquet").equals_missing(&without_wall_time(&whole, "runs.parquet"))
    );

    let out = dir.join("anonymous");
    killed_with_parts(&study, &out);
    std::fs::remove_file(out.join(".journal/identity.json")).unwrap();
    let kept = parts(&out);
    for args in [vec!["--resume"], vec![]] {
        let mut all = vec!["run", study.to_str().unwrap(), "--out", out.to_str().unwrap()];
        all.extend(args);
        let (code, _, stderr) = status(&stickslip(&all));
        assert_eq!(code, 2, "{stderr}");
        assert!(
            stderr.contains("holds journal parts without their identity.json") && stderr.contains("--force"),
            "{stderr}"
        );
        assert_eq!(parts(&out), kept, "journal parts were discarded");
    }
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
        "--quiet",
        "--no-plot",
    ]));
}

/// Issue 13: a kill while the journal is removed, after the final tables are committed,
/// leaves a finished study (the journal goes in one rename), never one that --resume
/// fails on forever.
#[test]
fn a_kill_while_the_journal_is_removed_leaves_a_finished_study() {
    let dir = scratch("removing");
    let study = study_file(&dir, "long.json", LONG);
    let out = dir.join("out");
    killed_with_parts(&study, &out);
    // What a kill between the journal's rename and its emptying leaves: the tables
    // committed, the journal renamed and partly emptied.
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resume",
        "--quiet",
        "--no-plot",
    ]));
    let removed = out.join(".journal.removed");
    std::fs::create_dir_all(&removed).unwrap();
    std::fs::write(removed.join("part-000007.parquet"), b"half").unwrap();
    for args in [vec![], vec!["--resume"]] {
        let mut all = vec!["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-plot"];
        all.extend(args);
        let out = stickslip(&all);
        assert_ok(&out);
    }
    assert_ok(&stickslip(&["inspect", out.to_str().unwrap()]));
    assert!(!removed.exists(), "the leftover of the journal's removal is left");
}

/// Issue 13: a merge killed between its final renames (the tables part written, no
/// study.json yet) is completed by running the merge again.
#[test]
fn a_merge_killed_between_its_final_renames_is_completed_by_merging_again() {
    let dir = scratch("merge-cut");
    let shards = run_shards(&dir, 2);
    let args: Vec<&str> =
        std::iter::once("merge").chain(shards.iter().map(|p| p.to_str().unwrap())).collect();
    assert_ok(&stickslip(&args));
    let whole = without_wall_time(&dir, "runs.parquet");
    // What the kill leaves: the journal's identity, runs.parquet, no study.json.
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    std::fs::create_dir_all(dir.join(".journal")).unwrap();
    std::fs::write(dir.join(".journal/identity.json"), study["identity"].to_string()).unwrap();
    std::fs::remove_file(dir.join("study.json")).unwrap();
    std::fs::remove_file(dir.join("summary.parquet")).unwrap();
    assert_ok(&stickslip(&args));
    assert!(
        dir.join("study.json").exists()
            && dir.join("summary.parquet").exists()
            && !dir.join(".journal").exists()
    );
    assert!(without_wall_time(&dir, "runs.parquet").equals_missing(&whole));
}

/// Issue 13: the engine is part of the identity: a journal begun by another build is
/// not resumed, and shards of different builds are not merged; both versions are named.
#[test]
fn a_journal_or_shards_of_another_build_are_refused_naming_both() {
    let dir = scratch("builds");
    let study = study_file(&dir, "long.json", LONG);
    let out = dir.join("out");
    killed_with_parts(&study, &out);
    let path = out.join(".journal/identity.json");
    let mut identity: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let ours = identity["engine"].as_str().expect("the journal names its engine").to_string();
    identity["engine"] = serde_json::json!("0.0.1 (another build)");
    std::fs::write(&path, identity.to_string()).unwrap();
    let (code, _, stderr) =
        status(&stickslip(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("0.0.1 (another build)") && stderr.contains(&ours), "{stderr}");

    let sharded = dir.join("sharded");
    let shards = run_shards(&sharded, 2);
    let path = shards[1].join("study.json");
    let mut study_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    study_json["identity"]["engine"] = serde_json::json!("0.0.1 (another build)");
    std::fs::write(&path, study_json.to_string()).unwrap();
    let (code, _, stderr) =
        status(&stickslip(&["merge", shards[0].to_str().unwrap(), shards[1].to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("0.0.1 (another build)") && stderr.contains(&ours), "{stderr}");
}

/// Issue 13: `submit.sh` on a real (single-node) Slurm cluster: the job array runs
/// the shards, the dependent job merges them, and the tables are a one-shot run's.
#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm/local-cluster.sh starts one (.ci/run does, and runs this)"]
fn submit_runs_the_shards_and_the_merge_on_a_real_slurm_cluster() {
    let dir = scratch("real-slurm");
    let out = dir.join("out");
    let study = root().join("studies/ci-smoke.json");
    let submitted = Command::new("bash")
        .arg(root().join("scripts/slurm/submit.sh"))
        .arg(&study)
        .arg("3")
        .arg(&out)
        .args(["--", "--cpus-per-task=1", "--time=00:10:00"])
        .current_dir(&dir)
        .env("STICKSLIP", env!("CARGO_BIN_EXE_stickslip"))
        .output()
        .unwrap();
    assert_ok(&submitted);
    let said = String::from_utf8_lossy(&submitted.stdout).into_owned();
    let jobs: Vec<String> = said
        .split("job ")
        .skip(1)
        .filter_map(|rest| rest.split(|c: char| !c.is_ascii_digit()).next().map(str::to_string))
        .collect();
    assert_eq!(jobs.len(), 2, "{said}");
    let started = Instant::now();
    loop {
        let queue = Command::new("squeue").args(["-h", "-j", &jobs.join(",")]).output().unwrap();
        let waiting = !String::from_utf8_lossy(&queue.stdout).trim().is_empty();
        if !waiting && out.join("study.json").exists() {
            break;
        }
        if started.elapsed() > Duration::from_secs(300) || (!waiting && !out.join("study.json").exists()) {
            let logs: Vec<String> = std::fs::read_dir(&dir)
                .unwrap()
                .flatten()
                .filter(|e| e.file_name().to_string_lossy().ends_with(".out"))
                .map(|e| {
                    format!(
                        "{}:\n{}",
                        e.path().display(),
                        std::fs::read_to_string(e.path()).unwrap_or_default()
                    )
                })
                .collect();
            panic!("the jobs {jobs:?} did not merge the study; their logs:\n{}", logs.join("\n"));
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let whole = dir.join("whole");
    assert_ok(&stickslip(&["run", study.to_str().unwrap(), "--out", whole.to_str().unwrap(), "--quiet"]));
    assert_same_tables(&out, &whole, "");
}

/// LONG with more replicates, so that a run is still going when it is interfered with.
fn longer() -> String {
    LONG.replace(r#""samples": 16"#, r#""samples": 60"#).replace("[0, 799]", "[0]")
}

/// Removes `dir` while a run still writes into it (a file may appear as it empties).
fn remove_while_written(dir: &Path) {
    for _ in 0..100 {
        match std::fs::remove_dir_all(dir) {
            Ok(()) => return,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return,
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
    panic!("{} could not be removed", dir.display());
}

/// Each sample of `dir`'s runs.parquet once, all of them, and the summary counts the
/// replicates of every grid point.
fn each_sample_once(dir: &Path, samples: u64, replicates: f64) {
    let runs = read(&dir.join("runs.parquet"));
    let got: Vec<u64> = floats(&runs, "sample").iter().map(|&s| s as u64).collect();
    assert_eq!(got, (0..samples).collect::<Vec<_>>(), "{} rows for {samples} samples", got.len());
    let counts = floats(&read(&dir.join("summary.parquet")), "samples");
    assert!(counts.iter().all(|&n| n == replicates), "samples per grid point: {counts:?}");
}

/// Issue 28, defect 1: a journal part copied under another part's name gave 997 rows
/// for 800 samples on --resume; now each sample is kept once, and the tables are an
/// uninterrupted run's.
#[test]
fn a_journal_part_copied_under_another_name_adds_no_row() {
    let dir = scratch("copied-part");
    let study = study_file(&dir, "long.json", LONG);
    let out = dir.join("out");
    killed_with_parts(&study, &out);
    let part = parts(&out)[0].clone();
    std::fs::copy(&part, out.join(".journal/part-000900.parquet")).unwrap();
    run_ok(&study, &out, &["--resume"]);
    each_sample_once(&out, 800, 16.0);
    let whole = dir.join("whole");
    run_ok(&study, &whole, &[]);
    assert_same_tables(&out, &whole, "");
}

/// Issue 28, defect 1: the directory removed under a running study and a second run
/// started in its place; the first kept journaling into the new directory and
/// runs.parquet ended with duplicate rows. The first now sees that its lock is not the
/// one at the path and stops; the second's tables hold each sample once.
#[test]
fn a_run_whose_directory_is_replaced_under_it_stops() {
    let dir = scratch("replaced");
    let study = study_file(&dir, "longer.json", &longer());
    let out = dir.join("out");
    let mut first =
        command(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1"])
            .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.02")
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
    wait_for_parts(&mut first, &out, 1);
    remove_while_written(&out);
    run_ok(&study, &out, &["--threads", "1"]);
    let ended = first.wait_with_output().unwrap();
    let (code, _, stderr) = status(&ended);
    assert_ne!(code, 0, "the first run went on: {stderr}");
    assert!(stderr.contains("was removed, or its lock file deleted, while this run held it"), "{stderr}");
    each_sample_once(&out, 3000, 60.0);
}

/// Issue 28, defect 1: the lock file deleted during a run, then --resume in parallel
/// (2088 rows for 2000 samples): the first run stops at its next write, the resumed
/// one finishes, each sample once.
#[test]
fn a_run_whose_lock_is_deleted_stops_and_a_parallel_resume_finishes_alone() {
    let dir = scratch("unlocked");
    let study = study_file(&dir, "longer.json", &longer());
    let out = dir.join("out");
    let mut first =
        command(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "1"])
            .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.02")
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
    wait_for_parts(&mut first, &out, 1);
    std::fs::remove_file(out.join(".stickslip.lock")).unwrap();
    run_ok(&study, &out, &["--resume", "--threads", "1"]);
    let ended = first.wait_with_output().unwrap();
    let (code, _, stderr) = status(&ended);
    assert_ne!(code, 0, "the first run went on: {stderr}");
    assert!(stderr.contains("its lock file deleted"), "{stderr}");
    each_sample_once(&out, 3000, 60.0);
}

/// Issue 28, defect 4: the identity sorted `random.parameters`, but the journal and the
/// design follow the file's order: a killed run resumed with two parameters swapped
/// failed for good ("unable to vstack"). The order is part of the identity now: the
/// resume is refused as another study, saying the order differs, and --force starts over.
#[test]
fn parameters_in_another_order_are_another_study_and_nothing_wedges() {
    let dir = scratch("order");
    let two = |first: &str, second: &str| {
        LONG.replace(
            r#""parameters": { "bit.friction": { "dist": "uniform", "min": 0.4, "max": 0.6 } }"#,
            &format!(r#""parameters": {{ {first}, {second} }}"#),
        )
    };
    let friction = r#""bit.friction": { "dist": "uniform", "min": 0.4, "max": 0.6 }"#;
    let torque = r#""bit.static_torque_nm": { "dist": "uniform", "min": 5000, "max": 6000 }"#;
    let study = study_file(&dir, "a.json", &two(friction, torque));
    let swapped = study_file(&dir, "b.json", &two(torque, friction));
    let out = dir.join("out");
    killed_with_parts(&study, &out);
    let resume = |s: &Path| {
        status(&stickslip(&[
            "run",
            s.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--resume",
            "--quiet",
        ]))
    };
    let (code, _, stderr) = resume(&swapped);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("in another order"), "{stderr}");
    // Still resumable in its own order, and --force starts the other over.
    let (code, _, stderr) = resume(&study);
    assert_eq!(code, 0, "{stderr}");
    run_ok(&swapped, &out, &["--force"]);
    each_sample_once(&out, 800, 16.0);
}

/// Copies the directory `from` to `to`, files and subdirectories.
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let target = to.join(e.file_name());
        if e.path().is_dir() {
            copy_tree(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

/// Issue 28, defect 2: a single bit flipped in a journal part left more than half of the
/// flipped parts readable with altered values. Every part is checked against the
/// checksum the journal recorded for it: a flip anywhere in it is named, set aside and
/// recomputed, and the tables are an uninterrupted run's.
#[test]
fn a_bit_flipped_in_a_journal_part_is_caught_and_recomputed() {
    let dir = scratch("flipped");
    let study = study_file(&dir, "long.json", LONG);
    let whole = dir.join("whole");
    run_ok(&study, &whole, &[]);
    let base = dir.join("base");
    killed_with_parts(&study, &base);
    let size = std::fs::metadata(&parts(&base)[0]).unwrap().len() as usize;
    // Flips at eight places through the part: header, pages, statistics, footer.
    for k in 0..8 {
        let out = dir.join(format!("flip-{k}"));
        copy_tree(&base, &out);
        let part = parts(&out)[0].clone();
        let mut bytes = std::fs::read(&part).unwrap();
        let at = (size - 1) * k / 7;
        bytes[at] ^= 1 << (k % 8);
        std::fs::write(&part, &bytes).unwrap();
        let name = part.file_name().unwrap().to_string_lossy().into_owned();
        let resumed = stickslip(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--resume",
            "--no-plot",
            "--quiet",
        ]);
        let (code, _, stderr) = status(&resumed);
        assert_eq!(code, 0, "flip at byte {at}: {stderr}");
        assert!(stderr.contains(&format!("journal part {name}")), "flip at byte {at} not named: {stderr}");
        assert_same_tables(&out, &whole, &format!("flip at byte {at} of {size}"));
    }
}

/// Issue 28, defect 3: `--force` with a changed study, killed after its first samples'
/// time series were written, had put the new series in place beside the old tables
/// (study.json said 20 s, timeseries/sample-0 ended at 16 s). The new series wait in the
/// journal until the commit: killed part way, every old file is there, and `--resume`
/// of the new study finishes with its own series.
#[test]
fn force_with_a_changed_study_keeps_every_old_series_until_the_commit() {
    let dir = scratch("force-series");
    let study = study_file(&dir, "long.json", LONG);
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let files = ["runs.parquet", "summary.parquet", "study.json", "timeseries/sample-0.parquet"];
    let before: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();
    let changed =
        study_file(&dir, "changed.json", &LONG.replace(r#""duration_s": 20"#, r#""duration_s": 16"#));
    let mut child =
        command(&["run", changed.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force", "--quiet"])
            .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.02")
            .spawn()
            .unwrap();
    wait_for_parts(&mut child, &out, 1);
    child.kill().unwrap();
    child.wait().unwrap();
    for (f, bytes) in files.iter().zip(&before) {
        assert!(&std::fs::read(out.join(f)).unwrap() == bytes, "{f} changed before the commit");
    }
    // The old results are intact, and readable: inspect does not refuse them for the
    // journal beside them (it did).
    let (code, stdout, stderr) = status(&stickslip(&["inspect", out.to_str().unwrap()]));
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("runs.parquet: 800 rows"), "{stdout}");
    run_ok(&changed, &out, &["--resume"]);
    let fresh = dir.join("fresh");
    run_ok(&changed, &fresh, &[]);
    for s in ["timeseries/sample-0.parquet", "timeseries/sample-799.parquet"] {
        assert!(read(&out.join(s)).equals_missing(&read(&fresh.join(s))), "{s}");
    }
    assert!(!out.join(".journal").exists() && !out.join(".journal.removed").exists());
}

/// Issue 28, defect 7: the SIGTERM path read the whole journal to count what was safe
/// (36 MB to 1.74 GB resident on a 1.7M-row journal). It counts from the parts' footers
/// now: a study stopped after some 10^5 samples peaks where it ran (the old path took
/// 125 MB at 95,000 rows, against some 30 MB running).
#[test]
fn a_signal_counts_the_journal_in_flat_memory() {
    let dir = scratch("signal-memory");
    let study = study_file(
        &dir,
        "huge.json",
        r#"{"name": "huge", "simulation": {"duration_s": 1, "skip_s": 0.5, "elements": 2},
            "random": {"samples": 1099511627776, "seed": 1,
              "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}}}"#,
    );
    let out = dir.join("out");
    // Reaped by wait4 below, which std's Child cannot see.
    #[allow(clippy::zombie_processes)]
    let child = command(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "2"])
        .env("STICKSLIP_JOURNAL_INTERVAL_S", "0.05")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // A child spawned as std spawns (vfork, then exec) starts its ru_maxrss at this
    // process's peak, which other tests' tables raise (70 MB and more after a
    // calibration's): wait4's figure is the child's own only above it.
    let parent_kb = peak_kb(std::process::id()) as i64;
    wait_for_rows(&out, 80_000);
    // The peak so far: what the signal's path adds is measured against it (a loaded
    // machine makes the writer lag and the running peak vary).
    std::thread::sleep(Duration::from_millis(300));
    let before_kb = peak_kb(child.id()) as i64;
    signal(child.id(), "TERM");
    // The child's own high-water mark, read until it exits (a zombie has none).
    let mut polled_kb = before_kb;
    while let Some(kb) = try_peak_kb(child.id()) {
        polled_kb = polled_kb.max(kb as i64);
        std::thread::sleep(Duration::from_micros(200));
    }
    // wait4 for the child's own peak resident memory (std's wait does not give it).
    let mut status = 0;
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32);
    assert!(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 143, "status {status}");
    let rows: u64 = parts(&out).iter().map(|p| read(p).height() as u64).sum();
    assert!(rows >= 80_000, "{rows} rows");
    // The old path added about 1 kB a journaled row (44 MB at 44,000 rows).
    let peak = if usage.ru_maxrss > parent_kb { usage.ru_maxrss } else { polled_kb };
    let added = peak - before_kb;
    assert!(
        added < 25_000,
        "the signal added {added} kB to a peak of {before_kb} kB with {rows} rows journaled \
         (wait4: {} kB, polled: {polled_kb} kB, this process's peak: {parent_kb} kB)",
        usage.ru_maxrss
    );
}

/// The peak resident memory of process `pid` so far, kB (VmHWM).
fn peak_kb(pid: u32) -> u64 {
    try_peak_kb(pid).expect("VmHWM in /proc/PID/status")
}

/// VmHWM of a live process, kB; none once it has exited.
fn try_peak_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Waits until the journal in `out` holds at least `rows` rows.
fn wait_for_rows(out: &Path, rows: u64) {
    use polars::prelude::SerReader;
    let started = Instant::now();
    loop {
        let have: u64 = parts(out)
            .iter()
            .filter_map(|p| std::fs::File::open(p).ok())
            .map(|f| polars::prelude::ParquetReader::new(f).num_rows().unwrap_or(0) as u64)
            .sum();
        if have >= rows {
            return;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "{have} rows after two minutes");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Issue 28, messages: the command printed after a signal resumes exactly this run,
/// quoted for the shell (a path with spaces pasted back had failed, and `--threads`,
/// `--no-plot` and `--journal-interval-s` were dropped); `inspect` of a directory whose
/// run is alive says it is running, with its pid, not "finish it with --resume".
#[test]
fn the_resume_command_is_exact_and_a_running_directory_says_so() {
    let dir = scratch("quoted").join("sp ace");
    std::fs::create_dir_all(&dir).unwrap();
    let study = study_file(&dir, "my study.json", &longer());
    let out = dir.join("out dir");
    let mut child = command(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "1",
        "--no-plot",
        "--journal-interval-s",
        "0.05",
    ])
    .stderr(std::process::Stdio::piped())
    .spawn()
    .unwrap();
    wait_for_parts(&mut child, &out, 1);
    let (code, _, stderr) = status(&stickslip(&["inspect", out.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(&format!("is being written by a running run of stickslip (pid {})", child.id())),
        "{stderr}"
    );
    signal(child.id(), "TERM");
    let ended = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&ended.stderr).into_owned();
    assert_eq!(ended.status.code(), Some(143), "{stderr}");
    // Issue 26: the line began `stickslip run`, which is not the program where it is not
    // on the PATH; it begins with the program as invoked.
    let program = format!("{} run ", env!("CARGO_BIN_EXE_stickslip"));
    let line = stderr.lines().find(|l| l.trim_start().starts_with(&program)).expect(&stderr);
    for flag in ["--threads 1", "--no-plot", "--journal-interval-s 0.05", "'", "--resume"] {
        assert!(line.contains(flag), "`{flag}` missing from: {line}");
    }
    // Pasted into a shell as it is, it finishes the run.
    let resumed = Command::new("sh").arg("-c").arg(line.trim_start()).current_dir(root()).output().unwrap();
    assert_ok(&resumed);
    each_sample_once(&out, 3000, 60.0);
}

/// Issue 28: a finished study on a read-only mount was refused with exit 2 "cannot
/// write" instead of being found complete. (Root writes anywhere, so the lock file is
/// made unwritable here by being a directory.)
#[test]
fn a_finished_study_that_cannot_be_written_is_complete() {
    let dir = scratch("read-only");
    let out = dir.join("out");
    run_ok(Path::new("studies/ci-smoke.json"), &out, &[]);
    let lock = out.join(".stickslip.lock");
    let _ = std::fs::remove_file(&lock);
    std::fs::create_dir(&lock).unwrap();
    let (code, _, stderr) =
        status(&stickslip(&["run", "studies/ci-smoke.json", "--out", out.to_str().unwrap(), "--no-plot"]));
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("is complete"), "{stderr}");
    // Anything that must write there is still refused.
    let (code, _, stderr) = status(&stickslip(&[
        "run",
        "studies/ci-smoke.json",
        "--out",
        out.to_str().unwrap(),
        "--force",
        "--no-plot",
    ]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("cannot write"), "{stderr}");
}
