//! The model as data: serde types whose defaults are the paper's Table 1.
//!
//! `{}` deserialises to the paper's case; any field may be overridden on its own.
//! Units are in the field names (`_m`, `_n`, `_nm`, `_rpm`, `_s`, `_pa`).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The drill string, bit, loads, damping and integrator of one run (docs/model.md sections 1-5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Model {
    /// Sections of the string, top to bottom. Default: one section of Table 1.
    pub sections: Vec<Section>,
    /// The bit: radius, extra mass and inertia, and its rock torque law (eqs 15-29).
    pub bit: Bit,
    /// The rotary table that drives the string (eq 7): its speed, and the set-point of a
    /// PI top drive.
    pub table: Table,
    /// How the top is driven: at the imposed table speed (the paper's, default) or by a
    /// PI-controlled top drive with inertia and a torque limit.
    pub top_drive: TopDrive,
    /// The applied weight on bit (eq 6).
    pub wob: Wob,
    /// Wall friction, lumped at the bit (eqs 13-14).
    pub wall: Wall,
    /// Whether the axial field is integrated.
    pub axial: Axial,
    /// Rayleigh damping ratios of the two fields.
    pub damping: Damping,
    /// Newmark-beta parameters.
    pub integrator: Integrator,
}

impl Default for Model {
    fn default() -> Self {
        Model {
            sections: vec![Section::default()],
            bit: Bit::default(),
            table: Table::default(),
            top_drive: TopDrive::default(),
            wob: Wob::default(),
            wall: Wall::default(),
            axial: Axial::default(),
            damping: Damping::default(),
            integrator: Integrator::default(),
        }
    }
}

/// One uniform section of pipe (docs/model.md section 1; Table 1 by default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Section {
    /// Length, m. Default 3000 (Table 1).
    pub length_m: f64,
    /// Outer diameter, m. Default 0.1397 (Table 1).
    pub outer_diameter_m: f64,
    /// Inner diameter, m; must be below the outer diameter. Default 0.12136 (Table 1).
    pub inner_diameter_m: f64,
    /// Density of the steel, kg/m3. Default 7850 (Table 1).
    pub density_kg_m3: f64,
    /// Young's modulus, Pa; sets the axial stiffness (eq 4). Default 210e9 (Table 1).
    pub youngs_modulus_pa: f64,
    /// Shear modulus, Pa; sets the torsional stiffness (eq 9). Default 80e9 (Table 1).
    pub shear_modulus_pa: f64,
}

impl Default for Section {
    fn default() -> Self {
        Section {
            length_m: 3000.0,
            outer_diameter_m: 0.1397,
            inner_diameter_m: 0.12136,
            density_kg_m3: 7850.0,
            youngs_modulus_pa: 210e9,
            shear_modulus_pa: 80e9,
        }
    }
}

impl Section {
    /// Cross-section area pi/4 (OD^2 - ID^2), m2.
    pub fn area_m2(&self) -> f64 {
        std::f64::consts::FRAC_PI_4 * (self.outer_diameter_m.powi(2) - self.inner_diameter_m.powi(2))
    }

    /// Polar moment of area pi/32 (OD^4 - ID^4), m4.
    pub fn polar_moment_m4(&self) -> f64 {
        std::f64::consts::PI / 32.0 * (self.outer_diameter_m.powi(4) - self.inner_diameter_m.powi(4))
    }
}

/// The bit-rock torque law (docs/model.md section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BitLaw {
    /// The paper's law (eqs 19-29): static threshold `static_torque_nm` while on bottom,
    /// kinetic torque `friction * r * Fc`.
    Threshold,
    /// Stribeck: kinetic torque `(mu_c + (mu_s - mu_c) exp(-v / v_s)) r Fc`,
    /// static threshold `mu_s r Fc`.
    Stribeck,
    /// Richard, Germay and Detournay's law: cutting on the depth of cut that the bit's
    /// own cut surface leaves one blade sector back (the state-dependent delay), plus
    /// wear-flat frictional contact; the rock face advances (docs/model.md section 3.1,
    /// parameters in `bit.rgd`).
    Rgd,
}

impl BitLaw {
    /// The fields of `bit` this law does not read (a calibration leaves them out of a
    /// model's weights; docs/model.md section 3).
    pub fn ignores(self) -> &'static [&'static str] {
        match self {
            BitLaw::Threshold => &["static_friction", "stribeck_speed_rad_s", "rgd"],
            BitLaw::Stribeck => &["static_torque_nm", "rgd"],
            BitLaw::Rgd => &["friction", "static_torque_nm", "static_friction", "stribeck_speed_rad_s"],
        }
    }
}

/// How the RGD law starts (docs/model.md section 3.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RgdStart {
    /// The bit at rest on a flat bottom in exact static equilibrium, the string unloaded
    /// (default).
    Rest,
    /// Steady drilling at the table speed: the cut surface pre-filled with the steady
    /// helix, every torsional node turning at Omega with the steady twist, the bit
    /// displaced axially by 1e-9 m (for stability studies).
    Steady,
}

/// The parameters of the RGD bit-rock law (docs/model.md section 3.1; defaults after
/// ulfjakob's AxialTorsionalDrillString and Richard, Germay and Detournay 2007).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Rgd {
    /// Number of blades n. Default 4.
    pub blades: u32,
    /// Intrinsic specific energy of the rock epsilon, Pa. Default 60e6.
    pub intrinsic_specific_energy_pa: f64,
    /// Ratio zeta of the normal to the tangential cutting force. Default 0.6.
    pub cutting_force_ratio: f64,
    /// Contact strength sigma under the wear flats, Pa. Default 60e6.
    pub contact_strength_pa: f64,
    /// Total length l of the wear flats, m. Default 1.2e-3 (a l sigma = 14.4 kN, below F0).
    pub wear_flat_length_m: f64,
    /// Friction coefficient mu of the wear flats. Default 0.6.
    pub wear_flat_friction: f64,
    /// Bit geometry number gamma (1 for a flat bit). Default 1.
    pub bit_geometry: f64,
    /// Bins M of the cut surface per blade sector. Default 2048.
    pub surface_bins: u32,
    /// "rest" (default) or "steady".
    pub start: RgdStart,
}

impl Default for Rgd {
    fn default() -> Self {
        Rgd {
            blades: 4,
            intrinsic_specific_energy_pa: 60e6,
            cutting_force_ratio: 0.6,
            contact_strength_pa: 60e6,
            wear_flat_length_m: 1.2e-3,
            wear_flat_friction: 0.6,
            bit_geometry: 1.0,
            surface_bins: 2048,
            start: RgdStart::Rest,
        }
    }
}

/// The arm r = R * arm that turns bit friction into torque (docs/model.md section 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum TorqueArm {
    /// arm = 1: the force acts at the bit radius (default).
    Radius,
    /// arm = 2/3: a flat face under uniform pressure.
    TwoThirds,
    /// arm = 2 pi: eq 20 as printed, which we read as a misprint (it puts the kinetic
    /// torque above the static threshold).
    Paper,
}

impl TorqueArm {
    /// The factor that multiplies the bit radius.
    pub fn factor(self) -> f64 {
        match self {
            TorqueArm::Radius => 1.0,
            TorqueArm::TwoThirds => 2.0 / 3.0,
            TorqueArm::Paper => 2.0 * std::f64::consts::PI,
        }
    }
}

/// The bit (docs/model.md sections 2-3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Bit {
    /// Bit radius R, m; the torque arm and the Hertz contact (eq 18). Default 0.2 (Table 1).
    pub radius_m: f64,
    /// Mass added to the bottom node, kg. Default 0.
    pub mass_kg: f64,
    /// Rotary inertia added to the bottom node, kg m2. Default 0.
    pub inertia_kg_m2: f64,
    /// Rock torque law. Default "threshold" (the paper's).
    pub law: BitLaw,
    /// Kinetic friction coefficient f (threshold law, eq 20) or mu_c (Stribeck). Default 0.5.
    pub friction: f64,
    /// Static torque threshold T_min, N m, of the threshold law (eq 21). Default 5400 (Table 1).
    pub static_torque_nm: f64,
    /// Static friction coefficient mu_s of the Stribeck law. Default 0.9 (which makes
    /// mu_s r F0 = 5400 N m, the threshold law's T_min, with Table 1).
    pub static_friction: f64,
    /// Stribeck speed v_s, rad/s. Default 1.
    pub stribeck_speed_rad_s: f64,
    /// Torque arm: "radius" (default), "two_thirds" or "paper" (2 pi, eq 20 as printed).
    pub torque_arm: TorqueArm,
    /// Hertz contact stiffness km, N/m^1.5 (eq 18). Default null: km = 1.9 E (R/8) sqrt(1/2)
    /// with E the bottom section's Young's modulus.
    pub contact_stiffness: Option<f64>,
    /// The RGD law's parameters (used with `law = "rgd"` only).
    pub rgd: Rgd,
}

impl Default for Bit {
    fn default() -> Self {
        Bit {
            radius_m: 0.2,
            mass_kg: 0.0,
            inertia_kg_m2: 0.0,
            law: BitLaw::Threshold,
            friction: 0.5,
            static_torque_nm: 5400.0,
            static_friction: 0.9,
            stribeck_speed_rad_s: 1.0,
            torque_arm: TorqueArm::Radius,
            contact_stiffness: None,
            rgd: Rgd::default(),
        }
    }
}

/// The rotary table (docs/model.md section 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Table {
    /// Table speed Omega, rpm; theta_0(t) = Omega t from t = 0. Must be > 0.
    /// Default 75 (the paper's 2.5 pi rad/s).
    pub speed_rpm: f64,
}

impl Default for Table {
    fn default() -> Self {
        Table { speed_rpm: 75.0 }
    }
}

impl Table {
    /// Table speed in rad/s.
    pub fn speed_rad_s(&self) -> f64 {
        self.speed_rpm * 2.0 * std::f64::consts::PI / 60.0
    }
}

/// How the top of the string turns (docs/model.md section 2.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DriveMode {
    /// The table turns at exactly `table.speed_rpm` whatever the string does: a
    /// perfectly reflecting top (the paper's; default).
    Imposed,
    /// A top drive of inertia `inertia_kg_m2` whose motor torque is a PI controller on
    /// the speed error, limited to `torque_limit_nm`, with the set-point
    /// `table.speed_rpm`.
    Pi,
}

/// The named PI tunings (docs/model.md section 2.1), with Z = J_p sqrt(G rho) the top
/// section's torsional impedance and J_td the drive's inertia.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Tuning {
    /// A stiff speed loop: P = 100 Z, I = 5 J_td (1/s^2 times kg m2). Default.
    Stiff,
    /// Kyllingstad and Nessjoen's soft torque: P = 4 Z, I = w_c^2 J_td with w_c the
    /// string's lowest torsional mode with the top held (so that the integral spring
    /// cancels the drive's inertia at the stick-slip frequency).
    SoftTorque,
}

/// The top drive (docs/model.md section 2.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct TopDrive {
    /// "imposed" (default: the table turns at `table.speed_rpm` exactly) or "pi".
    pub mode: DriveMode,
    /// Inertia of the drive reflected to the quill (rotor, gearbox), kg m2. Default 2000.
    pub inertia_kg_m2: f64,
    /// The tuning that sets the gains not given explicitly: "stiff" (default) or
    /// "soft_torque".
    pub tuning: Tuning,
    /// Proportional gain P, N m s/rad. Default null: the tuning's.
    pub proportional_nm_s: Option<f64>,
    /// Integral gain I, N m/rad. Default null: the tuning's.
    pub integral_nm_per_rad: Option<f64>,
    /// The motor's torque limit T_max, N m (the controller saturates at +-T_max, with
    /// anti-windup). Default 60000.
    pub torque_limit_nm: f64,
}

impl Default for TopDrive {
    fn default() -> Self {
        TopDrive {
            mode: DriveMode::Imposed,
            inertia_kg_m2: 2000.0,
            tuning: Tuning::Stiff,
            proportional_nm_s: None,
            integral_nm_per_rad: None,
            torque_limit_nm: 60000.0,
        }
    }
}

/// The applied axial force at the bit, F0 - Ff + Fmax sin(lobes Omega t) (eq 6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Wob {
    /// Static weight on bit F0, N. Default 30000 (Table 1).
    pub static_n: f64,
    /// Amplitude Fmax of the harmonic part, N. Default 15000 (Table 1).
    pub amplitude_n: f64,
    /// Lobes of the bottom-hole pattern: the WOB oscillates at lobes * Omega. Default 3
    /// (a tricone bit).
    pub lobes: u32,
}

impl Default for Wob {
    fn default() -> Self {
        Wob { static_n: 30000.0, amplitude_n: 15000.0, lobes: 3 }
    }
}

/// Wall friction lumped at the bit, Ff = mu_w M g sin(inc) (eqs 13-14, radius times force).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Wall {
    /// Wall friction coefficient mu_w. Default 0.
    pub friction: f64,
    /// Well inclination from vertical, degrees (0 to 90). Default 0 (a vertical well).
    pub inclination_deg: f64,
}

impl Default for Wall {
    fn default() -> Self {
        Wall { friction: 0.0, inclination_deg: 0.0 }
    }
}

/// The axial boundary at the top (docs/model.md section 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AxialTop {
    /// The hook is held, x_0 = 0 (the paper's; under the RGD law, a drill-off).
    Fixed,
    /// The block descends at `axial.feed_rate_m_h`, x_0 = V t; the WOB is an output.
    Feed,
    /// The top is axially free under the applied WOB (constant hook load): the rate of
    /// penetration is an output.
    Wob,
}

/// The axial field (docs/model.md section 2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Axial {
    /// Integrate the axial field. When false no axial equation is integrated and the
    /// contact force is F0 - Ff at all times ("ignoring axial vibration", the paper's
    /// Fig. 5), or the applied WOB itself with `quasi_static_wob`. Default true.
    pub enabled: bool,
    /// With `enabled` false: the rock feels the applied WOB as it varies,
    /// Fc = max(F0 - Ff + Fmax sin(lobes Omega t), 0), with no axial dynamics (the
    /// control that separates the harmonic WOB from the axial waves). Ignored when
    /// `enabled` is true. Default false.
    pub quasi_static_wob: bool,
    /// The top boundary: "fixed", "feed" or "wob". Default null: "wob" under the RGD law
    /// (the bit drills), "fixed" otherwise (the only one the Hertz contact, whose rock
    /// face does not advance, allows).
    pub top: Option<AxialTop>,
    /// The block's feed rate V with `top = "feed"`, m/h. Default 9.75 (the RGD defaults'
    /// steady rate of penetration at 30 kN and 75 rpm).
    pub feed_rate_m_h: f64,
}

impl Default for Axial {
    fn default() -> Self {
        Axial { enabled: true, quasi_static_wob: false, top: None, feed_rate_m_h: 9.75 }
    }
}

impl Axial {
    /// The top boundary in force for `law`: the one given, or the law's default.
    pub fn top_for(&self, law: BitLaw) -> AxialTop {
        self.top.unwrap_or(if law == BitLaw::Rgd { AxialTop::Wob } else { AxialTop::Fixed })
    }
}

/// Rayleigh damping ratios (docs/model.md section 4; the paper gives none).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Damping {
    /// Damping ratio of the two lowest torsional modes. Default 0.05.
    pub torsional_ratio: f64,
    /// Damping ratio of the two lowest axial modes. Default 0.05.
    pub axial_ratio: f64,
}

impl Default for Damping {
    fn default() -> Self {
        Damping { torsional_ratio: 0.05, axial_ratio: 0.05 }
    }
}

/// Newmark-beta parameters (docs/model.md section 5). The defaults are the average-acceleration
/// rule, unconditionally stable and second order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Integrator {
    /// beta. Default 0.25. Must satisfy beta >= (gamma + 1/2)^2 / 4.
    pub beta: f64,
    /// gamma. Default 0.5. Must be >= 0.5.
    pub gamma: f64,
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator { beta: 0.25, gamma: 0.5 }
    }
}

/// How long and how finely to simulate (docs/model.md sections 1, 5, 6).
///
/// With neither `duration_s` nor `skip_s` given, a run goes on until its metrics are
/// those of the state it settles into (the steady-state search of docs/model.md section
/// 6.1, set by `steady`); with either given, the window skip_s < t <= duration_s is
/// measured exactly as written (defaults 20 and 60 for the one left out).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Simulation {
    /// Simulated time, s. Default: none, the run ends when it is steady (at most
    /// `steady.max_duration_s`). Given, the run takes exactly round(duration_s / dt_s)
    /// steps and measures skip_s < t <= duration_s (skip_s 20 unless given).
    pub duration_s: Option<f64>,
    /// Time step, s. Default 1e-3.
    pub dt_s: f64,
    /// Start of the metrics window, s. Default: none (the steady-state search). Given,
    /// the window is skip_s < t <= duration_s (duration_s 60 unless given).
    pub skip_s: Option<f64>,
    /// Number of finite elements along the whole string, or "auto" (default): enough
    /// elements per wavelength of the highest forcing frequency (docs/model.md section 1.1).
    pub elements: Elements,
    /// The steady-state search: its window, tolerance and cap.
    pub steady: Steady,
}

impl Default for Simulation {
    fn default() -> Self {
        Simulation {
            duration_s: None,
            dt_s: 1e-3,
            skip_s: None,
            elements: Elements::Auto,
            steady: Steady::default(),
        }
    }
}

/// The fixed window of the paper's studies before the steady-state search: 60 s, from 20 s.
pub const FIXED_DURATION_S: f64 = 60.0;
/// The start of the fixed window when only `duration_s` is given, s.
pub const FIXED_SKIP_S: f64 = 20.0;

/// Which steps a run measures (docs/model.md section 6.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Window {
    /// skip_s < t <= duration_s, as given.
    Fixed {
        /// Start of the window, s (exclusive).
        skip_s: f64,
        /// End of the run and of the window, s.
        duration_s: f64,
    },
    /// Consecutive blocks of at least `window_s`, each of whole stick-slip cycles when
    /// the bit sticks, until two in a row agree within `tolerance`, or `max_duration_s`.
    Search(Steady),
}

impl Simulation {
    /// A fixed window: `duration_s` of simulated time at `dt_s`, measured from `skip_s`,
    /// on `elements` elements (the form of the model checks and benchmarks).
    pub fn fixed(duration_s: f64, dt_s: f64, skip_s: f64, elements: u32) -> Simulation {
        Simulation {
            duration_s: Some(duration_s),
            dt_s,
            skip_s: Some(skip_s),
            elements: Elements::Count(elements),
            steady: Steady::default(),
        }
    }

    /// The window the run measures.
    pub fn window(&self) -> Window {
        match (self.duration_s, self.skip_s) {
            (None, None) => Window::Search(self.steady),
            (duration, skip) => Window::Fixed {
                skip_s: skip.unwrap_or(FIXED_SKIP_S),
                duration_s: duration.unwrap_or(FIXED_DURATION_S),
            },
        }
    }

    /// The window in words, for reports: "20 s < t <= 60 s", or the search's rule.
    pub fn window_text(&self) -> String {
        match self.window() {
            Window::Fixed { skip_s, duration_s } => format!("{skip_s} s < t <= {duration_s} s"),
            Window::Search(s) => format!(
                "the run's steady state: the first block of at least {} s (whole stick-slip cycles) that agrees \
                 with the one before within {}, at most {} s from the start",
                s.window_s, s.tolerance, s.max_duration_s
            ),
        }
    }

    /// The longest the run may last, s: the fixed duration, or the search's cap.
    pub fn max_duration_s(&self) -> f64 {
        match self.window() {
            Window::Fixed { duration_s, .. } => duration_s,
            Window::Search(s) => s.max_duration_s,
        }
    }

    /// Number of time steps of a fixed window, or the most a search may take:
    /// round(duration / dt_s).
    pub fn steps(&self) -> u64 {
        (self.max_duration_s() / self.dt_s).round() as u64
    }

    /// The number of elements for `model`: the given count, or the rule of "auto"
    /// (docs/model.md section 1.1).
    pub fn elements_for(&self, model: &Model) -> u32 {
        match self.elements {
            Elements::Count(n) => n,
            Elements::Auto => auto_elements(model),
        }
    }
}

/// The number of elements of "auto" (docs/model.md section 1.1).
pub const AUTO_MIN_ELEMENTS: u32 = 40;
/// Elements per torsional wavelength of the highest forcing frequency under "auto".
pub const AUTO_ELEMENTS_PER_WAVELENGTH: f64 = 20.0;

/// The rule of `elements: "auto"`: at least [`AUTO_MIN_ELEMENTS`], and at least
/// [`AUTO_ELEMENTS_PER_WAVELENGTH`] elements per wavelength of the slowest wave (the
/// torsional one of the slowest section) at the highest forcing frequency: the
/// lobes' lobes Omega / 2 pi with a WOB amplitude, the blades' n Omega / 2 pi under the
/// RGD law.
pub fn auto_elements(model: &Model) -> u32 {
    let omega = model.table.speed_rad_s().abs();
    let mut f = 0.0_f64;
    if model.wob.amplitude_n > 0.0 {
        f = f.max(model.wob.lobes as f64 * omega / std::f64::consts::TAU);
    }
    if model.bit.law == BitLaw::Rgd {
        f = f.max(model.bit.rgd.blades as f64 * omega / std::f64::consts::TAU);
    }
    let length: f64 = model.sections.iter().map(|s| s.length_m).sum();
    let speed = model
        .sections
        .iter()
        .map(|s| (s.shear_modulus_pa / s.density_kg_m3).sqrt())
        .fold(f64::INFINITY, f64::min);
    let per_wave = AUTO_ELEMENTS_PER_WAVELENGTH * length * f / speed;
    let n = if per_wave.is_finite() { per_wave.ceil().min(MAX_ELEMENTS as f64) } else { 0.0 };
    (n as u32).max(AUTO_MIN_ELEMENTS).max(model.sections.len() as u32)
}

/// Most elements a string may be cut into (each holds both fields' state; beyond this a
/// run would not end in any useful time): the bound `simulation.elements` is checked
/// against, and the rule of "auto" stops at.
pub const MAX_ELEMENTS: u32 = 100_000;

/// `simulation.elements`: a count, or "auto".
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elements {
    /// This many elements along the whole string.
    Count(u32),
    /// The rule of docs/model.md section 1.1 ([`auto_elements`]).
    Auto,
}

impl std::fmt::Display for Elements {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Elements::Count(n) => write!(f, "{n}"),
            Elements::Auto => f.write_str("auto"),
        }
    }
}

impl Serialize for Elements {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Elements::Count(n) => s.serialize_u32(*n),
            Elements::Auto => s.serialize_str("auto"),
        }
    }
}

impl JsonSchema for Elements {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Elements".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "A whole number of elements, or \"auto\": enough elements per wavelength of the highest forcing frequency.",
            "anyOf": [{ "type": "integer", "format": "uint32", "minimum": 0 }, { "const": "auto" }]
        })
    }
}

impl<'de> Deserialize<'de> for Elements {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Elements;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a whole number of elements or \"auto\"")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Elements, E> {
                u32::try_from(v)
                    .map(Elements::Count)
                    .map_err(|_| E::custom(format!("{v} elements is too many")))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Elements, E> {
                Err(E::custom(format!("expected a whole number of elements or \"auto\", got {v}")))
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Elements, E> {
                Err(E::custom(format!("expected a whole number of elements or \"auto\", got {v}")))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Elements, E> {
                match v {
                    "auto" => Ok(Elements::Auto),
                    _ => Err(E::custom(format!(
                        "expected a whole number of elements or \"auto\", got \"{v}\""
                    ))),
                }
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The steady-state search (docs/model.md section 6.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Steady {
    /// The shortest block, s; a block of a run that sticks ends at a stick onset, so it
    /// holds whole cycles. Default 20.
    pub window_s: f64,
    /// How closely two consecutive blocks must agree, relative to each metric's scale
    /// (docs/model.md section 6.1). Default 0.01.
    pub tolerance: f64,
    /// The longest a run may go on, s; a run still unsettled then is reported with
    /// `steady = false`. Default 200.
    pub max_duration_s: f64,
}

impl Default for Steady {
    fn default() -> Self {
        Steady { window_s: 20.0, tolerance: 0.01, max_duration_s: 200.0 }
    }
}
