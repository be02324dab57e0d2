//! Helpers: run the binary, make scratch directories, read tables back.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

use polars::prelude::*;

/// The repository root (where studies/ lives).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `stickslip ARGS` to be run from the repository root, as CI would (CI=true).
pub fn command(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_stickslip"));
    cmd.args(args).current_dir(root()).env("CI", "true");
    cmd
}

/// Runs `stickslip ARGS` from the repository root.
pub fn stickslip(args: &[&str]) -> Output {
    command(args).output().expect("the binary runs")
}

/// Exit status, stdout and stderr of a run, for assertions and messages.
pub fn status(out: &Output) -> (i32, String, String) {
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A fresh scratch directory under the target directory, unique per call.
pub fn scratch(name: &str) -> PathBuf {
    static COUNT: AtomicUsize = AtomicUsize::new(0);
    let n = COUNT.fetch_add(1, Ordering::SeqCst);
    let dir = root().join("target").join("e2e").join(format!("{name}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes a study file into `dir` and returns its path.
pub fn study_file(dir: &Path, name: &str, json: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, json).unwrap();
    path
}

/// Reads a Parquet table.
pub fn read(path: &Path) -> DataFrame {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ParquetReader::new(file).finish().unwrap()
}

/// A column as f64 values (nulls as NaN).
pub fn floats(df: &DataFrame, name: &str) -> Vec<f64> {
    let c = df.column(name).unwrap_or_else(|_| panic!("no column {name}"));
    let c = c.cast(&DataType::Float64).unwrap();
    c.f64().unwrap().iter().map(|v| v.unwrap_or(f64::NAN)).collect()
}

/// A column as strings (nulls as None).
pub fn strings(df: &DataFrame, name: &str) -> Vec<Option<String>> {
    let c = df.column(name).unwrap_or_else(|_| panic!("no column {name}"));
    c.str().unwrap().iter().map(|v| v.map(str::to_string)).collect()
}

/// Asserts the command succeeded, showing its output if not.
pub fn assert_ok(out: &Output) {
    let (code, stdout, stderr) = status(out);
    assert_eq!(code, 0, "stdout:\n{stdout}\nstderr:\n{stderr}");
}

/// The journal parts in `out`, in order.
pub fn parts(out: &Path) -> Vec<PathBuf> {
    let mut parts: Vec<PathBuf> = std::fs::read_dir(out.join(".journal"))
        .map(|d| {
            d.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "parquet")).collect()
        })
        .unwrap_or_default();
    parts.sort();
    parts
}

/// Waits until the journal in `out` holds `count` parts, while `child` runs.
pub fn wait_for_parts(child: &mut std::process::Child, out: &Path, count: usize) {
    let started = std::time::Instant::now();
    while parts(out).len() < count {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {count} journal part(s) were seen"
        );
        assert!(started.elapsed() < std::time::Duration::from_secs(60));
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// `stickslip run STUDY --out OUT EXTRA...` from the repository root, to run or spawn.
pub fn run_command(study: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut args = vec!["run", study.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    command(&args)
}

/// `stickslip run STUDY --out OUT EXTRA...`, run to its end.
pub fn run_into(study: &Path, out: &Path, extra: &[&str]) -> Output {
    run_command(study, out, extra).output().expect("the binary runs")
}

/// A run of `study` into `out` with `extra`, journaling every `interval_s` seconds, to
/// spawn and interfere with.
pub fn journaling(study: &Path, out: &Path, extra: &[&str], interval_s: &str) -> Command {
    let mut cmd = run_command(study, out, extra);
    cmd.env("STICKSLIP_JOURNAL_INTERVAL_S", interval_s);
    cmd
}

/// The standard error of a command that must have exited with `code`.
pub fn exits_with(out: &Output, code: i32) -> String {
    let (got, _, stderr) = status(out);
    assert_eq!(got, code, "{stderr}");
    stderr
}

/// Kills `child` (kill -9) once the journal in `out` holds `count` parts.
pub fn kill_at_parts(mut child: std::process::Child, out: &Path, count: usize) {
    wait_for_parts(&mut child, out, count);
    child.kill().unwrap();
    child.wait().unwrap();
}

/// Kills a run of `study` into `out` (journaling every 0.02 s) once its journal holds
/// at least two parts.
pub fn killed_with_parts(study: &Path, out: &Path) {
    kill_at_parts(journaling(study, out, &["--quiet"], "0.02").spawn().unwrap(), out, 2);
}

/// `stickslip run STUDY --out OUT --quiet --no-plot EXTRA...`, which must succeed.
pub fn run_ok(study: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec!["--quiet", "--no-plot"];
    args.extend_from_slice(extra);
    assert_ok(&run_into(study, out, &args));
}
