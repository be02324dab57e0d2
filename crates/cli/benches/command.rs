//! The whole command, as a user runs it: `stickslip run STUDY --threads N --no-plot
//! --force --quiet` as a process, on 1 and 2 threads (the expansion, the pool, the
//! journal and the final tables; figures aside). The study is the throughput bench's:
//! 64 samples, Table 1 at 20 elements, 60 s at dt = 1e-3. Criterion reports samples
//! per second; the ratio is the speed-up of the command on two cores.

use std::process::Command;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

/// The 64-sample study both throughput benches run (the library's path and the binary).
const STUDY: &str = include_str!("../../study/benches/study-64.json");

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
            b.iter(|| {
                let status = Command::new(env!("CARGO_BIN_EXE_stickslip"))
                    .args(["run", study.to_str().unwrap(), "--out", out.to_str().unwrap()])
                    .args(["--threads", &threads.to_string(), "--no-plot", "--force", "--quiet"])
                    .status()
                    .unwrap();
                assert!(status.success());
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, command);
criterion_main!(benches);
