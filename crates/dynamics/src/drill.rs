//! A run under the RGD law (docs/model.md sections 3.1 and 5.6): the axial top boundary
//! (fixed, feed or free under the WOB), the cut surface, and each step's two
//! Gauss-Seidel passes between the axial inclusion and the torsional interval law over
//! one pair of linear solves.

use crate::bit::{BitState, step_interval};
use crate::chain::{Chain, Discretisation};
use crate::error::{FieldName, SimError};
use crate::loads::{AppliedWob, wall_friction};
use crate::metrics::Run;
use crate::metrics::Sample;
use crate::modal::Rayleigh;
use crate::model::{AxialTop, BitLaw, Model, RgdStart, Simulation};
use crate::newmark::{Field, Newmark};
use crate::rgd::{AxialBit, Branch, RgdLaw, Surface};
use crate::solver::LinearSolver;
use crate::torsion::Torsion;
use crate::window::Recorder;

/// The displacement that a steady start gives the bit, m: the perturbation whose growth a
/// stability study follows.
pub const STEADY_PERTURBATION_M: f64 = 1e-9;

/// The steady state of a chain moving rigidly at `speed` under the loads `r` (the loads
/// less the damping of that motion, per node, which must sum to zero for a free top):
/// element e carries tau_e = sum_{j >= e} r_j, and u_j = u_{j-1} + tau_j / k_j from the top,
/// held at 0 (`free_top`: node 0 free, its element of stiffness 0, and u_0 = 0).
fn steady_displacement(chain: &Chain, r: &[f64], free_top: bool) -> Vec<f64> {
    let n = chain.len();
    let mut tau = vec![0.0; n];
    let mut sum = 0.0;
    for j in (0..n).rev() {
        sum += r[j];
        tau[j] = sum;
    }
    let mut u = vec![0.0; n];
    let mut prev = 0.0;
    for j in 0..n {
        u[j] = if free_top && j == 0 { 0.0 } else { prev + tau[j] / chain.stiffness[j] };
        prev = u[j];
    }
    u
}

/// Runs `model` under the RGD law (called by `simulate_with` once the torsional field is
/// set up).
pub fn run<S: LinearSolver>(
    model: &Model,
    sim: &Simulation,
    every: u64,
    d: &Discretisation,
    nm: Newmark,
    mut torsion: Torsion<S>,
) -> Result<Run, SimError> {
    let (ff, tw) = wall_friction(model, d.string_mass_kg);
    let law = RgdLaw::of(model, tw);
    let omega = model.table.speed_rad_s();
    let wob_applied = AppliedWob::of(model, ff);
    let load0 = wob_applied.load0;
    let top = model.axial.top_for(BitLaw::Rgd);
    let feed = model.axial.feed_rate_m_h / 3600.0;
    // The WOB the driller sets acts at the bit, except under a feed, where the block's
    // motion sets it.
    let applied = |t: f64| if top == AxialTop::Feed { 0.0 } else { wob_applied.at(t) };
    let bins = model.bit.rgd.surface_bins as usize;
    let steady = model.bit.rgd.start == RgdStart::Steady;

    // The axial field: a free top is node 0 made a degree of freedom of the half element
    // it carries; the Rayleigh pair is the fixed-top chain's.
    let axial_damping = Rayleigh::for_chain(&d.axial, model.damping.axial_ratio);
    let chain = match top {
        AxialTop::Wob => d.axial.with_top(d.top_mass_kg, 0.0),
        AxialTop::Fixed | AxialTop::Feed => d.axial.clone(),
    };
    let mut axial = if model.axial.enabled {
        Some(
            Field::<S>::new(&chain, axial_damping, nm)
                .map_err(|source| SimError::Factor { field: FieldName::Axial, source })?,
        )
    } else {
        None
    };
    // A feed drives node 1 through the top element: k_1 x_0 plus its damping share.
    let k_top = d.axial.stiffness[0];
    let top_load =
        |t: f64| if top == AxialTop::Feed { k_top * (feed * t + axial_damping.beta * feed) } else { 0.0 };

    // The initial state.
    let mut x_bit = 0.0;
    let mut wob = applied(0.0).max(0.0);
    let (mut state, mut applied_torque, mut surface) = if !steady {
        // At rest on a flat bottom: the string unloaded, W = F_app(0) - Ff borne by the
        // wear flats up to a l sigma and by the cutters beyond, cut d_n = (W - W_f) / K_c
        // into the rock: an exact static equilibrium.
        torsion.start_at_rest();
        if let Some(field) = axial.as_mut() {
            field.set_consistent_acceleration(top_load(0.0), applied(0.0) - wob);
        }
        let flat = wob.min(law.flat_force);
        let depth = (wob - flat) / law.kc;
        let at = AxialBit { branch: Branch::Stuck, wob, flat, x: 0.0, depth };
        let (fwd, back) = law.bounds(&at);
        let state = BitState { stuck: true, torque_nm: 0.0, threshold_nm: fwd, kinetic_rest_nm: back };
        (state, 0.0, Surface::flat(bins, law.sector, -depth))
    } else {
        // (Validation refuses a steady start with a fixed top, or with a PI drive without
        // an integral gain.)
        // Steady drilling at Omega: the WOB, the depth of cut and the rate of penetration.
        let mass: f64 = chain.mass.iter().sum();
        let drag = if model.axial.enabled { axial_damping.alpha * mass } else { 0.0 };
        let (depth, rop) = match (top, model.axial.enabled) {
            (AxialTop::Feed, true) => (2.0 * std::f64::consts::PI * feed / (law.blades * omega), feed),
            _ => {
                // W = load0 - alpha M V(W), V linear in W beyond a l sigma.
                let c = drag * omega * law.blades / (2.0 * std::f64::consts::PI * law.kc);
                let w = if load0 > law.flat_force { (load0 + c * law.flat_force) / (1.0 + c) } else { load0 };
                let st = law.steady(w, omega);
                (st.depth, st.rop)
            }
        };
        let flat = if depth > 0.0 { law.flat_force } else { wob.min(law.flat_force) };
        wob = flat + law.kc * depth;
        let at = AxialBit { branch: Branch::Down, wob, flat, x: 0.0, depth };
        let (fwd, back) = law.bounds(&at);
        // Torsion turning at Omega with the steady twist: loads -alpha Omega j_i on the
        // string's nodes (the drive's own given back), -T at the bit.
        let n = torsion.chain.len();
        let mut r = vec![-torsion.field.rayleigh().alpha * omega; n];
        for (i, ri) in r.iter_mut().enumerate() {
            // A PI drive's node 0 counts its string share only.
            *ri *= if i == 0 && torsion.drive.pi.is_some() {
                d.top_inertia_kg_m2
            } else {
                torsion.chain.mass[i]
            };
        }
        r[n - 1] -= fwd;
        let twist = steady_displacement(&torsion.chain, &r, false);
        let f = &mut torsion.field;
        f.set_displacement(&twist);
        f.set_velocity(0.0);
        let f_drive = torsion.load();
        torsion.field.set_consistent_acceleration(f_drive, -fwd);
        // The axial field moving at V.
        let mut x0 = 0.0;
        if let Some(field) = axial.as_mut() {
            let n = chain.len();
            let mut r: Vec<f64> = chain.mass.iter().map(|m| -axial_damping.alpha * m * rop).collect();
            r[n - 1] += applied(0.0) - wob;
            let mut u = steady_displacement(&chain, &r, top == AxialTop::Wob);
            x0 = u[n - 1];
            u[n - 1] += STEADY_PERTURBATION_M;
            field.set_displacement(&u);
            field.set_velocity(rop);
            field.set_consistent_acceleration(top_load(0.0), applied(0.0) - wob);
            x_bit = u[n - 1];
        }
        let angle = torsion.field.bit_state().0;
        let state = BitState { stuck: false, torque_nm: fwd, threshold_nm: fwd, kinetic_rest_nm: back };
        (state, fwd, Surface::helix(bins, law.sector, angle, x0, depth))
    };
    let s = torsion.drive.compliance;
    let w_axial = axial.as_ref().map_or(0.0, |f| f.bit_compliance());
    let a1 = nm.a1;

    let area = std::f64::consts::PI * law.radius * law.radius;
    let quasi_static = axial.is_none() && model.axial.quasi_static_wob;
    let (twist0, rate0) = torsion.field.bit_state();
    let mut phi_prev = twist0;
    let depth0 = x_bit - surface.under(phi_prev).unwrap_or(x_bit);
    let flat0 = wob.min(law.flat_force);
    let mut sample = Sample {
        bit_angle_rad: twist0,
        bit_speed_rad_s: rate0 + omega,
        bit_torque_nm: applied_torque,
        drive_torque_nm: torsion.drive_torque(),
        wob_n: wob,
        bit_axial_displacement_m: x_bit,
        stuck: state.stuck,
        depth_of_cut_m: depth0,
        cutting_force_n: law.kc * depth0.max(0.0),
        wear_flat_force_n: flat0,
        hole_depth_m: surface.depth(),
        surface_wob_n: applied(0.0),
        ..Sample::at_rest(omega)
    };
    let mut record = Recorder::new(sim, every, omega, Some((area, x_bit)), &sample);

    for k in 1..=sim.steps() {
        let t = k as f64 * sim.dt_s;
        let frame = omega * t;
        let f_app = applied(t);
        let f_drive = torsion.load();
        let too_long = SimError::StepTooLong { time_s: t };
        let (ax, bit, bounds) = if let Some(field) = axial.as_mut() {
            let (y_axial, y_torsion) =
                Field::predict_pair(field, (top_load(t), f_app), &mut torsion.field, (f_drive, 0.0));
            let (x_lin, v_lin) = (field.bit_displacement_at(y_axial), field.bit_velocity_at(y_axial));
            let twist_lin = torsion.field.bit_displacement_at(y_torsion);
            let v_free = torsion.field.bit_velocity_at(y_torsion) + omega;
            let w_t = torsion.field.bit_compliance();
            // Two Gauss-Seidel passes: the bit angle from the torque of the pass before
            // (the last step's to begin with), the surface under it, the axial inclusion,
            // then the interval law with the bounds it sets.
            let mut torque = applied_torque;
            let mut pass = None;
            for _ in 0..2 {
                let phi = frame + twist_lin - w_t * torque;
                let under = surface.under(phi).ok_or(too_long.clone())?;
                let ax = law
                    .axial(x_lin, v_lin, under, w_axial, a1)
                    .ok_or(SimError::NonFinite { time_s: t, field: FieldName::Axial })?;
                let (fwd, back) = law.bounds(&ax);
                let bit = step_interval(&state, v_free, s, fwd, back);
                torque = bit.applied_torque_nm;
                pass = Some((ax, bit, (fwd, back)));
            }
            let (ax, bit, bounds) = pass.expect("two passes");
            Field::correct_pair(field, -ax.wob, &mut torsion.field, -bit.applied_torque_nm);
            if ax.branch == Branch::Stuck {
                field.hold_bit(0.0);
            }
            let (x, v) = field.bit_state();
            if !(x.is_finite() && v.is_finite()) {
                return Err(SimError::NonFinite { time_s: t, field: FieldName::Axial });
            }
            x_bit = x;
            (ax, (bit, v_free), bounds)
        } else {
            // No axial dynamics: the bit sits on the steady helix under W = F0 - Ff (or
            // the applied WOB as it varies), and advances by n d_n per revolution of new
            // rock.
            let y_torsion = torsion.field.predict(f_drive, 0.0);
            let v_free = torsion.field.bit_velocity_at(y_torsion) + omega;
            wob = if quasi_static { f_app.max(0.0) } else { load0.max(0.0) };
            let flat = wob.min(law.flat_force);
            let ax = AxialBit { branch: Branch::Down, wob, flat, x: x_bit, depth: (wob - flat) / law.kc };
            let (fwd, back) = law.bounds(&ax);
            let bit = step_interval(&state, v_free, s, fwd, back);
            torsion.field.correct(-bit.applied_torque_nm);
            (ax, (bit, v_free), (fwd, back))
        };
        let (bit, v_free) = bit;
        let settled =
            torsion.settle(bit, v_free, t, |v, s| Some(step_interval(&state, v, s, bounds.0, bounds.1)))?;
        let bit = settled.bit;
        let (twist, twist_rate) = torsion.field.bit_state();
        let phi = frame + twist;
        if axial.is_none() && phi > surface.max_angle() {
            x_bit += law.blades * ax.depth * (phi - surface.max_angle()) / (2.0 * std::f64::consts::PI);
        }
        if !surface.cut(phi_prev, sample.bit_axial_displacement_m, phi, x_bit) {
            return Err(too_long);
        }
        phi_prev = phi;
        let ((top_twist, top_rate), pipe_torque) = torsion.top();
        sample = Sample {
            t_s: t,
            table_angle_rad: frame + top_twist,
            bit_angle_rad: phi,
            bit_speed_rad_s: twist_rate + omega,
            bit_torque_nm: bit.torque_nm,
            surface_torque_nm: pipe_torque,
            drive_speed_rad_s: top_rate + omega,
            drive_torque_nm: settled.drive_torque,
            wob_n: ax.wob,
            bit_axial_displacement_m: x_bit,
            stuck: bit.stuck(),
            depth_of_cut_m: ax.depth,
            cutting_force_n: ax.cutting(&law),
            wear_flat_force_n: ax.flat,
            hole_depth_m: surface.depth(),
            axial_stuck: ax.branch == Branch::Stuck,
            surface_wob_n: if top == AxialTop::Feed {
                axial.as_ref().map_or(0.0, |f| f.top_force() + k_top * feed * t)
            } else {
                f_app
            },
        };
        let done = record.step(k, &sample, state.stuck, settled.saturated, bit.breakaway_fraction);
        state = bit.state;
        applied_torque = bit.applied_torque_nm;
        if done {
            break;
        }
    }
    Ok(record.finish())
}
