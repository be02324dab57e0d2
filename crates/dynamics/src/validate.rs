//! Rejecting impossible input before it reaches the integrator, with the field named.

use crate::model::{
    AxialTop, BitLaw, DriveMode, Elements, MAX_ELEMENTS, Model, RgdStart, Simulation, Window,
};

/// An impossible value, named by its dotted path in the model or simulation
/// (`sections.0.inner_diameter_m`, `dt_s`, ...).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct InvalidInput {
    /// Dotted path of the offending field.
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

fn check(ok: bool, path: impl Into<String>, message: impl FnOnce() -> String) -> Result<(), InvalidInput> {
    if ok { Ok(()) } else { Err(InvalidInput { path: path.into(), message: short_numbers(&message()) }) }
}

/// `message` with every number of more than 24 characters written in its shortest
/// exponent form (Rust writes -5e-324 with some 330 digits).
pub fn short_numbers(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        // A sign just before the digits belongs to the number.
        let start = if start > 0 && rest[..start].ends_with('-') { start - 1 } else { start };
        let len = rest[start..]
            .char_indices()
            .skip(1)
            .find(|&(_, c)| !(c.is_ascii_digit() || c == '.'))
            .map_or(rest.len() - start, |(i, _)| i);
        let word = &rest[start..start + len];
        out.push_str(&rest[..start]);
        match word.parse::<f64>() {
            Ok(x) if word.len() > 24 => out.push_str(&format!("{x:e}")),
            _ => out.push_str(word),
        }
        rest = &rest[start + len..];
    }
    out.push_str(rest);
    out
}

/// `x` for people: at most 12 significant digits, so that the float noise of a value
/// made by adding steps is not written (0.30000000000000004 reads 0.3), and otherwise
/// as Rust writes it shortest.
pub fn short_value(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    format!("{rounded}")
}

fn positive(value: f64, path: impl Into<String>) -> Result<(), InvalidInput> {
    check(value.is_finite() && value > 0.0, path, || format!("must be > 0, got {value}"))
}

fn non_negative(value: f64, path: impl Into<String>) -> Result<(), InvalidInput> {
    check(value.is_finite() && value >= 0.0, path, || format!("must be >= 0, got {value}"))
}

impl Model {
    /// Checks that the model describes a physical string: positive lengths, diameters,
    /// moduli and density, inner diameter below outer, non-negative friction, damping
    /// and loads, a stable Newmark rule. The first violation is returned.
    pub fn validate(&self) -> Result<(), InvalidInput> {
        check(!self.sections.is_empty(), "sections", || "must hold at least one section".into())?;
        for (i, s) in self.sections.iter().enumerate() {
            let p = |f: &str| format!("sections.{i}.{f}");
            positive(s.length_m, p("length_m"))?;
            positive(s.outer_diameter_m, p("outer_diameter_m"))?;
            non_negative(s.inner_diameter_m, p("inner_diameter_m"))?;
            check(s.inner_diameter_m < s.outer_diameter_m, p("inner_diameter_m"), || {
                format!("must be below outer_diameter_m ({}), got {}", s.outer_diameter_m, s.inner_diameter_m)
            })?;
            positive(s.density_kg_m3, p("density_kg_m3"))?;
            positive(s.youngs_modulus_pa, p("youngs_modulus_pa"))?;
            positive(s.shear_modulus_pa, p("shear_modulus_pa"))?;
        }
        let b = &self.bit;
        positive(b.radius_m, "bit.radius_m")?;
        non_negative(b.mass_kg, "bit.mass_kg")?;
        non_negative(b.inertia_kg_m2, "bit.inertia_kg_m2")?;
        non_negative(b.friction, "bit.friction")?;
        non_negative(b.static_torque_nm, "bit.static_torque_nm")?;
        non_negative(b.static_friction, "bit.static_friction")?;
        positive(b.stribeck_speed_rad_s, "bit.stribeck_speed_rad_s")?;
        if let Some(km) = b.contact_stiffness {
            positive(km, "bit.contact_stiffness")?;
        }
        let r = &b.rgd;
        check(r.blades >= 1, "bit.rgd.blades", || "must be at least 1, got 0".into())?;
        positive(r.intrinsic_specific_energy_pa, "bit.rgd.intrinsic_specific_energy_pa")?;
        positive(r.cutting_force_ratio, "bit.rgd.cutting_force_ratio")?;
        non_negative(r.contact_strength_pa, "bit.rgd.contact_strength_pa")?;
        non_negative(r.wear_flat_length_m, "bit.rgd.wear_flat_length_m")?;
        non_negative(r.wear_flat_friction, "bit.rgd.wear_flat_friction")?;
        non_negative(r.bit_geometry, "bit.rgd.bit_geometry")?;
        check(r.surface_bins >= 2 && r.surface_bins <= 1 << 24, "bit.rgd.surface_bins", || {
            format!("must be between 2 and 2^24, got {}", r.surface_bins)
        })?;
        let top = self.axial.top_for(b.law);
        check(b.law == BitLaw::Rgd || top == AxialTop::Fixed, "axial.top", || {
            format!(
                "`{}` needs bit.law = \"rgd\": the Hertz contact's rock face does not advance, so only \"fixed\" is allowed",
                match top {
                    AxialTop::Feed => "feed",
                    _ => "wob",
                }
            )
        })?;
        non_negative(self.axial.feed_rate_m_h, "axial.feed_rate_m_h")?;
        if b.law == BitLaw::Rgd && r.start == RgdStart::Steady {
            check(!self.axial.enabled || top != AxialTop::Fixed, "bit.rgd.start", || {
                "a steady start needs axial.top \"feed\" or \"wob\" (a fixed top cannot drill steadily)"
                    .into()
            })?;
            // The soft-torque tuning's I is w_c^2 J_td, the stiff one's 5 J_td: zero only
            // with no drive inertia.
            let d = &self.top_drive;
            let integral = d.integral_nm_per_rad.unwrap_or(d.inertia_kg_m2);
            check(d.mode != DriveMode::Pi || integral > 0.0, "bit.rgd.start", || {
                "a steady start with a PI drive needs an integral gain above 0 (a P drive turns below its set-point)"
                    .into()
            })?;
        }
        positive(self.table.speed_rpm, "table.speed_rpm")?;
        let d = &self.top_drive;
        non_negative(d.inertia_kg_m2, "top_drive.inertia_kg_m2")?;
        if let Some(p) = d.proportional_nm_s {
            non_negative(p, "top_drive.proportional_nm_s")?;
        }
        if let Some(i) = d.integral_nm_per_rad {
            non_negative(i, "top_drive.integral_nm_per_rad")?;
        }
        positive(d.torque_limit_nm, "top_drive.torque_limit_nm")?;
        non_negative(self.wob.static_n, "wob.static_n")?;
        non_negative(self.wob.amplitude_n, "wob.amplitude_n")?;
        non_negative(self.wall.friction, "wall.friction")?;
        let inc = self.wall.inclination_deg;
        check(inc.is_finite() && (0.0..=90.0).contains(&inc), "wall.inclination_deg", || {
            format!("must be between 0 and 90, got {inc}")
        })?;
        non_negative(self.damping.torsional_ratio, "damping.torsional_ratio")?;
        non_negative(self.damping.axial_ratio, "damping.axial_ratio")?;
        let (beta, gamma) = (self.integrator.beta, self.integrator.gamma);
        check(gamma.is_finite() && gamma >= 0.5, "integrator.gamma", || {
            format!("must be >= 0.5 (below it Newmark-beta amplifies), got {gamma}")
        })?;
        let min_beta = (gamma + 0.5).powi(2) / 4.0;
        check(beta.is_finite() && beta >= min_beta, "integrator.beta", || {
            format!("must be >= (gamma + 1/2)^2 / 4 = {min_beta} for unconditional stability, got {beta}")
        })?;
        Ok(())
    }
}

impl Simulation {
    /// Checks a positive dt; a fixed window with a positive duration and a non-negative
    /// skip below it that leaves at least one step; or a search with a positive window,
    /// tolerance and cap; and at least one element when a count is given.
    pub fn validate(&self) -> Result<(), InvalidInput> {
        positive(self.dt_s, "dt_s")?;
        match self.window() {
            Window::Fixed { skip_s, duration_s } => {
                positive(duration_s, "duration_s")?;
                non_negative(skip_s, "skip_s")?;
                check(skip_s < duration_s, "skip_s", || {
                    format!("must be below duration_s ({duration_s}), got {skip_s}")
                })?;
                check(self.dt_s <= duration_s - skip_s, "dt_s", || {
                    format!(
                        "must not exceed the metrics window duration_s - skip_s ({}), got {}",
                        duration_s - skip_s,
                        self.dt_s
                    )
                })?;
            }
            Window::Search(steady) => {
                positive(steady.window_s, "steady.window_s")?;
                positive(steady.tolerance, "steady.tolerance")?;
                positive(steady.max_duration_s, "steady.max_duration_s")?;
                check(steady.window_s <= steady.max_duration_s, "steady.window_s", || {
                    format!(
                        "must not exceed steady.max_duration_s ({}), got {}",
                        steady.max_duration_s, steady.window_s
                    )
                })?;
                check(self.dt_s <= steady.window_s, "dt_s", || {
                    format!("must not exceed steady.window_s ({}), got {}", steady.window_s, self.dt_s)
                })?;
            }
        }
        check(self.steps() <= 1 << 40, "dt_s", || {
            format!("gives {} steps; at most 2^40 are allowed", self.steps())
        })?;
        if let Elements::Count(n) = self.elements {
            check(n >= 1, "elements", || "must be at least 1, got 0".into())?;
            check(n <= MAX_ELEMENTS, "elements", || format!("must be at most {MAX_ELEMENTS}, got {n}"))?;
        }
        Ok(())
    }

    /// Checks the simulation against a model: every section needs at least one element.
    pub fn validate_for(&self, model: &Model) -> Result<(), InvalidInput> {
        self.validate()?;
        let n = self.elements_for(model);
        check(n as usize >= model.sections.len(), "elements", || {
            format!("must be at least the number of sections ({}), got {n}", model.sections.len())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_for_people_leave_the_float_noise_out() {
        assert_eq!(short_value(0.1 + 0.2), "0.3");
        assert_eq!(short_value(0.6250000000000001), "0.625");
        assert_eq!(short_value(60000.0), "60000");
        assert_eq!(short_value(1.0 / 3.0), "0.333333333333");
        assert_eq!(short_value(f64::NAN), "NaN");
    }

    #[test]
    fn table_1_is_valid() {
        Model::default().validate().unwrap();
        Simulation::default().validate_for(&Model::default()).unwrap();
    }

    #[test]
    fn inner_diameter_not_below_outer_is_named() {
        let mut m = Model::default();
        m.sections[0].inner_diameter_m = 0.2;
        let e = m.validate().unwrap_err();
        assert_eq!(e.path, "sections.0.inner_diameter_m");
        assert!(e.message.contains("below outer_diameter_m"), "{e}");
    }

    #[test]
    fn each_impossible_value_is_refused() {
        type Change = Box<dyn Fn(&mut Model)>;
        let cases: Vec<(&str, Change)> = vec![
            ("sections.0.length_m", Box::new(|m| m.sections[0].length_m = 0.0)),
            ("sections.0.youngs_modulus_pa", Box::new(|m| m.sections[0].youngs_modulus_pa = -1.0)),
            ("sections.0.shear_modulus_pa", Box::new(|m| m.sections[0].shear_modulus_pa = 0.0)),
            ("sections.0.density_kg_m3", Box::new(|m| m.sections[0].density_kg_m3 = 0.0)),
            ("bit.radius_m", Box::new(|m| m.bit.radius_m = 0.0)),
            ("bit.friction", Box::new(|m| m.bit.friction = -0.1)),
            ("damping.axial_ratio", Box::new(|m| m.damping.axial_ratio = -0.01)),
            ("table.speed_rpm", Box::new(|m| m.table.speed_rpm = f64::NAN)),
            ("integrator.beta", Box::new(|m| m.integrator.beta = 0.1)),
            ("top_drive.inertia_kg_m2", Box::new(|m| m.top_drive.inertia_kg_m2 = -1.0)),
            ("top_drive.proportional_nm_s", Box::new(|m| m.top_drive.proportional_nm_s = Some(f64::NAN))),
            ("top_drive.integral_nm_per_rad", Box::new(|m| m.top_drive.integral_nm_per_rad = Some(-2.0))),
            ("top_drive.torque_limit_nm", Box::new(|m| m.top_drive.torque_limit_nm = 0.0)),
            ("axial.top", Box::new(|m| m.axial.top = Some(AxialTop::Feed))),
            (
                "bit.rgd.start",
                Box::new(|m| {
                    m.bit.law = BitLaw::Rgd;
                    m.bit.rgd.start = RgdStart::Steady;
                    m.axial.top = Some(AxialTop::Fixed);
                }),
            ),
            (
                "bit.rgd.start",
                Box::new(|m| {
                    m.bit.law = BitLaw::Rgd;
                    m.bit.rgd.start = RgdStart::Steady;
                    m.top_drive.mode = DriveMode::Pi;
                    m.top_drive.integral_nm_per_rad = Some(0.0);
                }),
            ),
            ("sections", Box::new(|m| m.sections.clear())),
        ];
        for (path, change) in cases {
            let mut m = Model::default();
            change(&mut m);
            assert_eq!(m.validate().unwrap_err().path, path);
        }
    }

    #[test]
    fn simulation_limits_are_named() {
        let bad = |f: fn(&mut Simulation)| {
            let mut s = Simulation::default();
            f(&mut s);
            s.validate_for(&Model::default()).unwrap_err().path
        };
        assert_eq!(bad(|s| s.dt_s = 0.0), "dt_s");
        assert_eq!(bad(|s| s.duration_s = Some(-1.0)), "duration_s");
        assert_eq!(bad(|s| s.skip_s = Some(60.0)), "skip_s");
        assert_eq!(bad(|s| s.duration_s = Some(10.0)), "skip_s");
        assert_eq!(bad(|s| s.elements = Elements::Count(0)), "elements");
        assert_eq!(bad(|s| s.steady.window_s = 0.0), "steady.window_s");
        assert_eq!(bad(|s| s.steady.tolerance = -1.0), "steady.tolerance");
        assert_eq!(bad(|s| s.steady.max_duration_s = 10.0), "steady.window_s");
    }
}

#[cfg(test)]
mod short_number_tests {
    use super::*;

    /// Issue 28: -5e-324 was printed with some 330 digits.
    #[test]
    fn long_numbers_are_written_short_and_others_left_alone() {
        let long = format!("must be >= 0, got {}", -5e-324f64);
        assert!(long.len() > 300);
        assert_eq!(short_numbers(&long), "must be >= 0, got -5e-324");
        assert_eq!(short_numbers(&format!("got {}", 1e300f64)), "got 1e300");
        let plain = "sections.0: must be between 2 and 2^24, got 1.5 (30000 N, -3)";
        assert_eq!(short_numbers(plain), plain);
        let e = Model {
            bit: crate::model::Bit { friction: -5e-324, ..Default::default() },
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.to_string(), "bit.friction: must be >= 0, got -5e-324");
    }
}
