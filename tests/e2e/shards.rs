//! Shards and merge, by hand and through the Slurm scripts: the merged tables are a
//! one-shot run's, and what does not belong together is refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use super::survive::{
    LONG, SMOKE, assert_same_runs, assert_same_tables, smoke, smoke_changed, without_wall_time,
};
use super::util::*;

/// Runs the smoke study as every shard K/`count` into `out`; returns the shard directories.
fn run_shards(out: &Path, count: u64) -> Vec<PathBuf> {
    (0..count)
        .map(|k| {
            assert_ok(&run_into(smoke(), out, &["--shard", &format!("{k}/{count}"), "--quiet"]));
            out.join(format!("shard-{k}-of-{count}"))
        })
        .collect()
}

/// `stickslip merge DIRS...`.
fn merge<P: AsRef<Path>>(dirs: &[P]) -> Output {
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(|d| d.as_ref().to_str().unwrap()));
    stickslip(&args)
}

/// The smoke study's uninterrupted run, into `dir/whole`.
fn whole_smoke(dir: &Path) -> PathBuf {
    let whole = dir.join("whole");
    assert_ok(&run_into(smoke(), &whole, &["--quiet"]));
    whole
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
    // Missing, duplicated and foreign shards are refused, naming them.
    let stderr = exits_with(&merge(&[&parts[0], &parts[2]]), 2);
    assert!(stderr.contains("missing shard(s) 1 of 3"), "{stderr}");
    let stderr = exits_with(&merge(&[&parts[0], &parts[1], &parts[1]]), 2);
    assert!(stderr.contains("shard 1/3 is given twice"), "{stderr}");
    let other = dir.join("other");
    let changed = smoke_changed(&dir, "other.json", "\"seed\": 11", "\"seed\": 12");
    assert_ok(&run_into(&changed, &other, &["--shard", "2/3", "--quiet"]));
    let foreign = other.join("shard-2-of-3");
    let stderr = exits_with(&merge(&[&parts[0], &parts[1], &foreign]), 2);
    assert!(stderr.contains("parts of different studies") && stderr.contains("random.seed"), "{stderr}");

    assert_ok(&merge(&parts));
    let whole = whole_smoke(&dir);
    for table in
        ["runs.parquet", "summary.parquet", "timeseries/sample-0.parquet", "timeseries/sample-17.parquet"]
    {
        assert!(
            without_wall_time(&sharded, table).equals_missing(&without_wall_time(&whole, table)),
            "{table} differs"
        );
    }
}

/// The Slurm scripts, run as Slurm would run them (one task per shard, then the merge),
/// give the tables of a one-shot run.
#[test]
fn the_slurm_scripts_run_shards_and_merge() {
    let dir = scratch("slurm");
    let out = dir.join("out");
    let script = |name: &str, task: Option<&str>| {
        let mut cmd = Command::new("bash");
        cmd.arg(format!("scripts/slurm/{name}"))
            .current_dir(root())
            .env("STICKSLIP", env!("CARGO_BIN_EXE_stickslip"))
            .env("STUDY", SMOKE)
            .env("SHARDS", "2")
            .env("OUT", &out)
            .env("SLURM_CPUS_PER_TASK", "1");
        if let Some(task) = task {
            cmd.env("SLURM_ARRAY_TASK_ID", task);
        }
        assert_ok(&cmd.output().unwrap());
    };
    for task in ["0", "1"] {
        script("shard.sbatch", Some(task));
    }
    // A requeued task whose shard had finished does not recompute it (issue 13).
    let shard_runs = out.join("shard-0-of-2/runs.parquet");
    let modified = std::fs::metadata(&shard_runs).unwrap().modified().unwrap();
    script("shard.sbatch", Some("0"));
    assert_eq!(
        std::fs::metadata(&shard_runs).unwrap().modified().unwrap(),
        modified,
        "the shard was recomputed"
    );
    script("merge.sbatch", None);
    assert_same_runs(&out, &whole_smoke(&dir));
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
    assert_ok(&run(&[SMOKE, "3", "out/x", "--", "--cpus-per-task=2", "--partition=short"]));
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
    let out = run(&[SMOKE, "2", "--", "--time=01:00:00"]);
    assert_ok(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("results in results/ci-smoke"));
    assert!(std::fs::read_to_string(&log).unwrap().lines().all(|l| l.contains("--time=01:00:00")));
    std::fs::remove_file(&log).unwrap();
    assert_ok(&run(&[SMOKE, "2"]));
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
    assert_ok(&merge(&shards));
    let whole = dir.join("whole");
    run_ok(smoke(), &whole, &[]);
    assert_same_runs(&out, &whole);
}

/// Issue 13: a merge killed between its final renames (the tables part written, no
/// study.json yet) is completed by running the merge again.
#[test]
fn a_merge_killed_between_its_final_renames_is_completed_by_merging_again() {
    let dir = scratch("merge-cut");
    let shards = run_shards(&dir, 2);
    assert_ok(&merge(&shards));
    let whole = without_wall_time(&dir, "runs.parquet");
    // What the kill leaves: the journal's identity, runs.parquet, no study.json.
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    std::fs::create_dir_all(dir.join(".journal")).unwrap();
    std::fs::write(dir.join(".journal/identity.json"), study["identity"].to_string()).unwrap();
    std::fs::remove_file(dir.join("study.json")).unwrap();
    std::fs::remove_file(dir.join("summary.parquet")).unwrap();
    assert_ok(&merge(&shards));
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
    let stderr = exits_with(&run_into(&study, &out, &["--resume"]), 2);
    assert!(stderr.contains("0.0.1 (another build)") && stderr.contains(&ours), "{stderr}");

    let sharded = dir.join("sharded");
    let shards = run_shards(&sharded, 2);
    let path = shards[1].join("study.json");
    let mut study_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    study_json["identity"]["engine"] = serde_json::json!("0.0.1 (another build)");
    std::fs::write(&path, study_json.to_string()).unwrap();
    let stderr = exits_with(&merge(&shards), 2);
    assert!(stderr.contains("0.0.1 (another build)") && stderr.contains(&ours), "{stderr}");
}

/// Issue 13: `submit.sh` on a real (single-node) Slurm cluster: the job array runs
/// the shards, the dependent job merges them, and the tables are a one-shot run's.
#[test]
#[ignore = "needs a Slurm cluster: scripts/slurm/local-cluster.sh starts one (.ci/run does, and runs this)"]
fn submit_runs_the_shards_and_the_merge_on_a_real_slurm_cluster() {
    let dir = scratch("real-slurm");
    let out = dir.join("out");
    let study = root().join(SMOKE);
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
    assert_ok(&run_into(&study, &whole, &["--quiet"]));
    assert_same_tables(&out, &whole, "");
}
