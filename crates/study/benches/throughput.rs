//! Study throughput through the path the `run` command takes (claim the directory, run
//! on the pool, journal, write the final tables; figures aside): a 64-sample study
//! (Table 1, 20 elements, 60 s at dt = 1e-3, table speed and friction varied) on 1 and
//! 2 threads. Criterion reports samples per second; the ratio of the two is the
//! parallel speed-up. A second group times the expansion of the study file.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use stickslip_study::{Mode, Plan, Ran, RunConfig, Silent, Study, run};

const STUDY: &str = r#"{
  "name": "throughput",
  "simulation": { "duration_s": 60, "dt_s": 0.001, "skip_s": 20, "elements": 20 },
  "grid": { "table.speed_rpm": [40, 60, 80, 100, 120, 140, 160, 180] },
  "random": { "samples": 8, "seed": 1, "method": "latin_hypercube",
    "parameters": { "bit.friction": { "dist": "uniform", "min": 0.4, "max": 0.6 } } }
}"#;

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
