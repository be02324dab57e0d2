//! The checks of MODEL.md section 7, each with its tolerance in the assertion.

use stickslip_dynamics::bit::Contact;
use stickslip_dynamics::chain::discretise;
use stickslip_dynamics::modal::natural_frequencies_rad_s;
use stickslip_dynamics::simulate::{axial_static, wall_friction};
use stickslip_dynamics::solver::DenseCholesky;
use stickslip_dynamics::{Model, Options, Regime, Simulation, simulate, simulate_with};

fn relative(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

/// MODEL.md 7.1: one element, no damping, axial off is a driven pendulum whose
/// stick-slip is exact. Period, peak surface torque and first slip to 1e-4 relative
/// at dt = 1e-3 over table speeds 30-120 rpm.
#[test]
fn one_element_stick_slip_matches_the_closed_form() {
    let sim = Simulation { duration_s: 60.0, dt_s: 1e-3, skip_s: 20.0, elements: 1 };
    for rpm in [30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0] {
        let mut model = Model::default();
        model.table.speed_rpm = rpm;
        model.axial.enabled = false;
        model.damping.torsional_ratio = 0.0;
        model.damping.axial_ratio = 0.0;
        let s = &model.sections[0];
        let (jp, l) = (s.polar_moment_m4(), s.length_m);
        let j = s.density_kg_m3 * jp * l / 2.0;
        let k = s.shear_modulus_pa * jp / l;
        let omega = model.table.speed_rad_s();
        let ts = model.bit.static_torque_nm;
        let td = model.bit.friction * model.bit.radius_m * model.wob.static_n;
        let dt_torque = ts - td;
        let wn = (k / j).sqrt();
        let alpha = (wn * dt_torque / (k * omega)).atan();
        let period = 2.0 * dt_torque / (k * omega) + (2.0 * std::f64::consts::PI - 2.0 * alpha) / wn;
        let peak = td + (dt_torque.powi(2) + (k * omega / wn).powi(2)).sqrt();
        let first_slip = ts / (k * omega);

        let m = simulate(&model, &sim, Options::default()).unwrap().metrics;
        assert_eq!(m.regime, Regime::StickSlip, "{rpm} rpm");
        let got_period = m.stick_slip_period_s.unwrap();
        let got_first = m.first_slip_s.unwrap();
        let (ep, et, ef) = (
            relative(got_period, period),
            relative(m.peak_surface_torque_nm, peak),
            relative(got_first, first_slip),
        );
        eprintln!(
            "{rpm:>5} rpm: period {got_period:.6} vs {period:.6} ({ep:.1e}), peak torque \
             {:.3} vs {peak:.3} ({et:.1e}), first slip {got_first:.6} vs {first_slip:.6} ({ef:.1e})",
            m.peak_surface_torque_nm
        );
        assert!(ep < 1e-4, "{rpm} rpm: period {got_period} vs {period}, relative {ep:e} > 1e-4");
        assert!(
            et < 1e-4,
            "{rpm} rpm: peak torque {} vs {peak}, relative {et:e} > 1e-4",
            m.peak_surface_torque_nm
        );
        assert!(ef < 1e-4, "{rpm} rpm: first slip {got_first} vs {first_slip}, relative {ef:e} > 1e-4");
    }
}

/// MODEL.md 7.2: the lumped natural frequencies converge to the fixed-free bar's,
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

/// MODEL.md 7.4: the axial static state carries F0 - Ff through every element to the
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
    let sim = Simulation { duration_s: 2.0, dt_s: 1e-3, skip_s: 1.0, elements: 12 };
    let run = simulate(&model, &sim, Options { timeseries_every: Some(1) }).unwrap();
    let ts = run.timeseries.unwrap();
    for &xb in &ts.bit_axial_displacement_m {
        assert!(relative(xb, *x.last().unwrap()) < 1e-9, "{xb} vs {}", x.last().unwrap());
    }
}

/// MODEL.md 5 and issue 2: the faer sparse Cholesky path agrees with a dense solve on a
/// small case, every metric to 1e-9 relative (Table 1, axial on, 8 elements, 10 s).
#[test]
fn sparse_solve_agrees_with_a_dense_solve_on_a_small_case() {
    let model = Model::default();
    let sim = Simulation { duration_s: 10.0, dt_s: 1e-3, skip_s: 2.0, elements: 8 };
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
    let sim = Simulation { duration_s: 1.0, dt_s: 1e-3, skip_s: 0.5, elements: 4 };
    let err = simulate(&model, &sim, Options::default()).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("non-finite") || text.contains("did not converge"), "{text}");
}

/// Table speeds so large that the drive overflows: a non-finite failure, not a panic.
#[test]
fn an_overflowing_drive_fails_without_panicking() {
    let sim = Simulation { duration_s: 1.0, dt_s: 1e-3, skip_s: 0.5, elements: 4 };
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
/// vibration makes the bit speed rougher at 75 rpm (MODEL.md 7.5, reported, not tuned).
#[test]
fn table_1_sticks_and_slips_at_low_table_speed() {
    let model: Model = serde_json::from_str("{}").unwrap();
    assert_eq!(model, Model::default());
    let sim = Simulation { duration_s: 40.0, skip_s: 15.0, ..Simulation::default() };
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
