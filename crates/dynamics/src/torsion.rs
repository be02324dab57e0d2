//! The torsional field with its drive (docs/model.md sections 2.1, 5.1, 5.5): set-up in
//! the twist, the drive's load, and the completion of a step once the bit law has
//! spoken (the torque limit, the stuck bit held, the breakaway's acceleration).

use crate::bit::BitStep;
use crate::chain::{Chain, Discretisation};
use crate::drive::{self, PiDrive};
use crate::error::{FieldName, SimError};
use crate::modal::Rayleigh;
use crate::model::{DriveMode, Model};
use crate::newmark::{Field, Newmark, Nodes};
use crate::solver::LinearSolver;

/// The torsional field with its drive, and what the step needs of them.
#[derive(Clone)]
pub struct Torsion<S> {
    /// The field, integrated in the twist phi = theta - Omega t. With a PI drive its
    /// node 0 is the drive.
    pub field: Field<S>,
    /// The chain the field was assembled from (with a PI drive, the drive as node 0).
    pub chain: Chain,
    /// The drive and the bit's constants: what completes a step on any field of this
    /// string, the run's own or a lane of samples stepped together.
    pub drive: Drive,
}

/// The drive of a torsional field (the imposed table or the PI drive) and the bit's
/// constants in it: what completes a step once the bit law has spoken, on the field's
/// [`Nodes`].
#[derive(Clone)]
pub struct Drive {
    /// The PI drive (`None`: the table turns at Omega exactly).
    pub pi: Option<PiDrive>,
    /// alpha j_0 Omega: the drag of the half element the table turns (its share of the
    /// drive torque when the speed is imposed).
    table_drag: f64,
    /// alpha j_0, the table's drag per unit speed.
    drag_per_speed: f64,
    /// The bit's speed per unit bit torque, s = a1 w_n.
    pub compliance: f64,
    /// The bit node's inertia, kg m2.
    bit_inertia: f64,
    /// Omega, rad/s.
    pub omega: f64,
}

/// The end of a torsional step.
#[derive(Clone, Copy, Debug)]
pub struct Settled {
    /// The bit's step as it stands (redone if the drive saturated).
    pub bit: BitStep,
    /// The drive torque, N m.
    pub drive_torque: f64,
    /// Whether the motor was at its limit.
    pub saturated: bool,
}

impl<S: LinearSolver> Torsion<S> {
    /// Assembles and factors the torsional field of `model` (with node 0 the drive in
    /// `pi` mode), with Rayleigh damping from the string's modes with the top held.
    pub fn new(model: &Model, d: &Discretisation, nm: Newmark) -> Result<Torsion<S>, SimError> {
        let omega = model.table.speed_rad_s();
        let damping = Rayleigh::for_chain(&d.torsion, model.damping.torsional_ratio);
        let factor = |source| SimError::Factor { field: FieldName::Torsional, source };
        let (mut field, pi, chain) = match model.top_drive.mode {
            DriveMode::Imposed => {
                (Field::<S>::new(&d.torsion, damping, nm).map_err(factor)?, None, d.torsion.clone())
            }
            DriveMode::Pi => {
                let j_td = model.top_drive.inertia_kg_m2;
                let gains = drive::gains(model, &d.torsion);
                let chain = drive::chain_with_drive(d, j_td, gains);
                let c_top = drive::top_damping(damping, j_td, gains);
                let mut field = Field::<S>::with_top_damping(&chain, damping, nm, c_top).map_err(factor)?;
                let (w_top_0, coupling) = field.solve_top_response();
                let drag_back = damping.alpha * j_td * omega;
                let pi =
                    PiDrive::new(gains, model.top_drive.torque_limit_nm, drag_back, nm.a1, w_top_0, coupling);
                (field, Some(pi), chain)
            }
        };
        // The rigid rotation is free of stiffness force, and the drive's damping share
        // cancels its stiffness-proportional damping, so what is left of it is the
        // mass-proportional damping -alpha Omega m_i on every node.
        field.set_body_load(-field.rayleigh().alpha * omega);
        let compliance = field.bit_velocity_compliance();
        let drive = Drive {
            pi,
            table_drag: damping.alpha * d.top_inertia_kg_m2 * omega,
            drag_per_speed: damping.alpha * d.top_inertia_kg_m2,
            compliance,
            bit_inertia: *d.torsion.mass.last().expect("at least one element"),
            omega,
        };
        Ok(Torsion { field, chain, drive })
    }

    /// This field as [`Torsion::new`] builds it for the same string turned at `omega`
    /// (rad/s) by the imposed table: the factor, modes and bit response shared, the body
    /// load and the table's drag of that speed. (Samples in lanes set up this way.)
    pub fn at_speed(&self, omega: f64) -> Torsion<S>
    where
        S: Clone,
    {
        assert!(self.drive.pi.is_none(), "a PI drive's torsion is set up for its own model");
        let mut t = self.clone();
        t.field.set_body_load(-t.field.rayleigh().alpha * omega);
        t.drive.table_drag = t.drive.drag_per_speed * omega;
        t.drive.omega = omega;
        t
    }

    /// At rest with the bit stuck (theta' = 0, so phi' = -Omega); the table, or the
    /// drive with no error, already turns at Omega.
    pub fn start_at_rest(&mut self) {
        self.field.set_velocity(-self.drive.omega);
        if let Some(drive) = &self.drive.pi {
            self.field.set_top_velocity(0.0);
            self.field.set_consistent_acceleration(drive.load(), 0.0);
        } else {
            self.field.set_consistent_acceleration(0.0, 0.0);
        }
        self.field.hold_bit(-self.drive.omega);
    }

    /// The drive's load on node 0 for the next step (0 when the speed is imposed).
    #[inline]
    pub fn load(&self) -> f64 {
        self.drive.load()
    }

    /// [`Drive::torque`] of the run's own field.
    #[inline]
    pub fn drive_torque(&self) -> f64 {
        self.drive.torque(&self.field)
    }

    /// [`Drive::settle`] on the run's own field.
    #[inline]
    pub fn settle(
        &mut self,
        bit: BitStep,
        v_free: f64,
        time_s: f64,
        redo: impl FnOnce(f64, f64) -> Option<BitStep>,
    ) -> Result<Settled, SimError> {
        self.drive.settle(&mut self.field, bit, v_free, time_s, redo)
    }

    /// [`Drive::top`] of the run's own field.
    #[inline]
    pub fn top(&self) -> ((f64, f64), f64) {
        self.drive.top(&self.field)
    }
}

impl Drive {
    /// The drive's load on node 0 for the next step (0 when the speed is imposed).
    #[inline]
    pub fn load(&self) -> f64 {
        self.pi.as_ref().map_or(0.0, PiDrive::load)
    }

    /// The drive torque of a state with no drive saturation to resolve: the PI motor's,
    /// or the table's when imposed.
    #[inline]
    pub fn torque(&self, field: &impl Nodes) -> f64 {
        match &self.pi {
            Some(drive) => {
                let (u0, v0) = field.top_state();
                drive.torque(u0, v0).clamp(-drive.torque_limit, drive.torque_limit)
            }
            None => field.top_reaction() + self.table_drag,
        }
    }

    /// Completes a step on `field` that the bit law took as `bit` with free speed
    /// `v_free`: the drive torque, and beyond the limit the step again with the motor at
    /// the limit (`redo` is the bit law for a free speed and compliance, docs/model.md
    /// section 5.5); then a stuck bit is held and a breakaway's acceleration reset.
    #[inline]
    pub fn settle(
        &mut self,
        field: &mut impl Nodes,
        mut bit: BitStep,
        v_free: f64,
        time_s: f64,
        redo: impl FnOnce(f64, f64) -> Option<BitStep>,
    ) -> Result<Settled, SimError> {
        let (drive_torque, saturated) = match self.pi.as_mut() {
            Some(drive) => {
                let (u0, v0) = field.top_state();
                let torque = drive.torque(u0, v0);
                if torque.abs() > drive.torque_limit {
                    let (held, step) = saturate(drive, field, (torque, &bit), v_free, self.compliance, redo);
                    bit = step.ok_or(SimError::ScalarSolve { time_s, field: FieldName::Torsional })?;
                    (held, true)
                } else {
                    (torque, false)
                }
            }
            None => (field.top_reaction() + self.table_drag, false),
        };
        if bit.stuck() {
            field.hold_bit(-self.omega);
        } else if bit.breakaway_fraction.is_some() {
            // The acceleration from the equation of motion with the physical torque.
            field.add_bit_acceleration((bit.applied_torque_nm - bit.torque_nm) / self.bit_inertia);
        }
        let (twist, twist_rate) = field.bit_state();
        if !(twist.is_finite() && twist_rate.is_finite()) {
            return Err(SimError::NonFinite { time_s, field: FieldName::Torsional });
        }
        Ok(Settled { bit, drive_torque, saturated })
    }

    /// The drive's twist and twist rate (0, 0 when imposed), and the pipe torque in the
    /// top string element.
    #[inline]
    pub fn top(&self, field: &impl Nodes) -> ((f64, f64), f64) {
        match self.pi {
            Some(_) => (field.top_state(), field.top_element_force()),
            None => ((0.0, 0.0), field.top_force()),
        }
    }
}

/// Completes a step whose drive torque came out beyond the limit (docs/model.md section
/// 5.5): the bit's equation again with the saturated drive's free speed and compliance,
/// the correction at node 0 added to the step, and the anti-windup. `unsaturated` is the
/// controller's torque and the bit step of the step as it was. Returns the torque held
/// and the new bit step (`None`: the bit's equation failed). Cold: most steps of most
/// runs never reach the limit, and keeping it out of line keeps the step loop tight.
#[cold]
#[inline(never)]
fn saturate(
    drive: &mut PiDrive,
    field: &mut impl Nodes,
    unsaturated: (f64, &BitStep),
    v_free: f64,
    s: f64,
    redo: impl FnOnce(f64, f64) -> Option<BitStep>,
) -> (f64, Option<BitStep>) {
    let (torque, bit) = unsaturated;
    let g_bit = -bit.applied_torque_nm;
    let sat = drive.saturated(torque, g_bit, v_free, s);
    let Some(step) = redo(sat.v_free, sat.compliance) else { return (sat.torque_nm, None) };
    let g_new = -step.applied_torque_nm;
    field.add_response(drive.correction(&sat, g_new), g_new - g_bit);
    let (u0, v0) = field.top_state();
    drive.hold_at(sat.torque_nm, u0, v0);
    (sat.torque_nm, Some(step))
}
