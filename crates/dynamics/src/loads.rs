//! The loads on the string that a run's set-up and step take: gravity's wall friction
//! (eq 13), the applied WOB at the bit (eq 6) and the static axial state under it
//! (docs/model.md section 5).

use crate::bit::Contact;
use crate::chain::Discretisation;
use crate::model::Model;

/// Standard gravity, m/s2 (for the wall friction, eq 13).
pub const GRAVITY_M_S2: f64 = 9.80665;

/// The static axial state under F0 - Ff (docs/model.md section 5): every element carries
/// P = F0 - Ff - Fc, x_i = P sum_{e<=i} 1/ka_e, and F0 - Ff = km x_n^(3/2) + k_eq x_n.
#[derive(Clone, Debug, PartialEq)]
pub struct AxialStatic {
    /// Displacement of every free node, m (downward positive).
    pub displacement_m: Vec<f64>,
    /// Force carried by every element, N.
    pub element_force_n: f64,
    /// Contact force at the bit, N.
    pub contact_force_n: f64,
}

/// Solves the static axial state of a discretised string under `load` = F0 - Ff.
pub fn axial_static(d: &Discretisation, contact: &Contact, load: f64) -> Option<AxialStatic> {
    let k_eq = d.axial.series_stiffness();
    let x_bit = contact.solve_static(load, k_eq)?;
    let fc = contact.force(x_bit);
    let p = load - fc;
    let mut flexibility = 0.0;
    let displacement_m = d
        .axial
        .stiffness
        .iter()
        .map(|k| {
            flexibility += 1.0 / k;
            p * flexibility
        })
        .collect();
    Some(AxialStatic { displacement_m, element_force_n: p, contact_force_n: fc })
}

/// The wall friction force Ff = mu_w M g sin(inc), N, and its torque Ff OD_bottom / 2, N m.
pub fn wall_friction(model: &Model, string_mass_kg: f64) -> (f64, f64) {
    let ff =
        model.wall.friction * string_mass_kg * GRAVITY_M_S2 * model.wall.inclination_deg.to_radians().sin();
    let od = model.sections.last().map_or(0.0, |s| s.outer_diameter_m);
    (ff, ff * od / 2.0)
}

/// The applied axial force at the bit, F0 - Ff + Fmax sin(lobes Omega t) (eq 6).
#[derive(Clone, Copy, Debug)]
pub(crate) struct AppliedWob {
    /// F0 - Ff, N.
    pub load0: f64,
    fmax: f64,
    lobes: f64,
    omega: f64,
}

impl AppliedWob {
    /// The applied WOB of `model` with wall friction `ff`.
    pub fn of(model: &Model, ff: f64) -> AppliedWob {
        AppliedWob {
            load0: model.wob.static_n - ff,
            fmax: model.wob.amplitude_n,
            lobes: model.wob.lobes as f64,
            omega: model.table.speed_rad_s(),
        }
    }

    /// lobes Omega t, the phase of the harmonic at time `t`.
    #[inline(always)]
    pub fn phase(&self, t: f64) -> f64 {
        self.rate() * t
    }

    /// lobes Omega, the rate of the harmonic's phase.
    #[inline(always)]
    pub fn rate(&self) -> f64 {
        self.lobes * self.omega
    }

    /// [`AppliedWob::rate`] where the harmonic has an amplitude, what
    /// [`crate::sine::Sines`] takes; `None` without one, where the sine is not needed
    /// (F0 - Ff + 0 sin(x) is F0 - Ff).
    #[inline]
    pub fn harmonic(&self) -> Option<f64> {
        (self.fmax != 0.0).then(|| self.rate())
    }

    /// The force with the harmonic's sine `sine` (of [`AppliedWob::phase`]), N.
    #[inline(always)]
    pub fn with_sine(&self, sine: f64) -> f64 {
        self.load0 + self.fmax * sine
    }
}
