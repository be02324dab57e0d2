//! Cost of the step loop: nanoseconds per element-step (both fields together), Table 1 at
//! 75 rpm with axial vibration on. Criterion reports the throughput in element-steps
//! per second; ns per element-step = 1e9 / that figure.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use stickslip_dynamics::{Model, Options, Simulation, simulate};

fn step_cost(c: &mut Criterion) {
    let mut group = c.benchmark_group("element_step");
    let model = Model::default();
    for elements in [10u32, 20, 50, 200, 1000] {
        let sim = Simulation { duration_s: 5.0, dt_s: 1e-3, skip_s: 1.0, elements };
        group.throughput(Throughput::Elements(elements as u64 * sim.steps()));
        group.sample_size(if elements >= 200 { 10 } else { 20 });
        group.bench_with_input(BenchmarkId::from_parameter(elements), &sim, |b, sim| {
            b.iter(|| simulate(black_box(&model), black_box(sim), Options::default()).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, step_cost);
criterion_main!(benches);
