//! A run with the Hertz contact and a fixed rock face (the threshold and Stribeck laws,
//! docs/model.md sections 2-5): its set-up, the pieces of a step that act at the bit,
//! and the scalar step loop. The lanes of `lanes` run the same pieces over shared passes.

use crate::bit::{BitState, BitStep, Contact, RockTorque};
use crate::chain::Discretisation;
use crate::error::{FieldName, SimError};
use crate::loads::{AppliedWob, axial_static, wall_friction};
use crate::metrics::Run;
use crate::metrics::Sample;
use crate::modal::Rayleigh;
use crate::model::Model;
use crate::newmark::{Field, Newmark};
use crate::setup::Setup;
use crate::sine::Sines;
use crate::solver::LinearSolver;
use crate::torsion::Torsion;
use crate::window::Recorder;

/// The axial field of `model` assembled and factored, at rest (`None`: not integrated).
pub(crate) fn axial_field<S: LinearSolver>(
    model: &Model,
    d: &Discretisation,
    nm: Newmark,
) -> Result<Option<Field<S>>, SimError> {
    if !model.axial.enabled {
        return Ok(None);
    }
    let damping = Rayleigh::for_chain(&d.axial, model.damping.axial_ratio);
    Field::new(&d.axial, damping, nm)
        .map(Some)
        .map_err(|source| SimError::Factor { field: FieldName::Axial, source })
}

/// The bit on the rock: the Hertz contact, the bit's axial compliance through the
/// chain, and the contact's state at the end of the last step.
pub(crate) struct BitContact {
    contact: Contact,
    /// The axial field's bit compliance w_bit (0 without the axial field).
    w: f64,
    /// The contact force, N.
    pub fc: f64,
    /// The bit's axial displacement, m.
    pub x_bit: f64,
    /// sqrt(max(x_bit, 0)), the root the contact's equation is solved in, at the end
    /// of the last step and of the step before.
    root: f64,
    root_before: f64,
}

impl BitContact {
    /// The axial bit equation of a step whose forward pass leaves the bit at `x_lin`
    /// without the contact force: the new displacement and contact force. `corrected`
    /// gives the bit's displacement and velocity once corrected by a bit force, checked
    /// finite before torsion takes the contact force.
    #[inline]
    pub fn step(
        &mut self,
        t: f64,
        x_lin: f64,
        corrected: impl Fn(f64) -> (f64, f64),
    ) -> Result<(), SimError> {
        let root = self
            .contact
            .solve_step(x_lin, self.w, self.guess())
            .ok_or(SimError::ScalarSolve { time_s: t, field: FieldName::Axial })?;
        self.settle(t, root, corrected)
    }

    /// The start of the next step's contact solve: the root extrapolated from the last
    /// two steps.
    #[inline]
    pub fn guess(&self) -> f64 {
        2.0 * self.root - self.root_before
    }

    /// The contact's c = w km, what [`crate::bit::solve_steps`] takes.
    #[inline]
    pub fn compliance_stiffness(&self) -> f64 {
        self.contact.coefficient(self.w)
    }

    /// [`BitContact::step`] with its root (x, s) found: the contact force and the check.
    #[inline]
    pub fn settle(
        &mut self,
        t: f64,
        root: (f64, f64),
        corrected: impl Fn(f64) -> (f64, f64),
    ) -> Result<(), SimError> {
        self.root_before = self.root;
        (self.x_bit, self.root) = root;
        self.fc = self.contact.force_at(root);
        let (x, v) = corrected(-self.fc * self.w);
        if !(x.is_finite() && v.is_finite()) {
            return Err(SimError::NonFinite { time_s: t, field: FieldName::Axial });
        }
        Ok(())
    }
}

/// One run's state at the bit and what its steps need, with its two fields.
pub(crate) struct Hertz<S> {
    pub at_bit: BitContact,
    pub rock: RockTorque,
    pub omega: f64,
    pub wob: AppliedWob,
    /// The axial field (`None`: not integrated).
    pub axial: Option<Field<S>>,
    /// The torsional field with its drive.
    pub torsion: Torsion<S>,
    quasi_static: bool,
    /// The bit's stick/slip state at the end of the last step.
    pub state: BitState,
    pub record: Recorder,
}

impl<S: LinearSolver> Hertz<S> {
    /// Set-up: loads, the axial factor, the static state, the torsion at rest.
    pub fn new(setup: &Setup, torsion: Torsion<S>) -> Result<Hertz<S>, SimError> {
        Hertz::with_fields(setup, torsion, axial_field(setup.model, setup.d, setup.nm)?)
    }

    /// [`Hertz::new`] with the fields already assembled and factored (fresh, as
    /// `Field::new` and `Torsion::new` leave them): the static state and the rest.
    pub fn with_fields(
        setup: &Setup,
        mut torsion: Torsion<S>,
        mut axial: Option<Field<S>>,
    ) -> Result<Hertz<S>, SimError> {
        let Setup { model, sim, every, d, .. } = *setup;
        let contact = Contact::of(model);
        let (ff, tw) = wall_friction(model, d.string_mass_kg);
        let rock = RockTorque::of(model, tw);
        let omega = model.table.speed_rad_s();
        let wob = AppliedWob::of(model, ff);
        let load0 = wob.load0;
        let static_state = axial_static(d, &contact, load0)
            .ok_or(SimError::ScalarSolve { time_s: 0.0, field: FieldName::Axial })?;
        let x_bit = *static_state.displacement_m.last().expect("at least one element");
        if let Some(field) = axial.as_mut() {
            field.set_displacement(&static_state.displacement_m);
            field.set_consistent_acceleration(0.0, load0 - static_state.contact_force_n);
        }
        torsion.start_at_rest();
        let w_axial = axial.as_ref().map_or(0.0, |f| f.bit_compliance());
        // With the axial field off the rock feels F0 - Ff at all times, or the applied
        // WOB as it varies (quasi-static).
        let quasi_static = axial.is_none() && model.axial.quasi_static_wob;
        let fc = if axial.is_some() { static_state.contact_force_n } else { load0.max(0.0) };
        let state = rock.at_rest(fc);
        let start = Sample {
            drive_torque_nm: torsion.drive_torque(),
            wob_n: fc,
            bit_axial_displacement_m: x_bit,
            surface_wob_n: load0,
            ..Sample::at_rest(omega)
        };
        let record = Recorder::new(sim, every, omega, None, &start);
        let root = x_bit.max(0.0).sqrt();
        Ok(Hertz {
            at_bit: BitContact { contact, w: w_axial, fc, x_bit, root, root_before: root },
            rock,
            omega,
            wob,
            axial,
            torsion,
            quasi_static,
            state,
            record,
        })
    }

    /// With the axial field off: the contact force at applied WOB `f_app` (quasi-static)
    /// or F0 - Ff.
    #[inline]
    pub fn no_axial(&mut self, f_app: f64) {
        if self.quasi_static {
            self.at_bit.fc = f_app.max(0.0);
        }
    }

    /// The bit law for a step whose bit turns at `v_free` with no rock torque.
    #[inline]
    pub fn bit(&self, t: f64, v_free: f64) -> Result<BitStep, SimError> {
        self.rock
            .step(&self.state, v_free, self.torsion.drive.compliance, self.at_bit.fc)
            .ok_or(SimError::ScalarSolve { time_s: t, field: FieldName::Torsional })
    }

    /// [`Hertz::bit`] written into `bit` in place (the lanes' loop keeps one for each
    /// lane); false where the law's equation cannot be solved.
    #[inline(always)]
    pub fn bit_into(&self, v_free: f64, bit: &mut BitStep) -> bool {
        match self.rock.step(&self.state, v_free, self.torsion.drive.compliance, self.at_bit.fc) {
            Some(b) => {
                *bit = b;
                true
            }
            None => false,
        }
    }

    /// The sample of a finished step: t, the bit's twist and its rate, the drive's twist
    /// and rate with the pipe torque, the drive torque, the bit's step and the applied WOB.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn sample(
        &self,
        t: f64,
        bit_twist: (f64, f64),
        top: ((f64, f64), f64),
        drive_torque: f64,
        bit: &BitStep,
        f_app: f64,
    ) -> Sample {
        let frame = self.omega * t;
        let ((top, top_rate), pipe_torque) = top;
        Sample {
            t_s: t,
            table_angle_rad: frame + top,
            bit_angle_rad: frame + bit_twist.0,
            bit_speed_rad_s: bit_twist.1 + self.omega,
            bit_torque_nm: bit.torque_nm,
            surface_torque_nm: pipe_torque,
            drive_speed_rad_s: top_rate + self.omega,
            drive_torque_nm: drive_torque,
            wob_n: self.at_bit.fc,
            bit_axial_displacement_m: self.at_bit.x_bit,
            stuck: bit.stuck(),
            surface_wob_n: f_app,
            ..Sample::at_rest(self.omega)
        }
    }
}

/// The scalar step loop.
pub(crate) fn run<S: LinearSolver>(setup: &Setup, torsion: Torsion<S>) -> Result<Run, SimError> {
    let sim = setup.sim;
    let mut h = Hertz::new(setup, torsion)?;
    let omega = h.omega;
    let mut sines = Sines::<1>::new([h.wob.harmonic()], sim.dt_s);
    for k in 1..=sim.steps() {
        let t = k as f64 * sim.dt_s;
        // Every load at t + dt. The two linear solves are independent and run together;
        // then the axial field's bit first, and torsion with the new contact force.
        let f_drive = h.torsion.load();
        let f_app = h.wob.with_sine(sines.at(k)[0]);
        let y_torsion = if let Some(field) = h.axial.as_mut() {
            let (y_axial, y_torsion) =
                Field::predict_pair(field, (0.0, f_app), &mut h.torsion.field, (f_drive, 0.0));
            let field = &*field;
            h.at_bit.step(t, field.bit_displacement_at(y_axial), |g| {
                let y_bit = y_axial + g;
                (field.bit_displacement_at(y_bit), field.bit_velocity_at(y_bit))
            })?;
            y_torsion
        } else {
            h.no_axial(f_app);
            h.torsion.field.predict(f_drive, 0.0)
        };
        // The bit law works on the bit's own speed, theta' = phi' + Omega.
        let v_free = h.torsion.field.bit_velocity_at(y_torsion) + omega;
        let bit = h.bit(t, v_free)?;
        match h.axial.as_mut() {
            Some(field) => {
                Field::correct_pair(field, -h.at_bit.fc, &mut h.torsion.field, -bit.applied_torque_nm)
            }
            None => h.torsion.field.correct(-bit.applied_torque_nm),
        }
        let Hertz { rock, state, at_bit, torsion, .. } = &mut h;
        let settled = torsion.settle(bit, v_free, t, |v, s| rock.step(state, v, s, at_bit.fc))?;
        let bit = settled.bit;
        let sample =
            h.sample(t, h.torsion.field.bit_state(), h.torsion.top(), settled.drive_torque, &bit, f_app);
        let done = h.record.step(k, &sample, h.state.stuck, settled.saturated, bit.breakaway_fraction);
        h.state = bit.state;
        if done {
            break;
        }
    }
    Ok(h.record.finish())
}
