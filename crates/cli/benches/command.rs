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
    let status = Command::new(env!("CARGO_BIN_EXE_stickslip"))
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

criterion_group!(benches, command, price, calibration);
criterion_main!(benches);
