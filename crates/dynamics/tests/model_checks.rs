//! The checks of docs/model.md section 7, each with its tolerance in the assertion.

use stickslip_dynamics::{
    AxialTop, BitLaw, Contact, DenseCholesky, DriveMode, Model, Options, Regime, RgdStart, Simulation,
    TopDrive, Tuning, axial_static, discretise, natural_frequencies_rad_s, simulate, simulate_with,
    torsional_impedance, wall_friction,
};

fn relative(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

/// The one-element pendulum of check 1 (docs/model.md): inertia J = rho Jp L / 2,
/// stiffness k = G Jp / L, driven at Omega through its spring, with static threshold Ts
/// and kinetic torque Td < Ts <= 3 Td (so that each slip ends in a stick).
#[derive(Clone, Copy, Debug)]
struct Pendulum {
    j: f64,
    k: f64,
    omega: f64,
    ts: f64,
    td: f64,
}

impl Pendulum {
    /// The pendulum of `model` (one element, axial off, no damping).
    fn of(model: &Model) -> Pendulum {
        let s = &model.sections[0];
        let (jp, l) = (s.polar_moment_m4(), s.length_m);
        Pendulum {
            j: s.density_kg_m3 * jp * l / 2.0,
            k: s.shear_modulus_pa * jp / l,
            omega: model.table.speed_rad_s(),
            ts: model.bit.static_torque_nm,
            td: model.bit.friction * model.bit.radius_m * model.wob.static_n,
        }
    }

    fn wn(&self) -> f64 {
        (self.k / self.j).sqrt()
    }

    /// Duration of one slip: (2 pi - 2 alpha) / wn, alpha = atan(wn dT / (k Omega)).
    fn slip_s(&self) -> f64 {
        let alpha = (self.wn() * (self.ts - self.td) / (self.k * self.omega)).atan();
        (2.0 * std::f64::consts::PI - 2.0 * alpha) / self.wn()
    }

    /// Stick-slip period: 2 dT / (k Omega) + slip.
    fn period_s(&self) -> f64 {
        2.0 * (self.ts - self.td) / (self.k * self.omega) + self.slip_s()
    }

    /// Peak spring torque: Td + sqrt(dT^2 + (k Omega / wn)^2).
    fn peak_torque_nm(&self) -> f64 {
        self.td + ((self.ts - self.td).powi(2) + (self.k * self.omega / self.wn()).powi(2)).sqrt()
    }

    /// First slip, eq (23): Ts / (k Omega).
    fn first_slip_s(&self) -> f64 {
        self.ts / (self.k * self.omega)
    }

    /// The exact bit angle at time `t`, event by event: stuck while the spring torque
    /// k (Omega t - theta) rises to Ts; then a slip in which the excess torque
    /// psi = k (Omega t - theta) - Td is harmonic, psi(tau) = dT cos(wn tau) +
    /// (k Omega / wn) sin(wn tau), until the bit stops with the spring at Td - dT and
    /// sticks again.
    fn bit_angle(&self, t: f64) -> f64 {
        let (k, omega, wn, dt) = (self.k, self.omega, self.wn(), self.ts - self.td);
        let (mut stuck_from, mut theta, mut spring) = (0.0, 0.0, 0.0);
        loop {
            let breakaway = stuck_from + (self.ts - spring) / (k * omega);
            if t <= breakaway {
                return theta;
            }
            let tau = t - breakaway;
            if tau <= self.slip_s() {
                let psi = dt * (wn * tau).cos() + k * omega / wn * (wn * tau).sin();
                return omega * t - (self.td + psi) / k;
            }
            stuck_from = breakaway + self.slip_s();
            spring = self.td - dt;
            theta = omega * stuck_from - spring / k;
        }
    }
}

/// One element, no damping, axial off, at `rpm`.
fn pendulum_model(rpm: f64) -> Model {
    let mut model = Model::default();
    model.table.speed_rpm = rpm;
    model.axial.enabled = false;
    model.damping.torsional_ratio = 0.0;
    model.damping.axial_ratio = 0.0;
    model
}

/// Period, peak surface torque and first slip of the one-element run against the
/// closed form, as relative errors.
fn closed_form_errors(model: &Model) -> (f64, f64, f64) {
    let sim = Simulation::fixed(100.0, 1e-3, 20.0, 1);
    let p = Pendulum::of(model);
    let m = simulate(model, &sim, Options::default()).unwrap().metrics;
    assert_eq!(m.regime, Regime::StickSlip, "{p:?}");
    let got_period = m.stick_slip_period_s.unwrap();
    let got_first = m.first_slip_s.unwrap();
    let errors = (
        relative(got_period, p.period_s()),
        relative(m.peak_surface_torque_nm, p.peak_torque_nm()),
        relative(got_first, p.first_slip_s()),
    );
    eprintln!(
        "{:>6.1} rpm Ts {:>7.1} Td {:>7.1}: period {got_period:.6} vs {:.6} ({:.1e}), peak torque \
         {:.3} vs {:.3} ({:.1e}), first slip {got_first:.6} vs {:.6} ({:.1e})",
        model.table.speed_rpm,
        p.ts,
        p.td,
        p.period_s(),
        errors.0,
        m.peak_surface_torque_nm,
        p.peak_torque_nm(),
        errors.1,
        p.first_slip_s(),
        errors.2
    );
    errors
}

/// Check 1a (docs/model.md section 7): one element, no damping, axial off is a driven pendulum
/// whose stick-slip is exact. Period, peak surface torque and first slip to 1e-4
/// relative at dt = 1e-3 over table speeds 30-120 rpm, with Table 1's bit.
#[test]
fn one_element_stick_slip_matches_the_closed_form() {
    for rpm in [30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0] {
        let (ep, et, ef) = closed_form_errors(&pendulum_model(rpm));
        assert!(ep < 1e-4 && et < 1e-4 && ef < 1e-4, "{rpm} rpm: errors {ep:e} {et:e} {ef:e} > 1e-4");
    }
}

/// Check 1 over the whole range the closed form covers: static torque, friction,
/// static WOB and table speed drawn at random (a fixed seed), keeping Td < Ts <= 3 Td
/// (each slip ends in a stick), all to 1e-4 at dt = 1e-3.
#[test]
fn one_element_closed_form_holds_for_any_bit() {
    // SplitMix64: a fixed, portable stream of uniforms in [0, 1).
    let mut state = 0x5eed_0009_u64;
    let mut uniform = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / 2f64.powi(64)
    };
    let mut cases = 0;
    while cases < 24 {
        let mut model = pendulum_model(30.0 + 90.0 * uniform());
        model.bit.friction = 0.1 + 0.8 * uniform();
        model.wob.static_n = 5e3 + 95e3 * uniform();
        let td = model.bit.friction * model.bit.radius_m * model.wob.static_n;
        // Ts between 1.05 Td and 2.9 Td, and at most 20 kN m.
        model.bit.static_torque_nm = td * (1.05 + 1.85 * uniform());
        if model.bit.static_torque_nm > 2e4 {
            continue;
        }
        cases += 1;
        let (ep, et, ef) = closed_form_errors(&model);
        assert!(ep < 1e-4 && et < 1e-4 && ef < 1e-4, "{:?}: errors {ep:e} {et:e} {ef:e} > 1e-4", model.bit);
    }
}

/// The whole stick-slip cycle converges at second order: the one-element pendulum's
/// bit angle at a fixed time (after three breakaways and two sticks), against its exact
/// event-by-event solution, falls about 4x per halving of dt over four halvings.
#[test]
fn the_stick_slip_cycle_converges_at_second_order() {
    let model = pendulum_model(75.0);
    let p = Pendulum::of(&model);
    let t_end = 12.0;
    let exact = p.bit_angle(t_end);
    let errors: Vec<f64> = (0..5)
        .map(|h| {
            let dt = 1e-3 / 2f64.powi(h);
            let sim = Simulation::fixed(t_end, dt, 0.0, 1);
            let steps = sim.steps();
            let run = simulate(&model, &sim, Options { timeseries_every: Some(steps) }).unwrap();
            let ts = run.timeseries.unwrap();
            assert!((ts.t_s.last().unwrap() - t_end).abs() < 1e-9);
            (ts.bit_angle_rad.last().unwrap() - exact).abs()
        })
        .collect();
    let ratios: Vec<f64> = errors.windows(2).map(|e| e[0] / e[1]).collect();
    eprintln!("bit angle at {t_end} s: exact {exact}, errors {errors:?}, ratios {ratios:?}");
    for r in &ratios {
        assert!((3.0..5.0).contains(r), "error ratios {ratios:?} (errors {errors:?}), want about 4");
    }
}

/// Issue 9: with Tk(0) > Ts (30 kN of harmonic WOB pushes the contact force above
/// 54 kN) the period converges as dt falls, and the bit never turns backwards.
#[test]
fn kinetic_above_static_threshold_converges() {
    let model: Model =
        serde_json::from_str(r#"{"table": {"speed_rpm": 40}, "wob": {"amplitude_n": 30000}}"#).unwrap();
    let run = |dt: f64| {
        let sim = Simulation::fixed(60.0, dt, 20.0, 20);
        simulate(&model, &sim, Options::default()).unwrap().metrics
    };
    let (a, b, c) = (run(5e-4), run(2.5e-4), run(5e-4 / 8.0));
    let periods =
        [a.stick_slip_period_s.unwrap(), b.stick_slip_period_s.unwrap(), c.stick_slip_period_s.unwrap()];
    eprintln!(
        "periods {periods:?}, cycles {} {} {}, min bit speed {} {} {} rpm, peak wob {}",
        a.stick_slip_cycles,
        b.stick_slip_cycles,
        c.stick_slip_cycles,
        a.min_bit_speed_rpm,
        b.min_bit_speed_rpm,
        c.min_bit_speed_rpm,
        a.peak_wob_n
    );
    assert!(a.peak_wob_n > 54_000.0, "the case must reach Tk(0) > Ts: peak WOB {}", a.peak_wob_n);
    assert!(relative(periods[0], periods[1]) < 0.01, "{periods:?}");
    assert!(
        relative(periods[0], periods[2]) < 0.01 && relative(periods[1], periods[2]) < 0.01,
        "{periods:?}"
    );
    for m in [&a, &b, &c] {
        assert!(m.min_bit_speed_rpm >= 0.0, "the bit turned backwards: {m:?}");
    }
}

/// docs/model.md check 2: the lumped natural frequencies converge to the fixed-free bar's,
/// f_k = (2k - 1) c / (4 L), at second order in 1/elements: doubling the elements
/// divides the error by 4 (ratio within 3.8-4.2) for the two lowest modes of both fields.
#[test]
fn lumped_natural_frequencies_converge_at_second_order() {
    let model = Model::default();
    let s = &model.sections[0];
    let speeds = [
        ("torsion", (s.shear_modulus_pa / s.density_kg_m3).sqrt()),
        ("axial", (s.youngs_modulus_pa / s.density_kg_m3).sqrt()),
    ];
    for (field, c) in speeds {
        for mode in 1..=2 {
            let exact = (2 * mode - 1) as f64 * c / (4.0 * s.length_m);
            let errors: Vec<f64> = [20, 40, 80, 160]
                .iter()
                .map(|&n| {
                    let d = discretise(&model, n);
                    let chain = if field == "torsion" { &d.torsion } else { &d.axial };
                    let w = natural_frequencies_rad_s(chain, 2)[mode - 1];
                    (w / (2.0 * std::f64::consts::PI) - exact).abs() / exact
                })
                .collect();
            for pair in errors.windows(2) {
                let ratio = pair[0] / pair[1];
                assert!(
                    (3.8..4.2).contains(&ratio),
                    "{field} mode {mode}: error ratio {ratio} (errors {errors:?}), want 4 +- 0.2"
                );
            }
        }
    }
}

/// docs/model.md check 4: the axial static state carries F0 - Ff through every element to the
/// rock: each element's force equals P, and P + Fc = F0 - Ff, to 1e-12 relative. A run
/// with no harmonic WOB then stays in that state (bit displacement fixed to 1e-9).
#[test]
fn axial_static_state_carries_the_load_through_every_element() {
    let mut model = Model::default();
    model.wall.friction = 0.01;
    model.wall.inclination_deg = 30.0;
    model.sections = vec![
        stickslip_dynamics::Section { length_m: 2500.0, ..Default::default() },
        stickslip_dynamics::Section {
            length_m: 500.0,
            outer_diameter_m: 0.17,
            inner_diameter_m: 0.07,
            ..Default::default()
        },
    ];
    let d = discretise(&model, 12);
    let (ff, _) = wall_friction(&model, d.string_mass_kg);
    let load = model.wob.static_n - ff;
    assert!(ff > 0.0 && load > 0.0);
    let st = axial_static(&d, &Contact::of(&model), load).unwrap();
    let x = &st.displacement_m;
    for (e, k) in d.axial.stiffness.iter().enumerate() {
        let stretch = x[e] - if e == 0 { 0.0 } else { x[e - 1] };
        let force = k * stretch;
        assert!(
            relative(force, st.element_force_n) < 1e-12,
            "element {e}: {force} vs {}",
            st.element_force_n
        );
    }
    assert!(relative(st.element_force_n + st.contact_force_n, load) < 1e-12);

    model.wob.amplitude_n = 0.0;
    let sim = Simulation::fixed(2.0, 1e-3, 1.0, 12);
    let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
    let ts = run.timeseries.unwrap();
    for &xb in &ts.bit_axial_displacement_m {
        assert!(relative(xb, *x.last().unwrap()) < 1e-9, "{xb} vs {}", x.last().unwrap());
    }
}

/// docs/model.md check 5: the faer sparse Cholesky path agrees with a dense solve on a
/// small case, every metric to 1e-9 relative (Table 1, axial on, 8 elements, 10 s).
#[test]
fn sparse_solve_agrees_with_a_dense_solve_on_a_small_case() {
    let model = Model::default();
    let sim = Simulation::fixed(10.0, 1e-3, 2.0, 8);
    let options = Options { timeseries_every: Some(7) };
    let sparse = simulate(&model, &sim, options).unwrap();
    let dense = simulate_with::<DenseCholesky>(&model, &sim, options).unwrap();
    let (a, b) = (&sparse.metrics, &dense.metrics);
    assert_eq!(a.regime, b.regime);
    assert_eq!(a.stick_slip_cycles, b.stick_slip_cycles);
    let pairs = [
        (a.peak_bit_torque_nm, b.peak_bit_torque_nm),
        (a.peak_surface_torque_nm, b.peak_surface_torque_nm),
        (a.severity, b.severity),
        (a.mean_bit_speed_rpm, b.mean_bit_speed_rpm),
        (a.peak_wob_n, b.peak_wob_n),
        (a.min_wob_n, b.min_wob_n),
        (a.first_slip_s.unwrap(), b.first_slip_s.unwrap()),
    ];
    for (x, y) in pairs {
        assert!(relative(x, y) < 1e-9, "{x} vs {y}");
    }
    let (ta, tb) = (sparse.timeseries.unwrap(), dense.timeseries.unwrap());
    for (x, y) in ta.bit_speed_rpm.iter().zip(&tb.bit_speed_rpm) {
        assert!((x - y).abs() < 1e-7 * (1.0 + y.abs()), "{x} vs {y}");
    }
}

/// A run that goes non-finite is a failed result with its reason, never a panic.
#[test]
fn a_non_finite_run_fails_with_a_reason() {
    let mut model = Model::default();
    model.bit.contact_stiffness = Some(1e308);
    model.wob.static_n = 1e308;
    let sim = Simulation::fixed(1.0, 1e-3, 0.5, 4);
    let err = simulate(&model, &sim, Options::default()).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("non-finite") || text.contains("did not converge"), "{text}");
}

/// Table speeds so large that the drive overflows: a non-finite failure, not a panic.
#[test]
fn an_overflowing_drive_fails_without_panicking() {
    let sim = Simulation::fixed(1.0, 1e-3, 0.5, 4);
    for rpm in [1e306, 1e307, 1e308, f64::MAX] {
        for axial in [true, false] {
            let mut model = Model::default();
            model.table.speed_rpm = rpm;
            model.axial.enabled = axial;
            let err = simulate(&model, &sim, Options::default()).unwrap_err().to_string();
            assert!(err.contains("non-finite") || err.contains("did not converge"), "{rpm}: {err}");
        }
    }
}

/// Invalid input comes back as an error naming the field, not a panic.
#[test]
fn invalid_input_names_the_field() {
    let mut model = Model::default();
    model.sections[0].inner_diameter_m = 0.2;
    let err = simulate(&model, &Simulation::default(), Options::default()).unwrap_err();
    assert!(err.to_string().contains("sections.0.inner_diameter_m"), "{err}");
}

/// `{}` is the paper's case (Table 1). With the default 5% damping and 20 elements
/// the string sticks and slips at 40 rpm and rotates steadily-ish at 120 rpm; axial
/// vibration makes the bit speed rougher at 75 rpm (docs/model.md check 7, reported, not tuned).
#[test]
fn table_1_sticks_and_slips_at_low_table_speed() {
    let model: Model = serde_json::from_str("{}").unwrap();
    assert_eq!(model, Model::default());
    let sim = Simulation::fixed(40.0, 1e-3, 15.0, 20);
    let at = |rpm: f64, axial: bool| {
        let mut m = model.clone();
        m.table.speed_rpm = rpm;
        m.axial.enabled = axial;
        simulate(&m, &sim, Options::default()).unwrap().metrics
    };
    let slow = at(40.0, true);
    assert_eq!(slow.regime, Regime::StickSlip, "{slow:?}");
    assert!(slow.severity > 1.0 && slow.peak_surface_torque_nm > model.bit.static_torque_nm);
    let fast = at(120.0, true);
    assert_eq!(fast.regime, Regime::Rotating, "{fast:?}");
    let (on, off) = (at(75.0, true), at(75.0, false));
    eprintln!("75 rpm severity: axial on {:.3}, off {:.3}", on.severity, off.severity);
    assert!(on.severity > off.severity);
}

/// `axial.quasi_static_wob`: with the axial field off, the rock feels the applied WOB
/// as it varies, max(F0 - Ff + Fmax sin(lobes Omega t), 0), at every step; with no
/// harmonic part the run is the plain axial-off run, bit for bit.
#[test]
fn quasi_static_wob_follows_the_applied_force() {
    let mut model = Model::default();
    model.axial.enabled = false;
    model.axial.quasi_static_wob = true;
    model.wob.amplitude_n = 40000.0;
    let sim = Simulation::fixed(4.0, 1e-3, 1.0, 10);
    let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
    let ts = run.timeseries.unwrap();
    let omega = model.table.speed_rad_s();
    for (t, wob) in ts.t_s.iter().zip(&ts.wob_n) {
        let want = (30000.0 + 40000.0 * (3.0 * omega * t).sin()).max(0.0);
        assert!((wob - want).abs() <= 1e-9 * 70000.0, "t {t}: {wob} vs {want}");
    }
    assert!(run.metrics.bounce_fraction > 0.0 && run.metrics.min_wob_n == 0.0);

    model.wob.amplitude_n = 0.0;
    let quasi = simulate(&model, &sim, Options::default()).unwrap().metrics;
    model.axial.quasi_static_wob = false;
    let held = simulate(&model, &sim, Options::default()).unwrap().metrics;
    assert_eq!(quasi, held);
}

/// A model with a PI top drive of `tuning`.
fn pi_drive(mut model: Model, tuning: Tuning) -> Model {
    model.top_drive = TopDrive { mode: DriveMode::Pi, tuning, ..TopDrive::default() };
    model
}

/// Check T3a: with a very stiff PI drive (P = 1e4 Z) the one-element pendulum keeps its
/// closed form (check 1a) to 1e-3: the drive holds the speed the closed form imposes.
#[test]
fn a_very_stiff_pi_drive_keeps_the_one_element_closed_form() {
    for rpm in [30.0, 75.0, 120.0] {
        let mut model = pi_drive(pendulum_model(rpm), Tuning::Stiff);
        model.top_drive.proportional_nm_s = Some(1e4 * torsional_impedance(&model));
        let (ep, et, ef) = closed_form_errors(&model);
        assert!(ep < 1e-3 && et < 1e-3 && ef < 1e-3, "{rpm} rpm: errors {ep:e} {et:e} {ef:e} > 1e-3");
    }
}

/// Check T3b: Table 1 under the paper's law at 20 and 30 rpm, axial off: the stiff tuning
/// gives the imposed speed's period, peak surface torque and stick fraction within 1%.
#[test]
fn the_stiff_drive_reproduces_the_imposed_speed() {
    let sim = Simulation::fixed(80.0, 1e-3, 20.0, 20);
    for rpm in [20.0, 30.0] {
        let mut imposed = Model::default();
        imposed.table.speed_rpm = rpm;
        imposed.axial.enabled = false;
        let a = simulate(&imposed, &sim, Options::default()).unwrap().metrics;
        let b = simulate(&pi_drive(imposed, Tuning::Stiff), &sim, Options::default()).unwrap().metrics;
        let (pa, pb) = (a.stick_slip_period_s.unwrap(), b.stick_slip_period_s.unwrap());
        let errors = [
            relative(pb, pa),
            relative(b.peak_surface_torque_nm, a.peak_surface_torque_nm),
            relative(b.stick_fraction, a.stick_fraction),
        ];
        eprintln!(
            "{rpm} rpm: period {pa:.4} vs {pb:.4} s, peak torque {:.1} vs {:.1} N m, stick fraction {:.4} vs {:.4}",
            a.peak_surface_torque_nm, b.peak_surface_torque_nm, a.stick_fraction, b.stick_fraction
        );
        assert!(
            errors.iter().all(|e| *e < 0.01),
            "{rpm} rpm: relative differences {errors:?} (tolerance 1%)"
        );
    }
}

/// Check T4: the PI identities in steady rotation (axial off, 120 rpm, both tunings):
/// the mean drive speed is the set-point, the mean drive torque is the bit torque plus
/// the string's Rayleigh drag alpha sum_i j_i Omega, and the motor never exceeds its
/// limit. A limit below the static torque stalls the drive with the bit stuck, and the
/// pipe torque tends to the limit.
#[test]
fn the_pi_drive_holds_its_identities_in_steady_rotation() {
    let sim = Simulation::fixed(400.0, 1e-3, 300.0, 20);
    for tuning in [Tuning::Stiff, Tuning::SoftTorque] {
        let mut model = pi_drive(Model::default(), tuning);
        model.axial.enabled = false;
        model.table.speed_rpm = 120.0;
        model.damping.torsional_ratio = 0.2;
        let m = simulate(&model, &sim, Options::default()).unwrap().metrics;
        assert_eq!(m.regime, Regime::Rotating, "{tuning:?}: {m:?}");
        let d = discretise(&model, 20);
        let omega = model.table.speed_rad_s();
        let w = natural_frequencies_rad_s(&d.torsion, 2);
        let alpha = 2.0 * 0.2 * w[0] * w[1] / (w[0] + w[1]);
        let inertia = d.top_inertia_kg_m2 + d.torsion.mass.iter().sum::<f64>();
        let drag = alpha * inertia * omega;
        let bit_torque = model.bit.friction * model.bit.radius_m * model.wob.static_n;
        let speed = relative(m.mean_drive_speed_rpm, model.table.speed_rpm);
        let torque = relative(m.mean_drive_torque_nm, bit_torque + drag);
        eprintln!(
            "{tuning:?}: mean drive speed {:.12} rpm ({speed:.1e}), mean drive torque {:.6} vs {:.6} N m ({torque:.1e})",
            m.mean_drive_speed_rpm,
            m.mean_drive_torque_nm,
            bit_torque + drag
        );
        assert!(speed < 1e-9, "{tuning:?}: mean drive speed off by {speed:e} (tolerance 1e-9)");
        assert!(torque < 1e-6, "{tuning:?}: mean drive torque off by {torque:e} (tolerance 1e-6)");
        assert!(
            m.peak_drive_torque_nm <= model.top_drive.torque_limit_nm && m.torque_saturation_fraction == 0.0
        );
    }

    // A limit of 2 kN m against a static torque of 5.4 kN m: the drive stalls. (At a
    // set-point of 10 rpm: the drive's kinetic energy, J_td Omega^2 / 2, winds the string
    // too, and at 75 rpm it alone would break the bit free.)
    let mut model = pi_drive(Model::default(), Tuning::Stiff);
    model.axial.enabled = false;
    model.table.speed_rpm = 10.0;
    model.top_drive.torque_limit_nm = 2000.0;
    let sim = Simulation::fixed(120.0, 1e-3, 60.0, 20);
    let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
    let ts = run.timeseries.unwrap();
    assert!(ts.drive_torque_nm.iter().all(|t| t.abs() <= 2000.0), "the motor exceeded its limit");
    assert!(ts.stuck.iter().all(|s| *s), "the bit broke free");
    // Saturated, nothing but the string's Rayleigh damping calms the drive swinging on the
    // string (a time constant of about 100 s).
    let sim = Simulation::fixed(1500.0, 1e-3, 1400.0, 20);
    let run = simulate(&model, &sim, Options { timeseries_every: Some(1000) }).unwrap();
    let (m, ts) = (run.metrics, run.timeseries.unwrap());
    assert_eq!(m.regime, Regime::Stuck, "{m:?}");
    let pipe = *ts.surface_torque_nm.last().unwrap();
    eprintln!(
        "stalled: pipe torque {pipe:.6} N m, saturated {:.3} of the window",
        m.torque_saturation_fraction
    );
    assert!(relative(pipe, 2000.0) < 1e-3 && m.torque_saturation_fraction > 0.99, "{pipe} {m:?}");
}

/// Check T5 (issue 16's expected outcome, reported, not tuned): the Stribeck law (mu_s
/// 0.9, mu_c 0.5, v_s 3 rad/s), axial off, 5% damping, J_td 2000 kg m2. At 90 rpm the
/// stiff drive sticks and slips and soft torque rotates (severity below 0.1); from 100
/// to 200 rpm soft torque's severity is below the stiff drive's.
#[test]
fn soft_torque_ends_the_stribeck_stick_slip_that_a_stiff_drive_keeps() {
    let sim = Simulation::fixed(120.0, 1e-3, 60.0, 20);
    let run = |rpm: f64, tuning: Tuning| {
        let mut model = pi_drive(Model::default(), tuning);
        model.axial.enabled = false;
        model.bit.law = BitLaw::Stribeck;
        model.bit.stribeck_speed_rad_s = 3.0;
        model.table.speed_rpm = rpm;
        simulate(&model, &sim, Options::default()).unwrap().metrics
    };
    for rpm in [90.0, 100.0, 125.0, 150.0, 200.0] {
        let (stiff, soft) = (run(rpm, Tuning::Stiff), run(rpm, Tuning::SoftTorque));
        eprintln!(
            "{rpm} rpm: stiff {:?} severity {:.3}, soft torque {:?} severity {:.3}",
            stiff.regime, stiff.severity, soft.regime, soft.severity
        );
        if rpm == 90.0 {
            assert_eq!(stiff.regime, Regime::StickSlip, "{stiff:?}");
            assert!(soft.regime == Regime::Rotating && soft.severity < 0.1, "{soft:?}");
        } else {
            assert!(soft.severity < stiff.severity, "{rpm} rpm: soft {soft:?} vs stiff {stiff:?}");
        }
    }
}

/// The RGD law at its defaults (bit.rgd), with `model` as the base.
fn rgd(mut model: Model) -> Model {
    model.bit.law = BitLaw::Rgd;
    model
}

/// Check R1: steady drilling under the RGD law matches its closed form to 1e-6: axial
/// off, torsional damping 0.2, window 40-80 s, Table 1 at 75 rpm and 30 kN. With
/// W_f = a l sigma, d = n (W - W_f) / (n a zeta epsilon) per revolution, ROP = Omega d /
/// 2 pi, T = a^2 epsilon d / 2 + mu gamma a W_f / 2, Teale's MSE = W / A + 2 pi T /
/// (A d), and the friction line E = (1 - mu gamma zeta) epsilon + mu gamma S with
/// E = 2 T / (a^2 d), S = W / (a d).
#[test]
fn check_r1_steady_rgd_drilling_matches_its_closed_form() {
    let mut model = rgd(Model::default());
    model.axial.enabled = false;
    model.damping.torsional_ratio = 0.2;
    let sim = Simulation::fixed(80.0, 1e-3, 40.0, 20);
    let m = simulate(&model, &sim, Options::default()).unwrap().metrics;
    assert_eq!(m.regime, Regime::Rotating, "{m:?}");

    let r = &model.bit.rgd;
    let (a, n, eps) = (model.bit.radius_m, r.blades as f64, r.intrinsic_specific_energy_pa);
    let (zeta, mu, gamma) = (r.cutting_force_ratio, r.wear_flat_friction, r.bit_geometry);
    let w = model.wob.static_n;
    let flat = a * r.wear_flat_length_m * r.contact_strength_pa;
    let d = n * (w - flat) / (n * a * zeta * eps);
    let omega = model.table.speed_rad_s();
    let rop = omega * d / (2.0 * std::f64::consts::PI) * 3600.0;
    let torque = a * a * eps * d / 2.0 + mu * gamma * a * flat / 2.0;
    let area = std::f64::consts::PI * a * a;
    let teale = w / area + 2.0 * std::f64::consts::PI * torque / (area * d);
    // The closed form at the defaults, as the design notes quote it.
    assert!(relative(d, 2.167e-3) < 2e-4 && relative(rop, 9.75) < 1e-4, "{d} {rop}");
    assert!(relative(torque, 3464.0) < 1e-6 && relative(teale, 80.18e6) < 1e-4, "{torque} {teale}");

    let d_run = m.mean_depth_of_cut_m.unwrap();
    let errors = [
        ("depth of cut", relative(d_run, d)),
        ("ROP", relative(m.rop_m_per_h, rop)),
        ("bit torque", relative(m.mean_bit_torque_nm, torque)),
        ("MSE", relative(m.mse_bit_pa.unwrap(), teale)),
    ];
    let (e, s) = (2.0 * m.mean_bit_torque_nm / (a * a * d_run), m.mean_wob_n / (a * d_run));
    let line = relative(e, (1.0 - mu * gamma * zeta) * eps + mu * gamma * s);
    eprintln!("R1: {errors:?}, friction line {line:.1e}");
    for (what, error) in errors {
        assert!(error < 1e-6, "{what} off by {error:e} (tolerance 1e-6)");
    }
    assert!(line < 1e-6, "friction line off by {line:e}");
    assert_eq!(m.backward_rotation_fraction, 0.0);
}

/// (re, im) arithmetic for the delay equation's root.
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn cdiv(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

fn cexp(a: (f64, f64)) -> (f64, f64) {
    let m = a.0.exp();
    (m * a.1.cos(), m * a.1.sin())
}

/// The rightmost root of m s^2 + k + K_c (1 - e^{-s t_n}) = 0 near `s`, by Newton.
fn delay_root(m: f64, k: f64, kc: f64, tn: f64, mut s: (f64, f64)) -> (f64, f64) {
    for _ in 0..100 {
        let e = cexp((-s.0 * tn, -s.1 * tn));
        let s2 = cmul(s, s);
        let f = (m * s2.0 + k + kc * (1.0 - e.0), m * s2.1 - kc * e.1);
        let df = (2.0 * m * s.0 + kc * tn * e.0, 2.0 * m * s.1 + kc * tn * e.1);
        let step = cdiv(f, df);
        s = (s.0 - step.0, s.1 - step.1);
    }
    s
}

/// The growth rate and frequency of the dominant mode of a sampled signal over
/// [t0, t1]: two-pole Prony on its differences (which take out the slow real mode),
/// least squares for y_{k+1} = p y_k + q y_{k-1}, the pole z of z^2 = p z + q, s = ln z / dt.
fn dominant_mode(t: &[f64], y: &[f64], t0: f64, t1: f64, dt: f64) -> (f64, f64) {
    let dy: Vec<f64> = y.windows(2).map(|w| w[1] - w[0]).collect();
    let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 1..dy.len() - 1 {
        if t[k] < t0 || t[k] > t1 {
            continue;
        }
        let (x1, x2, z) = (dy[k], dy[k - 1], dy[k + 1]);
        a11 += x1 * x1;
        a12 += x1 * x2;
        a22 += x2 * x2;
        b1 += x1 * z;
        b2 += x2 * z;
    }
    let det = a11 * a22 - a12 * a12;
    let (p, q) = ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det);
    let disc = p * p + 4.0 * q;
    assert!(disc < 0.0, "the dominant mode is not oscillatory: p {p} q {q}");
    let (re, im) = (p / 2.0, (-disc).sqrt() / 2.0);
    ((re * re + im * im).sqrt().ln() / dt, im.atan2(re) / dt)
}

/// Check R2: the regenerative axial instability. One element, a feed at the steady rate
/// of penetration, no damping, torsion made rigid (G x 1e6), a steady start at 75 rpm:
/// the bit's displacement from the steady helix grows at the rightmost root of
/// m s^2 + k + K_c (1 - e^{-s t_n}) = 0 (m the bit node's half element, k = E A / L,
/// t_n = 2 pi / (n Omega) = 0.2 s). Fitted over 1.2-2.1 s (still within the law's linear
/// branch), the root is matched to 1e-3 at dt = 1e-3, and the error falls 3-5 times when
/// dt halves (second order).
#[test]
fn check_r2_regenerative_growth_matches_the_delay_equation() {
    let mut model = rgd(Model::default());
    model.sections[0].shear_modulus_pa *= 1e6;
    model.damping.axial_ratio = 0.0;
    model.damping.torsional_ratio = 0.0;
    model.axial.top = Some(AxialTop::Feed);
    model.bit.rgd.start = RgdStart::Steady;
    let s = &model.sections[0];
    let (m, k) =
        (s.density_kg_m3 * s.area_m2() * s.length_m / 2.0, s.youngs_modulus_pa * s.area_m2() / s.length_m);
    let r = &model.bit.rgd;
    let kc = r.blades as f64 * model.bit.radius_m * r.cutting_force_ratio * r.intrinsic_specific_energy_pa;
    let tn = 2.0 * std::f64::consts::PI / (r.blades as f64 * model.table.speed_rad_s());
    let root = delay_root(m, k, kc, tn, (4.8, 24.8));
    assert!(relative(root.0, 4.8255) < 1e-4 && relative(root.1, 24.840) < 1e-4, "{root:?}");
    let feed = model.axial.feed_rate_m_h / 3600.0;
    let error = |dt: f64| {
        let sim = Simulation::fixed(2.2, dt, 0.1, 1);
        let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
        let ts = run.timeseries.unwrap();
        let x0 = ts.bit_axial_displacement_m[0] - 1e-9;
        let y: Vec<f64> =
            ts.t_s.iter().zip(&ts.bit_axial_displacement_m).map(|(t, x)| x - x0 - feed * t).collect();
        assert!(y.iter().all(|v| v.abs() < 1e-4), "the motion left the linear branch");
        let (growth, frequency) = dominant_mode(&ts.t_s, &y, 1.2, 2.1, dt);
        let e = relative(growth, root.0).max(relative(frequency, root.1));
        eprintln!(
            "R2 dt {dt:e}: growth {growth:.6} frequency {frequency:.6} vs {:.6} {:.6}: error {e:.2e}",
            root.0, root.1
        );
        e
    };
    let (e1, e2) = (error(1e-3), error(5e-4));
    assert!(e1 < 1e-3, "error {e1:e} at dt = 1e-3 (tolerance 1e-3)");
    assert!((3.0..=5.0).contains(&(e1 / e2)), "error ratio {} on halving dt (expected 3-5)", e1 / e2);
}

/// Check R5: an RGD bit at rest on the rock under a constant WOB stays at rest, axially,
/// until the string's torque turns it: the exact static equilibrium of the rest start
/// (docs/model.md section 5.6) is not left by round-off. Table 1 with no WOB amplitude
/// at 75 rpm: every step before the first slip keeps the WOB at F0 - Ff to 1e-9 and
/// the bit where it started to 1e-12 m.
#[test]
fn check_r5_an_rgd_bit_at_rest_stays_at_rest_until_it_turns() {
    let mut model = rgd(Model::default());
    model.wob.amplitude_n = 0.0;
    let sim = Simulation::fixed(5.0, 1e-3, 1.0, 20);
    let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
    let ts = run.timeseries.unwrap();
    let slip = ts.stuck.iter().position(|s| !s).expect("the bit turns within 5 s");
    let (ff, _) = wall_friction(&model, discretise(&model, sim.elements_for(&model) as usize).string_mass_kg);
    let load = model.wob.static_n - ff;
    let (mut wob, mut x) = (0.0_f64, 0.0_f64);
    for k in 0..slip {
        wob = wob.max(relative(ts.wob_n[k], load));
        x = x.max((ts.bit_axial_displacement_m[k] - ts.bit_axial_displacement_m[0]).abs());
    }
    eprintln!("R5: {slip} steps stuck; WOB within {wob:.1e} of F0 - Ff, the bit within {x:.1e} m");
    assert!(slip > 20, "the bit slipped at step {slip}");
    assert!(wob < 1e-9 && x < 1e-12, "the bit left its rest: WOB {wob:e}, displacement {x:e} m");
}

/// Check 14: the reported bit torque is the physical one. The stick/slip law bounds it
/// by the largest torque a stuck bit can hold, max(T_min, f R Fc), plus nothing (no wall
/// friction here): the torque of a stick step is the holding torque, not the reaction
/// that stops the bit within the step (which Newmark's trapezoid needs, and which an
/// undamped chain drives to twice the ceiling). The undamped 75 rpm run of
/// results/paper (damping.torsional_ratio 0), at dt 1e-3 and 2.5e-4: every step's bit
/// torque within max(T_min, f R Fc(t)) to 1e-12 relative.
#[test]
fn check_14_the_bit_torque_never_exceeds_what_the_law_allows() {
    let mut model = Model::default();
    model.damping.torsional_ratio = 0.0;
    for dt in [1e-3, 2.5e-4] {
        let sim = Simulation::fixed(60.0, dt, 20.0, 20);
        let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
        let ts = run.timeseries.unwrap();
        let (mut worst, mut at) = (0.0_f64, 0.0);
        for k in 0..ts.len() {
            let ceiling =
                model.bit.static_torque_nm.max(model.bit.friction * model.bit.radius_m * ts.wob_n[k]);
            let excess = ts.bit_torque_nm[k].abs() / ceiling - 1.0;
            if excess > worst {
                (worst, at) = (excess, ts.t_s[k]);
            }
        }
        let peak = run.metrics.peak_bit_torque_nm;
        eprintln!(
            "check 14, dt {dt:e}: peak bit torque {peak:.1} N m; worst excess {worst:.2e} at t = {at} s"
        );
        assert!(
            worst <= 1e-12,
            "dt {dt:e}: the bit torque exceeds the law's ceiling by {worst:e} at t = {at} s"
        );
    }
}

/// Check 15: the metrics are the attractor's, not the start-up's (docs/model.md section
/// 6.1). At 150 rpm with no WOB amplitude the string rotates, and its first torsional
/// mode, rung by the start from rest, decays in about 12 s. With the simulation left to
/// its defaults (the steady-state search, elements "auto") the run is steady, its peak
/// surface torque within 1% of the one over 160-200 s (3738 N m at 320 elements) and
/// its severity below 0.01; over the fixed window 20-60 s the start-up shows (4540 N m,
/// severity 0.112 at 20 elements).
#[test]
fn check_15_a_rotating_run_is_measured_on_its_attractor() {
    let mut model = Model::default();
    model.table.speed_rpm = 150.0;
    model.wob.amplitude_n = 0.0;
    let searched = simulate(&model, &Simulation::default(), Options::default()).unwrap().metrics;
    let elements = Simulation::default().elements_for(&model);
    let late = simulate(&model, &Simulation::fixed(200.0, 1e-3, 160.0, elements), Options::default())
        .unwrap()
        .metrics;
    let early =
        simulate(&model, &Simulation::fixed(60.0, 1e-3, 20.0, elements), Options::default()).unwrap().metrics;
    let e = relative(searched.peak_surface_torque_nm, late.peak_surface_torque_nm);
    eprintln!(
        "check 15: searched window {}-{} s (steady {}): peak surface torque {:.1} N m, severity {:.2e}; \
         over 160-200 s {:.1} N m ({e:.1e}); over 20-60 s {:.1} N m, severity {:.3}",
        searched.window_start_s,
        searched.window_end_s,
        searched.steady,
        searched.peak_surface_torque_nm,
        searched.severity,
        late.peak_surface_torque_nm,
        early.peak_surface_torque_nm,
        early.severity
    );
    assert!(searched.steady && late.steady && !early.steady, "{searched:?}");
    assert_eq!(searched.regime, Regime::Rotating);
    assert!(e < 0.01, "peak surface torque {e:e} from its steady value (tolerance 0.01)");
    assert!(relative(late.peak_surface_torque_nm, 3738.0) < 0.01, "{late:?}");
    assert!(searched.severity < 0.01, "severity {} (tolerance 0.01)", searched.severity);
    assert!(early.peak_surface_torque_nm > 1.1 * late.peak_surface_torque_nm, "{early:?}");
}

/// Check 17: a run whose stick-slip repeats over more than one block (here the gaps
/// between stick onsets alternate, 4.05 s and 5.14 s) never has two consecutive blocks
/// that agree; at the cap it is measured over the second half of its time, whose halves
/// agree, so it is steady there. Sample 50 of the main map (35 rpm, no WOB amplitude,
/// f = 0.445198, T_min = 5099.06 N m): its period within 1%, stick fraction within 0.01
/// and mean bit speed within 2% of the fixed window 100-300 s at the same mesh (a window
/// that does not end on a cycle's end carries part of one cycle: 22 cycles in 100 s).
/// (Before, the cap reported the last 16.5 s block: period 4.777 s, stick fraction
/// 0.424, mean bit speed 30.1 rpm.)
#[test]
fn check_17_a_state_that_repeats_over_more_than_a_block_is_measured_over_many_cycles() {
    let mut model = Model::default();
    model.table.speed_rpm = 35.0;
    model.wob.amplitude_n = 0.0;
    model.bit.friction = 0.4451984244071505;
    model.bit.static_torque_nm = 5099.062217571691;
    let searched = simulate(&model, &Simulation::default(), Options::default()).unwrap().metrics;
    let elements = Simulation::default().elements_for(&model);
    let long = simulate(&model, &Simulation::fixed(300.0, 1e-3, 100.0, elements), Options::default())
        .unwrap()
        .metrics;
    eprintln!(
        "check 17: window {}-{} s, steady {}: period {:?} s, stick fraction {:.4}, mean speed {:.3} rpm; \
         over 100-300 s: {:?} s, {:.4}, {:.3} rpm",
        searched.window_start_s,
        searched.window_end_s,
        searched.steady,
        searched.stick_slip_period_s,
        searched.stick_fraction,
        searched.mean_bit_speed_rpm,
        long.stick_slip_period_s,
        long.stick_fraction,
        long.mean_bit_speed_rpm
    );
    assert!(searched.steady, "{searched:?}");
    assert_eq!((searched.window_start_s, searched.window_end_s), (100.0, 200.0));
    let period = relative(searched.stick_slip_period_s.unwrap(), long.stick_slip_period_s.unwrap());
    assert!(period < 0.01, "period {period:e} off the long window's");
    assert!((searched.stick_fraction - long.stick_fraction).abs() < 0.01, "{searched:?}");
    assert!(relative(searched.mean_bit_speed_rpm, long.mean_bit_speed_rpm) < 0.02, "{searched:?}");
}

/// Check 18: the torque reported at a stick step (slipping at the step before, stuck at
/// its end) is the rock's torque at the instant the bit comes to rest, the kinetic
/// torque at rest Tk(0), not the reaction T* that stops the bit within the step (which
/// Newmark's trapezoid needs). Under the Stribeck law, where Tk(0) = mu_s r Fc is the
/// static threshold itself, T* within +-Te was reported and set the peak bit torque,
/// which then moved with the mesh (7434, 7586, 6362, 7815 N m at 40 to 320 elements,
/// 40 rpm). Table 1 under the Stribeck law at 40 rpm, 40 elements, 20-60 s.
#[test]
fn check_18_a_stick_step_reports_the_torque_at_the_instant_of_rest() {
    let mut model = Model::default();
    model.bit.law = BitLaw::Stribeck;
    model.table.speed_rpm = 40.0;
    let sim = Simulation::fixed(60.0, 1e-3, 20.0, 40);
    let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
    let ts = run.timeseries.unwrap();
    let r = model.bit.radius_m;
    let mut sticks = 0;
    for k in 1..ts.len() {
        if ts.stuck[k] && !ts.stuck[k - 1] {
            sticks += 1;
            let tk0 = model.bit.static_friction * r * ts.wob_n[k];
            assert!(
                relative(ts.bit_torque_nm[k].abs(), tk0) < 1e-12,
                "t = {}: {} N m against Tk(0) = {tk0}",
                ts.t_s[k],
                ts.bit_torque_nm[k]
            );
        }
    }
    assert!(sticks > 5, "{sticks} stick steps");
}
