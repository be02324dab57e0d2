// Throwaway timing harness (not committed).
use stickslip_dynamics::{Model, Options, Simulation, simulate_batch};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let elements: u32 = args.get(1).map_or(20, |s| s.parse().unwrap());
    let width: usize = args.get(2).map_or(4, |s| s.parse().unwrap());
    let reps: usize = args.get(3).map_or(3, |s| s.parse().unwrap());
    let sim = Simulation::fixed(60.0, 1e-3, 20.0, elements);
    let models: Vec<Model> = (0..64)
        .map(|i| {
            let mut m = Model::default();
            m.table.speed_rpm = 40.0 + 20.0 * (i / 8) as f64;
            m.bit.friction = 0.4 + 0.025 * (i % 8) as f64;
            m
        })
        .collect();
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = std::time::Instant::now();
        let r = simulate_batch(&models, &sim, Options::default(), width);
        assert!(r.iter().all(|r| r.is_ok()));
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "e={elements} w={width}: {:.3} s, {:.1} ns per sample-step",
        best,
        best * 1e9 / (64.0 * 60000.0)
    );
}
