//! The journal survives: damaged, flipped, copied and half-removed parts, and memory
//! that stays flat whatever the sample count.

use std::path::Path;
use std::time::{Duration, Instant};

use super::survive::{assert_same_runs, assert_same_tables, each_sample_once, long_study, signal};
use super::util::*;

/// Issue 13: a damaged journal part is reported by name and set aside, its samples run
/// again, and the good parts are kept; parts whose identity is gone are refused (kept)
/// until --force, never silently discarded.
#[test]
fn damaged_journal_parts_are_named_and_recomputed_and_parts_without_identity_are_kept() {
    let (dir, study) = long_study("damaged");
    let whole = dir.join("whole");
    run_ok(&study, &whole, &[]);

    let out = dir.join("truncated");
    killed_with_parts(&study, &out);
    let first = parts(&out)[0].clone();
    let bytes = std::fs::read(&first).unwrap();
    std::fs::write(&first, &bytes[..bytes.len() / 2]).unwrap();
    let name = first.file_name().unwrap().to_string_lossy().into_owned();
    let resumed = run_into(&study, &out, &["--resume", "--no-plot"]);
    assert_ok(&resumed);
    let stderr = status(&resumed).2;
    // A truncated part no longer matches the checksum its name records.
    assert!(
        stderr.contains(&format!("warning: journal part {name} does not match its checksum")),
        "{stderr}"
    );
    assert!(stderr.contains(&format!("set aside as {name}.damaged")), "{stderr}");
    assert_same_runs(&out, &whole);

    let out = dir.join("anonymous");
    killed_with_parts(&study, &out);
    std::fs::remove_file(out.join(".journal/identity.json")).unwrap();
    let kept = parts(&out);
    for args in [&["--resume"][..], &[]] {
        let stderr = exits_with(&run_into(&study, &out, args), 2);
        assert!(
            stderr.contains("holds journal parts without their identity.json") && stderr.contains("--force"),
            "{stderr}"
        );
        assert_eq!(parts(&out), kept, "journal parts were discarded");
    }
    run_ok(&study, &out, &["--force"]);
}

/// Issue 13: a kill while the journal is removed, after the final tables are committed,
/// leaves a finished study (the journal goes in one rename), never one that --resume
/// fails on forever.
#[test]
fn a_kill_while_the_journal_is_removed_leaves_a_finished_study() {
    let (dir, study) = long_study("removing");
    let out = dir.join("out");
    killed_with_parts(&study, &out);
    // What a kill between the journal's rename and its emptying leaves: the tables
    // committed, the journal renamed and partly emptied.
    run_ok(&study, &out, &["--resume"]);
    let removed = out.join(".journal.removed");
    std::fs::create_dir_all(&removed).unwrap();
    std::fs::write(removed.join("part-000007.parquet"), b"half").unwrap();
    for args in [&["--no-plot"][..], &["--no-plot", "--resume"]] {
        assert_ok(&run_into(&study, &out, args));
    }
    assert_ok(&stickslip(&["inspect", out.to_str().unwrap()]));
    assert!(!removed.exists(), "the leftover of the journal's removal is left");
}

/// Issue 28, defect 1: a journal part copied under another part's name gave 997 rows
/// for 800 samples on --resume; now each sample is kept once, and the tables are an
/// uninterrupted run's.
#[test]
fn a_journal_part_copied_under_another_name_adds_no_row() {
    let (dir, study) = long_study("copied-part");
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
    let (dir, study) = long_study("flipped");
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
        let resumed = run_into(&study, &out, &["--resume", "--no-plot", "--quiet"]);
        let (code, _, stderr) = status(&resumed);
        assert_eq!(code, 0, "flip at byte {at}: {stderr}");
        assert!(stderr.contains(&format!("journal part {name}")), "flip at byte {at} not named: {stderr}");
        assert_same_tables(&out, &whole, &format!("flip at byte {at} of {size}"));
    }
}

/// A study of 2^40 Monte Carlo samples of a short run, written into a fresh scratch
/// directory `name`.
fn huge_study(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = scratch(name);
    let study = study_file(
        &dir,
        "huge.json",
        r#"{"name": "huge", "simulation": {"duration_s": 1, "skip_s": 0.5, "elements": 2},
            "random": {"samples": 1099511627776, "seed": 1,
              "parameters": {"bit.friction": {"dist": "uniform", "min": 0.4, "max": 0.6}}}}"#,
    );
    (dir, study)
}

/// Issue 13: memory does not grow with the sample count. A Monte Carlo study of 2^40
/// samples, stopped after a few seconds, has held a few tens of MB.
#[test]
fn a_study_of_2_to_the_40_samples_runs_in_flat_memory() {
    let (dir, study) = huge_study("huge");
    let out = dir.join("out");
    let mut child = journaling(&study, &out, &["--threads", "2", "--quiet"], "0.5").spawn().unwrap();
    wait_for_parts(&mut child, &out, 1);
    std::thread::sleep(Duration::from_secs(3));
    let peak_kb = peak_kb(child.id());
    signal(child.id(), "TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert!(peak_kb < 150_000, "the run held {peak_kb} kB at its peak");
}

/// Issue 28, defect 7: the SIGTERM path read the whole journal to count what was safe
/// (36 MB to 1.74 GB resident on a 1.7M-row journal). It counts from the parts' footers
/// now: a study stopped after some 10^5 samples peaks where it ran (the old path took
/// 125 MB at 95,000 rows, against some 30 MB running).
#[test]
fn a_signal_counts_the_journal_in_flat_memory() {
    let (dir, study) = huge_study("signal-memory");
    let out = dir.join("out");
    // Reaped by wait4 below, which std's Child cannot see.
    #[allow(clippy::zombie_processes)]
    let child = journaling(&study, &out, &["--threads", "2"], "0.05")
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
