//! Study throughput through the path the `run` command takes (claim the directory, run
//! on the pool, journal, write the final tables; figures aside): a 64-sample study
//! (Table 1, 20 elements, 60 s at dt = 1e-3, table speed and friction varied) on 1 and
//! 2 threads. Criterion reports samples per second; the ratio of the two is the
//! parallel speed-up. A second group times the expansion of the study file.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use stickslip_study::{Mode, Plan, Ran, RunConfig, Silent, Study, run};

/// The 64-sample study both throughput benches run (the library's path and the binary).
const STUDY: &str = include_str!("study-64.json");

fn throughput(c: &mut Criterion) {
    let plan = Plan::new(Study::from_json(STUDY).unwrap()).unwrap();
    let dir = std::env::temp_dir().join(format!("stickslip-bench-{}", std::process::id()));
    let mut group = c.benchmark_group("study_64_samples");
    group.throughput(Throughput::Elements(plan.samples()));
    group.sample_size(10);
    for threads in [1usize, 2] {
        let config = RunConfig { out: Some(dir.clone()), threads, mode: Mode::Force, ..RunConfig::default() };
        group.bench_with_input(BenchmarkId::new("threads", threads), &config, |b, config| {
            b.iter(|| match run(black_box(&plan), config, &Silent).unwrap() {
                Ran::Finished(report) => assert_eq!(report.ran, 64),
                Ran::AlreadyComplete(_) => unreachable!("--force recomputes"),
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);

    let mut group = c.benchmark_group("study_machinery_64_samples");
    group.bench_function("expand", |b| {
        b.iter(|| Plan::new(Study::from_json(black_box(STUDY)).unwrap()).unwrap())
    });
    group.finish();
}

criterion_group!(benches, throughput);
criterion_main!(benches);
