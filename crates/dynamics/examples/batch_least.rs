//! The least time of a batch of samples in lanes, for comparing two engines on a busy
//! host (BENCHMARKS.md): eight samples of Table 1 (40 to 110 rpm, as criterion's
//! `lanes/W/N`), 5 s at dt = 1e-3, through `simulate_batch` in lanes of width W, timed
//! REPEATS times in this process. Prints the least, the first quartile and the median
//! in ms, and the least per sample and element-step in ns. Run two builds of it one
//! after the other, a few repeats each, many times over, and compare their least times:
//! a run of a fixed workload is its own time plus whatever the host took.
//!
//! cargo run --release -p stickslip-dynamics --example batch_least -- ELEMENTS WIDTH REPEATS

use std::time::Instant;
use stickslip_dynamics::{Model, Options, Simulation, simulate_batch};

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("a whole number")).collect();
    let [elements, width, repeats] = args[..] else {
        panic!("usage: batch_least ELEMENTS WIDTH REPEATS");
    };
    let models: Vec<Model> = (0..8)
        .map(|i| {
            let mut m = Model::default();
            m.table.speed_rpm = 40.0 + 10.0 * i as f64;
            m
        })
        .collect();
    let sim = Simulation::fixed(5.0, 1e-3, 1.0, elements as u32);
    let mut ms: Vec<f64> = (0..repeats.max(1))
        .map(|_| {
            let start = Instant::now();
            let runs = simulate_batch(&models, &sim, Options::default(), width);
            assert!(runs.iter().all(Result::is_ok), "every sample runs");
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let per = 1e6 * ms[0] / (models.len() * elements) as f64 / sim.steps() as f64;
    println!(
        "{elements} elements, width {width}: least {:.2} ms, first quartile {:.2}, median {:.2}; {per:.3} ns per sample and element-step",
        ms[0],
        ms[ms.len() / 4],
        ms[ms.len() / 2]
    );
}
