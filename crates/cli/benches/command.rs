//! The whole command, as a user runs it: `stickslip run STUDY --threads N --no-plot
//! --force --quiet` as a process, on 1 and 2 threads (the expansion, the pool, the
//! journal and the final tables; figures aside). The study is the throughput bench's:
//! 64 samples, Table 1 at 20 elements, 60 s at dt = 1e-3. Criterion reports samples
//! per second; the ratio is the speed-up of the command on two cores.

use std::process::Command;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

/// The 64-sample study both throughput benches run (the library's path and the binary).
const STUDY: &str = include_str!("../../study/benches/study-64.json");

/// `stickslip run STUDY --out OUT --threads N --no-plot --force --quiet`, which must succeed.
fn run(study: &std::path::Path, out: &std::path::Path, threads: u32) {
    run_with(Command::new(env!("CARGO_BIN_EXE_stickslip")), study, out, threads)
}

/// [`run`] with the program and environment of `command`.
fn run_with(mut command: Command, study: &std::path::Path, out: &std::path::Path, threads: u32) {
    let status = command
        .args(["run", study.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--threads", &threads.to_string(), "--no-plot", "--force", "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());
}

fn command(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("stickslip-command-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("study.json");
    std::fs::write(&study, STUDY).unwrap();
    let out = dir.join("out");
    let mut group = c.benchmark_group("command_64_samples");
    group.throughput(Throughput::Elements(64));
    group.sample_size(10);
    for threads in [1u32, 2] {
        group.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, &threads| {
            b.iter(|| run(&study, &out, threads))
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// The price of converged answers (issue 23): the main study, `studies/table-speed-map.json`
/// (1200 samples), at its defaults (elements "auto", the steady-state search) against
/// the same study at the paper's 20 lumped elements over a fixed 60 s window from 20 s,
/// on two threads, side by side in one run. BENCHMARKS.md records the ratio.
fn price(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("stickslip-price-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/studies/table-speed-map.json");
    let mut study: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root).unwrap()).unwrap();
    study["output"] = serde_json::json!({});
    let defaults = dir.join("defaults.json");
    std::fs::write(&defaults, study.to_string()).unwrap();
    study["simulation"] =
        serde_json::json!({ "duration_s": 60, "dt_s": 0.001, "skip_s": 20, "elements": 20 });
    let paper = dir.join("paper-20.json");
    std::fs::write(&paper, study.to_string()).unwrap();
    let out = dir.join("out");
    let mut group = c.benchmark_group("main_map_price");
    group.throughput(Throughput::Elements(1200));
    group.sample_size(10);
    for (name, file) in [("lumped_20_fixed_60s", &paper), ("defaults", &defaults)] {
        group.bench_function(name, |b| b.iter(|| run(file, &out, 2)));
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// A calibration (issue 25) as a user runs it, on two threads: the example's log and
/// priors (`studies/calibrate-synthetic.json`) with 100 particles and 4 generations,
/// the whole ABC-SMC loop with its journal and four tables (figures aside). Its runs are
/// a fixed number (the calibration is deterministic), so the time per calibration over
/// that number is the cost of one 60 s run inside it.
fn calibration(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("stickslip-calibration-bench-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("logs")).unwrap();
    let studies = concat!(env!("CARGO_MANIFEST_DIR"), "/studies");
    let text = std::fs::read_to_string(format!("{studies}/calibrate-synthetic.json")).unwrap();
    let mut study: serde_json::Value = serde_json::from_str(&text).unwrap();
    study["output"] = serde_json::json!({});
    study["calibration"]["particles"] = 100.into();
    study["calibration"]["generations"] = 4.into();
    std::fs::copy(format!("{studies}/logs/synthetic-rig-log.csv"), dir.join("logs/synthetic-rig-log.csv"))
        .unwrap();
    let file = dir.join("calibration.json");
    std::fs::write(&file, study.to_string()).unwrap();
    let out = dir.join("out");
    let mut group = c.benchmark_group("calibration_100_particles_4_generations");
    group.sample_size(10);
    group.bench_function("threads_2", |b| b.iter(|| run(&file, &out, 2)));
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 27's whole-process ratios (`lanes/STUDY/...`): each study as a process on one
/// thread with one lane (`STICKSLIP_LANES=1`: every sample alone, the scalar step) and
/// with the lanes the CPU is best at (`default`), side by side in one run; with
/// `STICKSLIP_REFERENCE` set to another build's binary, that binary with one lane too
/// (`reference`: BENCHMARKS.md's reference kernel is the engine before issue 27).
/// The studies: Table 1 at 20 elements, 64 samples over 60 s (`threshold_64_at_20`), 16
/// samples at 200 elements over 30 s, one sample over 120 s, and 64 samples under the
/// RGD law and with a PI drive.
fn lanes(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("stickslip-lanes-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base: serde_json::Value = serde_json::from_str(STUDY).unwrap();
    let variant = |edit: &dyn Fn(&mut serde_json::Value)| {
        let mut study = base.clone();
        edit(&mut study);
        study
    };
    let studies = [
        ("threshold_64_at_20", base.clone()),
        (
            "threshold_16_at_200",
            variant(&|s| {
                s["simulation"] =
                    serde_json::json!({ "duration_s": 30, "dt_s": 0.001, "skip_s": 10, "elements": 200 });
                s["grid"]["table.speed_rpm"] = serde_json::json!([40, 80, 120, 160]);
                s["random"]["samples"] = serde_json::json!(4);
            }),
        ),
        (
            "threshold_1_at_20",
            variant(&|s| {
                s["simulation"]["duration_s"] = serde_json::json!(120);
                s["grid"]["table.speed_rpm"] = serde_json::json!([75]);
                s.as_object_mut().unwrap().remove("random");
            }),
        ),
        (
            "rgd_64_at_20",
            variant(&|s| {
                s["model"] = serde_json::json!({ "bit": { "law": "rgd" }, "wob": { "amplitude_n": 0 } })
            }),
        ),
        ("pi_64_at_20", variant(&|s| s["model"] = serde_json::json!({ "top_drive": { "mode": "pi" } }))),
    ];
    let reference = std::env::var_os("STICKSLIP_REFERENCE");
    for (name, study) in studies {
        let file = dir.join(format!("{name}.json"));
        std::fs::write(&file, study.to_string()).unwrap();
        let out = dir.join(name);
        let mut group = c.benchmark_group(format!("lanes/{name}"));
        group.sample_size(10);
        let ours = |lanes: Option<&str>| {
            let mut command = Command::new(env!("CARGO_BIN_EXE_stickslip"));
            match lanes {
                Some(w) => command.env("STICKSLIP_LANES", w),
                None => command.env_remove("STICKSLIP_LANES"),
            };
            command
        };
        group.bench_function("one_lane", |b| b.iter(|| run_with(ours(Some("1")), &file, &out, 1)));
        group.bench_function("default", |b| b.iter(|| run_with(ours(None), &file, &out, 1)));
        if let Some(program) = &reference {
            group.bench_function("reference", |b| {
                b.iter(|| {
                    let mut command = Command::new(program);
                    command.env("STICKSLIP_LANES", "1");
                    run_with(command, &file, &out, 1)
                })
            });
        }
        group.finish();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, command, price, calibration, lanes);
criterion_main!(benches);
