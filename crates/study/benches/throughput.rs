//! Study throughput: a 64-sample study (Table 1, 20 elements, 60 s at dt = 1e-3, table
//! speed and friction varied) run on 1 and 2 threads. Criterion reports samples per
//! second; the ratio of the two is the parallel speed-up. A second group times the
//! study machinery alone: expansion, Parquet writing and the polars summary.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use stickslip_study::{Plan, Study, run_samples, write_tables};

const STUDY: &str = r#"{
  "name": "throughput",
  "simulation": { "duration_s": 60, "dt_s": 0.001, "skip_s": 20, "elements": 20 },
  "grid": { "table.speed_rpm": [40, 60, 80, 100, 120, 140, 160, 180] },
  "random": { "samples": 8, "seed": 1, "method": "latin_hypercube",
    "parameters": { "bit.friction": { "dist": "uniform", "min": 0.4, "max": 0.6 } } }
}"#;

fn throughput(c: &mut Criterion) {
    let plan = Plan::new(Study::from_json(STUDY).unwrap()).unwrap();
    let indices: Vec<u64> = (0..plan.samples()).collect();
    let mut group = c.benchmark_group("study_64_samples");
    group.throughput(Throughput::Elements(plan.samples()));
    group.sample_size(10);
    for threads in [1usize, 2] {
        group.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, &threads| {
            b.iter(|| run_samples(black_box(&plan), &indices, threads, &|| {}).unwrap())
        });
    }
    group.finish();

    let outcomes = run_samples(&plan, &indices, 0, &|| {}).unwrap();
    let dir = std::env::temp_dir().join(format!("stickslip-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut group = c.benchmark_group("study_machinery_64_samples");
    group.bench_function("expand", |b| {
        b.iter(|| Plan::new(Study::from_json(black_box(STUDY)).unwrap()).unwrap())
    });
    group.bench_function("write_tables", |b| {
        b.iter(|| write_tables(&plan, black_box(&outcomes), &dir).unwrap())
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, throughput);
criterion_main!(benches);
