//! Samples in lanes (docs/model.md section 5.7): every lane gives exactly the bits of the
//! scalar run of the same model, whatever its neighbours do.

use stickslip_dynamics::{
    BitLaw, Model, Options, Run, SimError, Simulation, Steady, lane_width, simulate, simulate_batch,
};

fn same(a: &Result<Run, SimError>, b: &Result<Run, SimError>) -> bool {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    match (a, b) {
        (Ok(a), Ok(b)) => {
            // Metrics compared field by field through their JSON, to the bit (NaN-free).
            let (ja, jb) =
                (serde_json::to_string(&a.metrics).unwrap(), serde_json::to_string(&b.metrics).unwrap());
            let series = match (&a.timeseries, &b.timeseries) {
                (Some(x), Some(y)) => {
                    bits(&x.bit_speed_rpm) == bits(&y.bit_speed_rpm)
                        && bits(&x.surface_torque_nm) == bits(&y.surface_torque_nm)
                        && bits(&x.wob_n) == bits(&y.wob_n)
                        && bits(&x.drive_torque_nm) == bits(&y.drive_torque_nm)
                        && x.stuck == y.stuck
                }
                (None, None) => true,
                _ => false,
            };
            ja == jb && a.metrics == b.metrics && series
        }
        (Err(a), Err(b)) => a == b,
        _ => false,
    }
}

/// A study's worth of models: stick-slip and steady rotation, bounce, the Stribeck law,
/// a run that fails part way (an overflowing table speed), invalid input, another
/// factor (more elements), the axial field off, and the RGD law (which runs alone).
fn models() -> Vec<Model> {
    let mut out = Vec::new();
    for (rpm, amplitude) in [(40.0, 15000.0), (120.0, 0.0), (75.0, 45000.0), (60.0, 30000.0)] {
        let mut m = Model::default();
        m.table.speed_rpm = rpm;
        m.wob.amplitude_n = amplitude;
        m.bit.friction = 0.4 + rpm / 1000.0;
        out.push(m);
    }
    let mut stribeck = Model::default();
    stribeck.bit.law = BitLaw::Stribeck;
    out.push(stribeck);
    let mut overflow = Model::default();
    overflow.table.speed_rpm = 1e307;
    out.push(overflow);
    let mut invalid = Model::default();
    invalid.bit.radius_m = -1.0;
    out.push(invalid);
    let mut stiffer = Model::default();
    stiffer.sections[0].shear_modulus_pa = 81e9;
    out.push(stiffer);
    for rpm in [30.0, 90.0, 150.0] {
        let mut off = Model::default();
        off.axial.enabled = false;
        off.table.speed_rpm = rpm;
        out.push(off);
    }
    let mut quasi = Model::default();
    quasi.axial.enabled = false;
    quasi.axial.quasi_static_wob = true;
    quasi.wob.amplitude_n = 40000.0;
    out.push(quasi);
    let mut rgd = Model::default();
    rgd.bit.law = BitLaw::Rgd;
    out.push(rgd);
    out
}

#[test]
fn every_lane_gives_the_bits_of_its_scalar_run() {
    let sim = Simulation::fixed(6.0, 1e-3, 2.0, 12);
    let models = models();
    for options in [Options::default(), Options { timeseries_every: Some(7) }] {
        let scalar: Vec<_> = models.iter().map(|m| simulate(m, &sim, options)).collect();
        // The mix has what it should: stick-slip, rotation, bounce, failures.
        let metrics: Vec<_> = scalar.iter().filter_map(|r| r.as_ref().ok()).map(|r| &r.metrics).collect();
        assert!(metrics.iter().any(|m| m.regime == stickslip_dynamics::Regime::StickSlip));
        assert!(metrics.iter().any(|m| m.regime == stickslip_dynamics::Regime::Rotating));
        assert!(metrics.iter().any(|m| m.bounce_fraction > 0.0));
        assert_eq!(scalar.iter().filter(|r| r.is_err()).count(), 2);
        for width in [2, 3, 4, 6, 8, lane_width()] {
            let lanes = simulate_batch(&models, &sim, options, width);
            for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
                assert!(same(a, b), "width {width}, model {i}: lanes and scalar differ");
            }
        }
    }
}

/// With one, two or three elements the nodes the fields keep (node 0, node 1, the bit)
/// coincide or touch: the lanes still give each run's bits.
#[test]
fn few_elements_keep_the_bits_of_the_scalar_run() {
    let models: Vec<Model> =
        models().into_iter().take(5).chain(models().into_iter().skip(9).take(2)).collect();
    for elements in [1, 2, 3] {
        let sim = Simulation::fixed(3.0, 1e-3, 1.0, elements);
        let scalar: Vec<_> = models.iter().map(|m| simulate(m, &sim, Options::default())).collect();
        assert!(scalar.iter().filter(|r| r.is_ok()).count() >= 5, "{elements} elements: the runs failed");
        for width in [2, 4, lane_width()] {
            let lanes = simulate_batch(&models, &sim, Options::default(), width);
            for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
                assert!(same(a, b), "{elements} elements, width {width}, model {i}: lanes and scalar differ");
            }
        }
    }
}

/// Under the steady-state search each lane ends its run when its own blocks agree (or
/// at the cap), so lanes of one batch finish at different steps: each still gives its
/// scalar run's bits, and the search ends runs at different times.
#[test]
fn lanes_that_settle_at_different_times_keep_the_bits_of_the_scalar_run() {
    let mut sim = Simulation::fixed(1.0, 1e-3, 0.0, 12);
    (sim.duration_s, sim.skip_s) = (None, None);
    sim.steady = Steady { window_s: 1.5, tolerance: 0.02, max_duration_s: 12.0 };
    let models = models();
    let scalar: Vec<_> = models.iter().map(|m| simulate(m, &sim, Options::default())).collect();
    let ends: Vec<f64> =
        scalar.iter().filter_map(|r| r.as_ref().ok()).map(|r| r.metrics.window_end_s).collect();
    assert!(ends.iter().any(|&t| t < 11.9), "no run settled before the cap: {ends:?}");
    assert!(ends.windows(2).any(|w| w[0] != w[1]), "every run ended at the same step: {ends:?}");
    for width in [2, 4, lane_width()] {
        let lanes = simulate_batch(&models, &sim, Options::default(), width);
        for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
            assert!(same(a, b), "width {width}, model {i}: lanes and scalar differ");
        }
    }
}

/// PI drives in lanes: samples whose drives share their inertia and gains share a factor
/// (the torque limit and the table speed are each lane's own), and every lane gives the
/// bits of its scalar run, the saturated steps (the drive at its torque limit, the step
/// redone with the motor held) included; drives of other gains step in lanes of their own.
#[test]
fn pi_drives_in_lanes_keep_the_bits_of_the_scalar_run() {
    use stickslip_dynamics::{DriveMode, Tuning};
    let pi = |rpm: f64, amplitude: f64, limit: f64, tuning: Tuning| {
        let mut m = Model::default();
        m.top_drive.mode = DriveMode::Pi;
        m.top_drive.tuning = tuning;
        m.top_drive.torque_limit_nm = limit;
        m.table.speed_rpm = rpm;
        m.wob.amplitude_n = amplitude;
        m
    };
    let mut models = vec![
        pi(40.0, 15000.0, 1e9, Tuning::Stiff),
        pi(120.0, 0.0, 1e9, Tuning::Stiff),
        pi(60.0, 30000.0, 7000.0, Tuning::Stiff),
        pi(75.0, 0.0, 6000.0, Tuning::Stiff),
        pi(50.0, 0.0, 1e9, Tuning::SoftTorque),
        pi(90.0, 20000.0, 8000.0, Tuning::SoftTorque),
        pi(1e307, 0.0, 1e9, Tuning::SoftTorque),
    ];
    let mut off = pi(70.0, 0.0, 1e9, Tuning::Stiff);
    off.axial.enabled = false;
    models.push(off.clone());
    off.table.speed_rpm = 110.0;
    models.push(off);
    let sim = Simulation::fixed(6.0, 1e-3, 2.0, 12);
    for options in [Options::default(), Options { timeseries_every: Some(5) }] {
        let scalar: Vec<_> = models.iter().map(|m| simulate(m, &sim, options)).collect();
        let metrics: Vec<_> = scalar.iter().filter_map(|r| r.as_ref().ok()).map(|r| &r.metrics).collect();
        assert!(metrics.iter().any(|m| m.regime == stickslip_dynamics::Regime::StickSlip));
        assert!(metrics.iter().any(|m| m.torque_saturation_fraction > 0.0), "no drive saturated");
        assert!(metrics.iter().any(|m| m.torque_saturation_fraction == 0.0));
        assert_eq!(scalar.iter().filter(|r| r.is_err()).count(), 1);
        for width in [2, 4, 8, lane_width()] {
            let lanes = simulate_batch(&models, &sim, options, width);
            for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
                assert!(same(a, b), "width {width}, PI model {i}: lanes and scalar differ");
            }
        }
    }
}

/// The RGD law in lanes: samples of one axial top and drive share a factor, and every
/// lane gives the bits of its scalar run: at rest and from steady drilling, the top
/// free under the WOB, held (a drill-off) and fed, the axial field off, a PI drive, a
/// harmonic WOB beside lanes without one.
#[test]
fn rgd_runs_in_lanes_keep_the_bits_of_the_scalar_run() {
    use stickslip_dynamics::{AxialTop, DriveMode, RgdStart};
    let rgd = |rpm: f64, wob: f64| {
        let mut m = Model::default();
        m.bit.law = BitLaw::Rgd;
        m.wob.amplitude_n = 0.0;
        m.table.speed_rpm = rpm;
        m.wob.static_n = wob;
        m
    };
    let mut models = vec![rgd(40.0, 30000.0), rgd(120.0, 50000.0), rgd(70.0, 20000.0)];
    let mut steady = rgd(90.0, 40000.0);
    steady.bit.rgd.start = RgdStart::Steady;
    models.push(steady.clone());
    steady.table.speed_rpm = 60.0;
    models.push(steady);
    for top in [AxialTop::Fixed, AxialTop::Feed] {
        for rpm in [50.0, 100.0] {
            let mut m = rgd(rpm, 40000.0);
            m.axial.top = Some(top);
            m.axial.feed_rate_m_h = 10.0;
            models.push(m);
        }
    }
    for rpm in [45.0, 130.0] {
        let mut off = rgd(rpm, 40000.0);
        off.axial.enabled = false;
        models.push(off);
    }
    for rpm in [55.0, 95.0] {
        let mut pi = rgd(rpm, 40000.0);
        pi.top_drive.mode = DriveMode::Pi;
        pi.top_drive.torque_limit_nm = 9000.0;
        models.push(pi);
    }
    // A harmonic WOB (its sines taken ahead, lane by lane) in a batch with none, and the
    // quasi-static WOB of the axial field off.
    for (rpm, amplitude) in [(65.0, 8000.0), (110.0, 15000.0), (80.0, 0.0)] {
        let mut m = rgd(rpm, 40000.0);
        m.wob.amplitude_n = amplitude;
        models.push(m);
    }
    let mut quasi = rgd(75.0, 40000.0);
    (quasi.wob.amplitude_n, quasi.axial.enabled, quasi.axial.quasi_static_wob) = (10000.0, false, true);
    models.push(quasi);
    models.push(rgd(1e307, 40000.0));
    let sim = Simulation::fixed(5.0, 1e-3, 1.0, 12);
    for options in [Options::default(), Options { timeseries_every: Some(9) }] {
        let scalar: Vec<_> = models.iter().map(|m| simulate(m, &sim, options)).collect();
        let metrics: Vec<_> = scalar.iter().filter_map(|r| r.as_ref().ok()).map(|r| &r.metrics).collect();
        assert!(metrics.iter().any(|m| m.regime == stickslip_dynamics::Regime::StickSlip), "no stick-slip");
        assert!(metrics.iter().any(|m| m.regime == stickslip_dynamics::Regime::Rotating), "no rotation");
        assert!(metrics.iter().any(|m| m.rop_m_per_h > 0.0), "nothing drilled");
        assert_eq!(scalar.iter().filter(|r| r.is_err()).count(), 1, "the overflowing speed fails");
        for width in [2, 4, 8, lane_width()] {
            let lanes = simulate_batch(&models, &sim, options, width);
            for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
                assert!(same(a, b), "width {width}, RGD model {i}: lanes and scalar differ");
            }
        }
    }
}

/// Batches whose every lane steps under the Stribeck law take the law in lanes, its
/// slip equations iterated in lockstep: stick-slip at low speed, rotation at high
/// speed, bounce under a large WOB amplitude and a run that fails part way side by
/// side, and a batch of two with the axial field off, each with its scalar run's bits.
#[test]
fn stribeck_runs_in_lanes_keep_the_bits_of_the_scalar_run() {
    let sim = Simulation::fixed(6.0, 1e-3, 2.0, 12);
    let mut models = Vec::new();
    for (rpm, amplitude, speed) in [
        (30.0, 0.0, 1.0),
        (60.0, 20000.0, 0.3),
        (90.0, 0.0, 3.0),
        (150.0, 45000.0, 1.0),
        (45.0, 60000.0, 0.1),
    ] {
        let mut m = Model::default();
        m.bit.law = BitLaw::Stribeck;
        m.table.speed_rpm = rpm;
        m.wob.amplitude_n = amplitude;
        m.bit.stribeck_speed_rad_s = speed;
        models.push(m);
    }
    // Two with the axial field off, which share a factor of their own.
    for rpm in [30.0, 90.0] {
        let mut off = models[0].clone();
        off.axial.enabled = false;
        off.table.speed_rpm = rpm;
        models.push(off);
    }
    let mut overflow = models[0].clone();
    overflow.table.speed_rpm = 1e307;
    models.insert(2, overflow);
    let scalar: Vec<_> = models.iter().map(|m| simulate(m, &sim, Options::default())).collect();
    let metrics: Vec<_> = scalar.iter().filter_map(|r| r.as_ref().ok()).map(|r| &r.metrics).collect();
    assert!(metrics.iter().any(|m| m.regime == stickslip_dynamics::Regime::StickSlip));
    assert!(metrics.iter().any(|m| m.regime == stickslip_dynamics::Regime::Rotating));
    assert!(metrics.iter().any(|m| m.bounce_fraction > 0.0));
    assert_eq!(scalar.iter().filter(|r| r.is_err()).count(), 1);
    for width in [2, 4, 8, lane_width()] {
        let lanes = simulate_batch(&models, &sim, Options::default(), width);
        for (i, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
            assert!(same(a, b), "width {width}, model {i}: lanes and scalar differ");
        }
    }
}
