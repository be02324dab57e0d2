//! Studies that survive: kill -9 and --resume, --force, a busy or replaced directory,
//! signals, failures as rows. Shards and merge are in `shards`, damaged journals and
//! memory in `journal`; the helpers here are theirs too.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::util::*;

/// A study of 800 samples (50 grid points x 16 replicates) that runs a few seconds,
/// keeping two series.
pub const LONG: &str = r#"{
  "name": "long",
  "simulation": { "duration_s": 20, "skip_s": 8, "elements": 10 },
  "grid": { "table.speed_rpm": { "from": 30, "to": 150, "steps": 25 }, "wob.amplitude_n": [0, 15000] },
  "random": { "samples": 16, "seed": 4, "method": "monte_carlo",
    "parameters": { "bit.friction": { "dist": "uniform", "min": 0.4, "max": 0.6 } } },
  "output": { "timeseries": { "samples": [0, 799], "every": 50 } }
}"#;

/// The committed smoke study (18 samples), from the repository root.
pub const SMOKE: &str = "studies/ci-smoke.json";

/// [`SMOKE`] as a path.
pub fn smoke() -> &'static Path {
    Path::new(SMOKE)
}

/// A fresh scratch directory `name` with [`LONG`] written into it as long.json.
pub fn long_study(name: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let study = study_file(&dir, "long.json", LONG);
    (dir, study)
}

/// LONG with more replicates, so that a run is still going when it is interfered with.
pub fn longer() -> String {
    LONG.replace(r#""samples": 16"#, r#""samples": 60"#).replace("[0, 799]", "[0]")
}

/// The smoke study with `from` replaced by `to`, written into `dir` as `name`.
pub fn smoke_changed(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join(SMOKE)).unwrap();
    study_file(dir, name, &text.replace(from, to))
}

pub fn without_wall_time(dir: &Path, table: &str) -> polars::prelude::DataFrame {
    let df = read(&dir.join(table));
    if table == "runs.parquet" { df.drop("wall_time_s").unwrap() } else { df }
}

/// Asserts that runs.parquet (but `wall_time_s`) and summary.parquet of `a` and `b` are
/// equal; `what` says which case failed.
pub fn assert_same_tables(a: &Path, b: &Path, what: &str) {
    for table in ["runs.parquet", "summary.parquet"] {
        assert!(
            without_wall_time(a, table).equals_missing(&without_wall_time(b, table)),
            "{what}: {table} differs"
        );
    }
}

/// Asserts that runs.parquet of `a` and `b` are equal but for `wall_time_s`.
pub fn assert_same_runs(a: &Path, b: &Path) {
    assert!(without_wall_time(a, "runs.parquet").equals_missing(&without_wall_time(b, "runs.parquet")));
}

/// Each sample of `dir`'s runs.parquet once, all of them, and the summary counts the
/// replicates of every grid point.
pub fn each_sample_once(dir: &Path, samples: u64, replicates: f64) {
    let runs = read(&dir.join("runs.parquet"));
    let got: Vec<u64> = floats(&runs, "sample").iter().map(|&s| s as u64).collect();
    assert_eq!(got, (0..samples).collect::<Vec<_>>(), "{} rows for {samples} samples", got.len());
    let counts = floats(&read(&dir.join("summary.parquet")), "samples");
    assert!(counts.iter().all(|&n| n == replicates), "samples per grid point: {counts:?}");
}

/// Sends `signal` (TERM, INT) to a process.
pub fn signal(pid: u32, signal: &str) {
    let status = Command::new("kill").args(["-s", signal, &pid.to_string()]).status().unwrap();
    assert!(status.success(), "kill -s {signal} {pid}");
}

/// The line of a stopped run's standard error that resumes it: it begins with the
/// program as invoked.
fn resume_line(stderr: &str) -> &str {
    let program = format!("{} run ", env!("CARGO_BIN_EXE_stickslip"));
    stderr.lines().find(|l| l.trim_start().starts_with(&program)).expect(stderr)
}

#[test]
fn a_run_killed_part_way_resumes_to_the_tables_of_an_uninterrupted_run() {
    let (dir, study) = long_study("kill");
    let killed = dir.join("killed");
    // Kill -9 as soon as the journal holds a part.
    let child = journaling(&study, &killed, &["--threads", "2", "--quiet"], "0.05").spawn().unwrap();
    kill_at_parts(child, &killed, 1);
    assert!(!killed.join("runs.parquet").exists(), "the run finished before it was killed");

    // Without --resume the interrupted run is not overwritten.
    let stderr = exits_with(&run_into(&study, &killed, &["--quiet"]), 2);
    assert!(stderr.contains("holds an interrupted run of this study: --resume"), "{stderr}");

    let out = run_into(&study, &killed, &["--resume", "--threads", "2"]);
    assert_ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let done: u64 = stderr
        .split("resuming: ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no resume line in: {stderr}"));
    assert!(done > 0 && done < 800, "{done} samples were journaled before the kill");
    assert!(!killed.join(".journal").exists(), "the journal is removed once the tables are written");

    let whole = dir.join("whole");
    assert_ok(&run_into(&study, &whole, &["--quiet"]));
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
    assert_ok(&run_into(smoke(), &out, &["--quiet"]));
    let changed = smoke_changed(&dir, "changed.json", "\"duration_s\": 20", "\"duration_s\": 16");
    let stderr = exits_with(&run_into(&changed, &out, &["--resume"]), 2);
    assert!(stderr.contains("simulation.duration_s: 20.0 there, 16.0 in this study"), "{stderr}");
    assert!(stderr.contains("--force"), "{stderr}");
    // --force starts over; --resume of the finished study has nothing to do.
    assert_ok(&run_into(&changed, &out, &["--force", "--quiet"]));
    assert!(
        !out.join("timeseries/sample-17.parquet").exists()
            || read(&out.join("timeseries/sample-17.parquet")).height() == 1601
    );
    let again = run_into(&changed, &out, &["--resume"]);
    assert_ok(&again);
    assert!(status(&again).2.contains("done: 0 samples"), "{}", status(&again).2);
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
    let stderr = exits_with(&run_into(&study, &out_dir, &[]), 0);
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
    let stderr = exits_with(&run_into(&study, &dir.join("fast"), &["--fail-fast", "--threads", "1"]), 1);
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
    let stderr = exits_with(&run_into(&study, &dir.join("out"), &[]), 1);
    assert!(
        stderr
            .contains("all 2 samples failed; the first (sample 0): the axial bit equation did not converge"),
        "{stderr}"
    );
}

/// A directory whose files stickslip did not write is never cleared: here the output
/// directory holds the study file itself, named study.json, and other files of the user.
/// A run of `study` into `out`, with and without --force, is refused with `message`
/// (exit status 2).
fn refused_with_and_without_force(study: &Path, out: &Path, message: &str) {
    for force in [&["--quiet"][..], &["--quiet", "--force"]] {
        let stderr = exits_with(&run_into(study, out, force), 2);
        assert!(stderr.contains(message), "{stderr}");
    }
}

#[test]
fn files_stickslip_did_not_write_are_never_removed() {
    let dir = scratch("foreign");
    let text = std::fs::read_to_string(root().join(SMOKE)).unwrap();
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
    run_ok(smoke(), &out, &[]);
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
    run_ok(smoke(), &out, &["--force"]);
    assert_ne!(std::fs::metadata(&runs).unwrap().modified().unwrap(), modified, "--force recomputes");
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
    let mut first = run_command(&study, &out, &["--threads", "1", "--quiet", "--no-plot"]).spawn().unwrap();
    let lock = out.join(".stickslip.lock");
    let started = std::time::Instant::now();
    while std::fs::read_to_string(&lock).map_or(true, |t| t.trim().is_empty()) {
        assert!(started.elapsed().as_secs() < 30, "the first run never took the lock");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let second = run_into(&study, &out, &["--resume", "--quiet"]);
    let still_running = first.try_wait().unwrap().is_none();
    let stderr = exits_with(&second, 2);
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
    exits_with(&run_into(&study, &cut, &["--fail-fast", "--quiet", "--no-plot"]), 1);
    assert!(cut.join(".journal").exists() && !cut.join("study.json").exists());
    run_ok(&study, &whole, &[]);
    std::fs::copy(whole.join("runs.parquet"), cut.join("runs.parquet")).unwrap();
    run_ok(&study, &cut, &["--resume"]);
    assert!(cut.join("study.json").exists() && !cut.join(".journal").exists());
    assert_same_runs(&cut, &whole);
}

/// Issue 13: Ctrl-C or a Slurm time limit flushes the journal, says how many samples
/// are safe and the command that continues, and exits 130 or 143; that command ends
/// with the tables of an uninterrupted run.
#[test]
fn sigterm_and_sigint_journal_what_ran_and_print_the_command_that_resumes() {
    let (dir, study) = long_study("signals");
    let whole = dir.join("whole");
    assert_ok(&run_into(&study, &whole, &["--quiet"]));
    for (name, status) in [("TERM", 143), ("INT", 130)] {
        let out = dir.join(name);
        let mut child = journaling(&study, &out, &["--threads", "2"], "0.05")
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
        let resume = resume_line(&stderr);
        let args: Vec<&str> = resume.split_whitespace().skip(1).collect();
        assert_eq!(args.last(), Some(&"--resume"), "{resume}");
        assert_ok(&stickslip(&args));
        assert_same_tables(&out, &whole, &format!("SIG{name}, after the resume"));
    }
}

/// Issue 13: a full disk is noticed at the first failed write (here a file-size limit,
/// which fails the same way): the pool stops there instead of computing every sample
/// and throwing it away, the error is printed once, and --resume completes the run.
#[test]
fn a_failed_write_stops_the_run_at_once_and_the_journal_resumes() {
    let (dir, study) = long_study("full");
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
    let stderr = exits_with(&limited, 1);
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
    assert_ok(&run_into(&study, &out, &["--resume", "--quiet"]));
    let whole = dir.join("whole");
    assert_ok(&run_into(&study, &whole, &["--quiet"]));
    assert_same_runs(&out, &whole);
}

/// Issue 13: `--force` removes nothing until the new tables are ready to replace the
/// old: killed part way, the old results are all there, byte for byte; finished, it
/// leaves nothing of the old run that the new one did not write.
#[test]
fn force_keeps_the_old_results_until_the_new_tables_replace_them() {
    let (dir, study) = long_study("force");
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let files = ["runs.parquet", "summary.parquet", "study.json", "timeseries/sample-799.parquet"];
    let before: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();

    kill_at_parts(journaling(&study, &out, &["--force", "--quiet"], "0.05").spawn().unwrap(), &out, 1);
    for (f, bytes) in files.iter().zip(&before) {
        assert_eq!(
            &std::fs::read(out.join(f)).unwrap(),
            bytes,
            "{f} changed before the new tables were ready"
        );
    }

    // Another study into the same directory, keeping one series instead of two.
    let other = study_file(&dir, "other.json", &LONG.replace("\"samples\": [0, 799]", "\"samples\": [0]"));
    exits_with(&run_into(&other, &out, &["--quiet"]), 2);
    assert_ok(&run_into(&other, &out, &["--force", "--quiet"]));
    assert!(out.join("timeseries/sample-0.parquet").exists());
    assert!(!out.join("timeseries/sample-799.parquet").exists(), "a series of the old run is left");
    assert!(!out.join(".journal").exists());
}

/// Issue 28, defect 3: `--force` with a changed study, killed after its first samples'
/// time series were written, had put the new series in place beside the old tables
/// (study.json said 20 s, timeseries/sample-0 ended at 16 s). The new series wait in the
/// journal until the commit: killed part way, every old file is there, and `--resume`
/// of the new study finishes with its own series.
#[test]
fn force_with_a_changed_study_keeps_every_old_series_until_the_commit() {
    let (dir, study) = long_study("force-series");
    let out = dir.join("out");
    run_ok(&study, &out, &[]);
    let files = ["runs.parquet", "summary.parquet", "study.json", "timeseries/sample-0.parquet"];
    let before: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(out.join(f)).unwrap()).collect();
    let changed =
        study_file(&dir, "changed.json", &LONG.replace(r#""duration_s": 20"#, r#""duration_s": 16"#));
    kill_at_parts(journaling(&changed, &out, &["--force", "--quiet"], "0.02").spawn().unwrap(), &out, 1);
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

/// Removes `dir` while a run still writes into it (a file may appear as it empties).
fn remove_while_written(dir: &Path) {
    for _ in 0..100 {
        match std::fs::remove_dir_all(dir) {
            Ok(()) => return,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return,
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(5)),
        }
    }
    panic!("{} could not be removed", dir.display());
}

/// A run of [`longer`] in a fresh scratch directory `name`, on one thread, journaling
/// every 0.02 s, stopped by `interfere` (given the output directory) once it has
/// journaled; asserts that it stopped with `message` and that the run `interfere`
/// leaves holds each sample once.
fn interfered_with(name: &str, interfere: impl FnOnce(&Path, &Path), message: &str) {
    let dir = scratch(name);
    let study = study_file(&dir, "longer.json", &longer());
    let out = dir.join("out");
    let mut first = journaling(&study, &out, &["--threads", "1"], "0.02")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_parts(&mut first, &out, 1);
    interfere(&study, &out);
    let ended = first.wait_with_output().unwrap();
    let (code, _, stderr) = status(&ended);
    assert_ne!(code, 0, "the first run went on: {stderr}");
    assert!(stderr.contains(message), "{stderr}");
    each_sample_once(&out, 3000, 60.0);
}

/// Issue 28, defect 1: the directory removed under a running study and a second run
/// started in its place; the first kept journaling into the new directory and
/// runs.parquet ended with duplicate rows. The first now sees that its lock is not the
/// one at the path and stops; the second's tables hold each sample once.
#[test]
fn a_run_whose_directory_is_replaced_under_it_stops() {
    let replace = |study: &Path, out: &Path| {
        remove_while_written(out);
        run_ok(study, out, &["--threads", "1"]);
    };
    interfered_with("replaced", replace, "was removed, or its lock file deleted, while this run held it");
}

/// Issue 28, defect 1: the lock file deleted during a run, then --resume in parallel
/// (2088 rows for 2000 samples): the first run stops at its next write, the resumed
/// one finishes, each sample once.
#[test]
fn a_run_whose_lock_is_deleted_stops_and_a_parallel_resume_finishes_alone() {
    let unlock = |study: &Path, out: &Path| {
        std::fs::remove_file(out.join(".stickslip.lock")).unwrap();
        run_ok(study, out, &["--resume", "--threads", "1"]);
    };
    interfered_with("unlocked", unlock, "its lock file deleted");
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
    let resume = |s: &Path| run_into(s, &out, &["--resume", "--quiet"]);
    let stderr = exits_with(&resume(&swapped), 2);
    assert!(stderr.contains("in another order"), "{stderr}");
    // Still resumable in its own order, and --force starts the other over.
    exits_with(&resume(&study), 0);
    run_ok(&swapped, &out, &["--force"]);
    each_sample_once(&out, 800, 16.0);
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
    let extra = ["--threads", "1", "--no-plot", "--journal-interval-s", "0.05"];
    let mut child = run_command(&study, &out, &extra).stderr(std::process::Stdio::piped()).spawn().unwrap();
    wait_for_parts(&mut child, &out, 1);
    let stderr = exits_with(&stickslip(&["inspect", out.to_str().unwrap()]), 2);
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
    let line = resume_line(&stderr);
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
    run_ok(smoke(), &out, &[]);
    let lock = out.join(".stickslip.lock");
    let _ = std::fs::remove_file(&lock);
    std::fs::create_dir(&lock).unwrap();
    let stderr = exits_with(&run_into(smoke(), &out, &["--no-plot"]), 0);
    assert!(stderr.contains("is complete"), "{stderr}");
    // Anything that must write there is still refused.
    let stderr = exits_with(&run_into(smoke(), &out, &["--force", "--no-plot"]), 2);
    assert!(stderr.contains("cannot write"), "{stderr}");
}
