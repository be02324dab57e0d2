//! The cost of a run, measured by criterion.
//!
//! - `element_step/N`: Table 1 at 75 rpm, axial vibration on, both fields, N elements,
//!   5 s at dt = 1e-3. Criterion reports element-steps per second; ns per element-step
//!   = 1000 / (Melem/s).
//! - `element_step_pi/N`: the same with a PI top drive (stiff tuning), which adds node 0
//!   to the torsion and checks the torque limit every step.
//! - `element_step_rgd_pi/N`: the RGD law (its defaults, the top free under the WOB)
//!   with a PI drive: the step issue 16 holds to 1.5 times the threshold law's cost.
//! - `lanes/W/N`: eight samples of Table 1 (40 to 110 rpm, stick-slip and rotation) at
//!   N elements through `simulate_batch` in lanes of width W (1: one by one, the scalar
//!   step). Criterion reports element-steps per second over the eight.
//! - `duration/T`: the same at 20 elements for T = 5, 10, 20 s (cost linear in T).
//! - `setup/N`: a run of one step: assembly, eigenvalues for the damping, both
//!   factorisations and the static state (the per-run set-up).
//! - `solve/N`: one solve of K^ x = b with faer's simplicial solve against the
//!   bidiagonal substitution over the same factor (bit-identical results).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use stickslip_dynamics::{
    BitLaw, DriveMode, LinearSolver, Model, Options, Simulation, SparseCholesky, TopDrive, simulate,
    simulate_batch,
};

fn step_cost(c: &mut Criterion) {
    step_group(c, "element_step", Model::default());
}

fn pi_step_cost(c: &mut Criterion) {
    let model =
        Model { top_drive: TopDrive { mode: DriveMode::Pi, ..TopDrive::default() }, ..Model::default() };
    step_group(c, "element_step_pi", model);
}

fn rgd_pi_step_cost(c: &mut Criterion) {
    let mut model =
        Model { top_drive: TopDrive { mode: DriveMode::Pi, ..TopDrive::default() }, ..Model::default() };
    model.bit.law = BitLaw::Rgd;
    step_group(c, "element_step_rgd_pi", model);
}

fn lane_cost(c: &mut Criterion) {
    let mut group = c.benchmark_group("lanes");
    let models: Vec<Model> = (0..8)
        .map(|i| {
            let mut m = Model::default();
            m.table.speed_rpm = 40.0 + 10.0 * i as f64;
            m
        })
        .collect();
    for elements in [10u32, 20, 50, 200, 1000] {
        let sim = Simulation::fixed(5.0, 1e-3, 1.0, elements);
        group.throughput(Throughput::Elements(8 * elements as u64 * sim.steps()));
        group.sample_size(10);
        for width in [1usize, 2, 4, 8] {
            group.bench_with_input(BenchmarkId::new(width.to_string(), elements), &sim, |b, sim| {
                b.iter(|| simulate_batch(black_box(&models), black_box(sim), Options::default(), width))
            });
        }
    }
    group.finish();
}

fn step_group(c: &mut Criterion, name: &str, model: Model) {
    let mut group = c.benchmark_group(name);
    for elements in [10u32, 20, 50, 200, 1000] {
        let sim = Simulation::fixed(5.0, 1e-3, 1.0, elements);
        group.throughput(Throughput::Elements(elements as u64 * sim.steps()));
        group.sample_size(if elements >= 200 { 10 } else { 20 });
        group.bench_with_input(BenchmarkId::from_parameter(elements), &sim, |b, sim| {
            b.iter(|| simulate(black_box(&model), black_box(sim), Options::default()).unwrap())
        });
    }
    group.finish();
}

fn duration_cost(c: &mut Criterion) {
    let mut group = c.benchmark_group("duration");
    let model = Model::default();
    for duration_s in [5.0, 10.0, 20.0] {
        let sim = Simulation::fixed(duration_s, 1e-3, 1.0, 20);
        group.throughput(Throughput::Elements(20 * sim.steps()));
        group.sample_size(10);
        group.bench_with_input(BenchmarkId::from_parameter(duration_s), &sim, |b, sim| {
            b.iter(|| simulate(black_box(&model), black_box(sim), Options::default()).unwrap())
        });
    }
    group.finish();
}

fn setup_cost(c: &mut Criterion) {
    let mut group = c.benchmark_group("setup");
    let model = Model::default();
    for elements in [20u32, 200] {
        let sim = Simulation::fixed(1e-3, 1e-3, 0.0, elements);
        group.bench_with_input(BenchmarkId::from_parameter(elements), &sim, |b, sim| {
            b.iter(|| simulate(black_box(&model), black_box(sim), Options::default()).unwrap())
        });
    }
    group.finish();
}

fn solve_cost(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve");
    for n in [20usize, 200] {
        let diag: Vec<f64> = (0..n).map(|i| 4.0 + (i as f64).sin()).collect();
        let off = vec![-1.0; n - 1];
        let mut factor = SparseCholesky::factor(&diag, &off).unwrap();
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let mut x = rhs.clone();
        // Each iteration solves from the same right-hand side (repeated in-place solves
        // would drift into subnormal numbers and time those instead).
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(BenchmarkId::new("faer", n), |b| {
            b.iter(|| {
                x.copy_from_slice(&rhs);
                factor.solve_in_place_with_faer(black_box(&mut x))
            })
        });
        group.bench_function(BenchmarkId::new("bidiagonal", n), |b| {
            b.iter(|| {
                x.copy_from_slice(&rhs);
                factor.solve_in_place(black_box(&mut x))
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    step_cost,
    pi_step_cost,
    rgd_pi_step_cost,
    lane_cost,
    duration_cost,
    setup_cost,
    solve_cost
);
criterion_main!(benches);
