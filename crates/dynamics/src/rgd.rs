//! The Richard-Germay-Detournay bit-rock law (docs/model.md section 3.1): cutting on
//! the depth of cut the bit's own cut surface leaves one blade sector back, wear-flat
//! contact set-valued in the bit's axial speed, and the surface buffer that holds the
//! cut surface against the bit angle.
//!
//! With a the bit radius, n blades and d_n the depth of cut per blade (d = n d_n per
//! revolution): cutting W_c = a zeta epsilon d, T_c = a^2 epsilon d / 2 for d_n > 0;
//! wear flats W_f = a l sigma G(V) with G = 1 moving down, in [0, 1] axially at rest, 0
//! moving up, and T_f = mu gamma a W_f / 2. The bit is on bottom while d_n >= 0. The
//! cutting law is a linear spring K_c = n a zeta epsilon on the indentation.

use crate::model::Model;

/// The RGD law's constants for one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RgdLaw {
    /// The cutting stiffness K_c = n a zeta epsilon, N/m (of d_n).
    pub kc: f64,
    /// The wear flats' full contact force a l sigma, N.
    pub flat_force: f64,
    /// T_c per unit d_n: n a^2 epsilon / 2, N m/m.
    pub torque_per_depth: f64,
    /// T_f per unit W_f: mu gamma a / 2, m.
    pub flat_arm: f64,
    /// The wall torque Tw, N m.
    pub wall_torque: f64,
    /// One blade sector 2 pi / n, rad.
    pub sector: f64,
    /// Number of blades n.
    pub blades: f64,
    /// The bit radius a, m.
    pub radius: f64,
}

/// Which branch of the axial inclusion holds (docs/model.md section 5.6).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// Off bottom: no force.
    OffBottom,
    /// Moving down, cutting (d_n > 0), the wear flats in full contact.
    Down,
    /// Moving down on the face (d_n = 0): the wear flats bear W below a l sigma, the
    /// cutters nothing.
    Face,
    /// Axially at rest on the rock: the wear-flat force takes what is needed.
    Stuck,
    /// Moving up, the wear flats out of contact (the cutters still bear).
    Up,
}

/// The bit's axial state at t + dt from the inclusion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxialBit {
    /// The branch that holds.
    pub branch: Branch,
    /// The weight on bit W = W_c + W_f, N (the rock's force on the bit, upwards).
    pub wob: f64,
    /// The wear-flat force W_f, N.
    pub flat: f64,
    /// The bit's displacement, m.
    pub x: f64,
    /// The depth of cut per blade d_n = x - S, m (negative off bottom).
    pub depth: f64,
}

impl AxialBit {
    /// The cutting force W_c = K_c max(d_n, 0), N.
    pub fn cutting(&self, law: &RgdLaw) -> f64 {
        law.kc * self.depth.max(0.0)
    }
}

/// The steady drilling state at WOB `wob` and speed `omega` (docs/model.md section 3.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steady {
    /// Depth of cut per blade, m.
    pub depth: f64,
    /// Wear-flat force, N.
    pub flat: f64,
    /// Bit torque T = T_c + T_f + Tw, N m.
    pub torque: f64,
    /// Rate of penetration, m/s.
    pub rop: f64,
}

impl RgdLaw {
    /// The law of `model` with the wall torque `wall_torque`.
    pub fn of(model: &Model, wall_torque: f64) -> RgdLaw {
        let r = &model.bit.rgd;
        let (a, n, eps) = (model.bit.radius_m, r.blades as f64, r.intrinsic_specific_energy_pa);
        RgdLaw {
            kc: n * a * r.cutting_force_ratio * eps,
            flat_force: a * r.wear_flat_length_m * r.contact_strength_pa,
            torque_per_depth: n * a * a * eps / 2.0,
            flat_arm: r.wear_flat_friction * r.bit_geometry * a / 2.0,
            wall_torque,
            sector: 2.0 * std::f64::consts::PI / n,
            blades: n,
            radius: a,
        }
    }

    /// The torque bounds (forward T_fwd, backward T_back) of a bit with axial state
    /// `bit`: a stuck bit holds any torque in [-T_back, T_fwd]; T_fwd = T_c + T_f + Tw,
    /// T_back = T_f + Tw (cutters do not cut backwards).
    #[inline]
    pub fn bounds(&self, bit: &AxialBit) -> (f64, f64) {
        let flat = self.wall_torque + self.flat_arm * bit.flat;
        (flat + self.torque_per_depth * bit.depth.max(0.0), flat)
    }

    /// The steady state at WOB `wob` (N) and bit speed `omega` (rad/s): d = (W - a l
    /// sigma) / (a zeta epsilon), or 0 with W_f = W when W <= a l sigma.
    pub fn steady(&self, wob: f64, omega: f64) -> Steady {
        let flat = wob.min(self.flat_force);
        let depth = (wob - flat) / self.kc;
        let torque = self.wall_torque + self.flat_arm * flat + self.torque_per_depth * depth;
        Steady { depth, flat, torque, rop: omega * self.blades * depth / (2.0 * std::f64::consts::PI) }
    }

    /// Solves the axial inclusion at the bit for one step: x = x_lin - w W and
    /// v = v_lin - a1 w W, with W in K_c (x - S) + a l sigma G(v) below the face (x > S),
    /// W in [0, a l sigma] on it (x = S, moving down or at rest), and W = 0 above it. The
    /// law is maximal monotone, so exactly one branch holds; they are tried in order
    /// (off bottom, down, face, stuck, up). `None` only for a non-finite state. A run
    /// alone takes this, which stops at the first branch that holds; lanes take
    /// [`axial_lanes`], whose lanes have its bits (a unit test holds them to it).
    #[inline]
    pub fn axial(&self, x_lin: f64, v_lin: f64, surface: f64, w: f64, a1: f64) -> Option<AxialBit> {
        if !(x_lin.is_finite() && v_lin.is_finite() && surface.is_finite()) {
            return None;
        }
        let at = |branch, wob: f64, flat| {
            let x = x_lin - w * wob;
            AxialBit { branch, wob, flat, x, depth: x - surface }
        };
        if x_lin < surface {
            return Some(AxialBit {
                branch: Branch::OffBottom,
                wob: 0.0,
                flat: 0.0,
                x: x_lin,
                depth: x_lin - surface,
            });
        }
        let wk = w * self.kc;
        // Down: W = K_c (x - S) + a l sigma.
        let x_down = surface + (x_lin - surface - w * self.flat_force) / (1.0 + wk);
        let cut = (x_lin - surface - w * self.flat_force) / (1.0 + wk);
        let down = self.kc * cut + self.flat_force;
        if cut > 0.0 && v_lin - a1 * w * down > 0.0 {
            return Some(AxialBit {
                branch: Branch::Down,
                wob: down,
                flat: self.flat_force,
                x: x_down,
                depth: cut,
            });
        }
        // On the face: x = S, the flats bearing what stops the bit there.
        let face = (x_lin - surface) / w;
        if face <= self.flat_force && v_lin - a1 * w * face > 0.0 {
            return Some(AxialBit { branch: Branch::Face, wob: face, flat: face, x: surface, depth: 0.0 });
        }
        // Stuck: v = 0.
        let stuck = at(Branch::Stuck, v_lin / (a1 * w), 0.0);
        let flat = stuck.wob - self.kc * stuck.depth.max(0.0);
        // On the face within round-off (where the face and stuck branches meet, v = 0).
        let on = stuck.depth >= -1e-12 * x_lin.abs().max(surface.abs()).max(1e-9);
        if on && (0.0..=self.flat_force).contains(&flat) {
            return Some(AxialBit { flat, depth: stuck.depth.max(0.0), ..stuck });
        }
        // Up: W = K_c (x - S), x >= S since x_lin >= S.
        let x_up = surface + (x_lin - surface) / (1.0 + wk);
        let cut = (x_lin - surface) / (1.0 + wk);
        Some(AxialBit { branch: Branch::Up, wob: self.kc * cut, flat: 0.0, x: x_up, depth: cut })
    }
}

/// [`RgdLaw::axial`] of every lane at once, lane `l` under law `laws[l]` with its own
/// state. The branches are tried in order (off bottom, down, face, stuck, up), each for
/// all lanes at once (vector instructions: the lanes' divisions side by side), and the
/// next only while some lane has none that holds (so one lane tries no more than it
/// needs). Each lane's values are those of its branch's own operations, so a lane has
/// the bits of a run alone.
#[inline(always)]
pub fn axial_lanes<const L: usize>(
    laws: &[&RgdLaw; L],
    x_lin: &[f64; L],
    v_lin: &[f64; L],
    surface: &[f64; L],
    w: &[f64; L],
    a1: f64,
) -> [Option<AxialBit>; L] {
    let mut out = [None; L];
    let mut open = [false; L];
    let bit = |branch, wob, flat, x, depth| Some(AxialBit { branch, wob, flat, x, depth });
    for l in 0..L {
        let (x, v, s) = (x_lin[l], v_lin[l], surface[l]);
        if !(x.is_finite() && v.is_finite() && s.is_finite()) {
            continue;
        }
        if x < s {
            out[l] = bit(Branch::OffBottom, 0.0, 0.0, x, x - s);
        } else {
            open[l] = true;
        }
    }
    // Down: W = K_c (x - S) + a l sigma.
    let (mut cut, mut down) = ([0.0; L], [0.0; L]);
    for l in 0..L {
        let (x, s, w, kc, ff) = (x_lin[l], surface[l], w[l], laws[l].kc, laws[l].flat_force);
        cut[l] = (x - s - w * ff) / (1.0 + w * kc);
        down[l] = kc * cut[l] + ff;
    }
    for l in 0..L {
        if open[l] && cut[l] > 0.0 && v_lin[l] - a1 * w[l] * down[l] > 0.0 {
            let (s, ff) = (surface[l], laws[l].flat_force);
            (out[l], open[l]) = (bit(Branch::Down, down[l], ff, s + cut[l], cut[l]), false);
        }
    }
    if !open.contains(&true) {
        return out;
    }
    // On the face: x = S, the flats bearing what stops the bit there.
    let face: [f64; L] = std::array::from_fn(|l| (x_lin[l] - surface[l]) / w[l]);
    for l in 0..L {
        if open[l] && face[l] <= laws[l].flat_force && v_lin[l] - a1 * w[l] * face[l] > 0.0 {
            (out[l], open[l]) = (bit(Branch::Face, face[l], face[l], surface[l], 0.0), false);
        }
    }
    if !open.contains(&true) {
        return out;
    }
    // Stuck: v = 0; else up: W = K_c (x - S), x >= S since x_lin >= S.
    let (mut stuck, mut stuck_x, mut up) = ([0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        let (x, v, s, w, kc) = (x_lin[l], v_lin[l], surface[l], w[l], laws[l].kc);
        stuck[l] = v / (a1 * w);
        stuck_x[l] = x - w * stuck[l];
        up[l] = (x - s) / (1.0 + w * kc);
    }
    for l in 0..L {
        if !open[l] {
            continue;
        }
        let (x, s, law) = (x_lin[l], surface[l], laws[l]);
        let depth = stuck_x[l] - s;
        let flat = stuck[l] - law.kc * depth.max(0.0);
        // On the face within round-off (where the face and stuck branches meet, v = 0).
        let on = depth >= -1e-12 * x.abs().max(s.abs()).max(1e-9);
        out[l] = if on && (0.0..=law.flat_force).contains(&flat) {
            bit(Branch::Stuck, stuck[l], flat, stuck_x[l], depth.max(0.0))
        } else {
            bit(Branch::Up, law.kc * up[l], 0.0, s + up[l], up[l])
        };
    }
    out
}

/// floor(u) as an integer, for |u| < 2^53 (a grid index: u = phi / h), as
/// `u.floor() as i64` gives it but without the C library's floor, which the x86-64
/// baseline calls as a function.
#[inline(always)]
fn floor(u: f64) -> i64 {
    let t = u as i64;
    if (t as f64) > u { t - 1 } else { t }
}

/// The relative round-off of a bit angle that [`Surface::under`] does not read as motion.
const ANGLE_ROUND_OFF: f64 = 1e-12;

/// The cut surface against the bit angle (docs/model.md section 3.1): M + 2 values on
/// the grid phi_j = j h, h = (2 pi / n) / M, over the last blade sector of angle
/// reached, in a ring allocated at set-up. The ring has a power of two of slots (at
/// least M + 2), so that a grid point's slot is a mask, not a division.
#[derive(Clone, Debug)]
pub struct Surface {
    ring: Vec<f64>,
    /// The ring's length less one (a power of two less one).
    mask: usize,
    /// M + 2: the grid points the surface keeps.
    window: i64,
    /// The grid spacing h, rad.
    h: f64,
    /// The blade sector 2 pi / n, rad.
    sector: f64,
    /// The largest bit angle reached, rad, and the bit's displacement there.
    max_angle: f64,
    at_max: f64,
    /// floor(max_angle / h): the last grid point written.
    last: i64,
}

impl Surface {
    /// A flat bottom at height `level` (m), the bit at angle 0.
    pub fn flat(bins: usize, sector: f64, level: f64) -> Surface {
        let slots = (bins + 2).next_power_of_two();
        Surface {
            ring: vec![level; slots],
            mask: slots - 1,
            window: bins as i64 + 2,
            h: sector / bins as f64,
            sector,
            max_angle: 0.0,
            at_max: level,
            last: 0,
        }
    }

    /// The steady helix: the bit at angle `angle` and displacement `x`, cutting `depth`
    /// per blade, so that S(phi) = x + depth (phi - angle) / sector over the last sector.
    pub fn helix(bins: usize, sector: f64, angle: f64, x: f64, depth: f64) -> Surface {
        let mut s = Surface::flat(bins, sector, x);
        s.max_angle = angle;
        s.last = floor(angle / s.h);
        for j in s.last - bins as i64 - 1..=s.last {
            let slot = s.slot(j);
            s.ring[slot] = x + depth * (j as f64 * s.h - angle) / sector;
        }
        s
    }

    #[inline]
    fn slot(&self, j: i64) -> usize {
        // Two's complement: j mod 2^k for negative j too.
        j as usize & self.mask
    }

    /// The largest bit angle reached, rad.
    pub fn max_angle(&self) -> f64 {
        self.max_angle
    }

    /// The hole's bottom where the bit reached furthest, m.
    pub fn depth(&self) -> f64 {
        self.at_max
    }

    /// S at a stored angle `phi` in (max - sector - h, max], by linear interpolation on
    /// the grid (the last partial bin between the last grid point and the bit's furthest
    /// angle). `None` beyond the window.
    #[inline]
    fn at(&self, phi: f64) -> Option<f64> {
        let u = phi / self.h;
        let ji = floor(u);
        let j = ji as f64;
        if ji >= self.last {
            // Between the last grid point and the furthest angle.
            let (p0, x0) = (self.last as f64 * self.h, self.ring[self.slot(self.last)]);
            if phi > self.max_angle || self.max_angle <= p0 {
                return (phi <= self.max_angle).then_some(self.at_max);
            }
            return Some(x0 + (self.at_max - x0) * (phi - p0) / (self.max_angle - p0));
        }
        if ji < self.last - self.window + 2 {
            return None;
        }
        let (a, b) = (self.ring[self.slot(ji)], self.ring[self.slot(ji + 1)]);
        Some(a + (b - a) * (u - j))
    }

    /// The surface under a blade at bit angle `phi`: on fresh rock (phi at or beyond
    /// the furthest angle) the previous blade's cut one sector back, S(phi - 2 pi/n);
    /// after backward rotation the surface last cut at that position, S(phi + k 2 pi/n)
    /// with k >= 0 putting the angle in the last sector reached. `None` if a step turned
    /// the bit more than a sector past the furthest angle (the step is too long).
    ///
    /// Within round-off of the furthest angle (`ANGLE_ROUND_OFF` of it, or of a sector)
    /// the blade is at the end of its cut, pressed on the rock ahead: fresh rock. A stuck
    /// bit's angle, Omega t plus its twist, moves by round-off from step to step; read
    /// as backward rotation onto its own cut, that took the cutting force away from a
    /// stuck bit and launched it off a rest start (check R5).
    #[inline]
    pub fn under(&self, phi: f64) -> Option<f64> {
        if phi >= self.max_angle - ANGLE_ROUND_OFF * self.max_angle.abs().max(self.sector) {
            return self.at(phi.max(self.max_angle) - self.sector);
        }
        let k = ((self.max_angle - phi) / self.sector).floor();
        let mut p = phi + k * self.sector;
        if p <= self.max_angle - self.sector {
            p += self.sector;
        }
        self.at(p.min(self.max_angle))
    }

    /// Records a step of the bit from (`phi0`, `x0`) to (`phi1`, `x1`): every grid point
    /// beyond the furthest angle up to phi1 takes x interpolated linearly in angle (only
    /// forward progress cuts new rock). Returns false if the step passed more than a
    /// sector of new rock (the ring would overwrite what is still needed).
    #[inline]
    pub fn cut(&mut self, phi0: f64, x0: f64, phi1: f64, x1: f64) -> bool {
        if phi1 <= self.max_angle {
            return true;
        }
        if phi1 - self.max_angle > self.sector - 2.0 * self.h {
            return false;
        }
        let end = floor(phi1 / self.h);
        let slope = (x1 - x0) / (phi1 - phi0);
        // The grid points j = last + 1 ..= end, each x0 + slope (j h - phi0), in runs of
        // consecutive slots (a run ends where the ring wraps): within a run j is j0 + i,
        // exact in f64, so that the run's loop is vector instructions with each point's
        // bits.
        let mut j = self.last + 1;
        while j <= end {
            let slot = self.slot(j);
            let run = (self.ring.len() - slot).min((end - j + 1) as usize);
            let (j0, h) = (j as f64, self.h);
            for (i, x) in self.ring[slot..slot + run].iter_mut().enumerate() {
                // i < the ring's length, which is far below 2^31.
                *x = x0 + slope * ((j0 + i as i32 as f64) * h - phi0);
            }
            j += run as i64;
        }
        self.last = self.last.max(end);
        self.max_angle = phi1;
        self.at_max = x1;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid index is `u.floor() as i64` exactly: integers, their neighbours, both
    /// signs, and what a NaN gives (0).
    #[test]
    fn the_grid_floor_is_the_libraries() {
        for k in -3000..3000 {
            for u in [k as f64, k as f64 + 1e-12, k as f64 - 1e-12, k as f64 + 0.5, (k as f64).next_down()] {
                assert_eq!(floor(u), u.floor() as i64, "{u:e}");
            }
        }
        for u in [1e15 + 0.5, -1e15 - 0.5, -0.0, 4.9e-324, -4.9e-324, f64::NAN] {
            assert_eq!(floor(u), u.floor() as i64, "{u:e}");
        }
    }
    use crate::model::{BitLaw, Model};

    fn law() -> RgdLaw {
        let mut m = Model::default();
        m.bit.law = BitLaw::Rgd;
        RgdLaw::of(&m, 0.0)
    }

    /// docs/model.md check R1's identities, in closed form: at 30 kN and 75 rpm the
    /// defaults cut 2.167 mm per revolution at 9.75 m/h with a bit torque of 3464 N m.
    #[test]
    fn steady_drilling_at_the_defaults() {
        let l = law();
        assert!((l.kc - 2.88e7).abs() < 1e-6 && (l.flat_force - 14400.0).abs() < 1e-9);
        let omega = 75.0 * std::f64::consts::PI / 30.0;
        let s = l.steady(30000.0, omega);
        assert!((4.0 * s.depth * 1e3 - 2.1667).abs() < 1e-4, "{s:?}");
        assert!((s.rop * 3600.0 - 9.75).abs() < 1e-3, "{s:?}");
        assert!((s.torque - 3464.0).abs() < 0.1, "{s:?}");
        // Below a l sigma nothing is cut.
        let light = l.steady(10000.0, omega);
        assert_eq!((light.depth, light.flat), (0.0, 10000.0));
    }

    /// docs/model.md check R3: for X linear in the bit angle, the surface one sector
    /// back returns X(t - 2 pi / (n Omega)) to 1e-12, with steps below one bin and above
    /// 50 bins; a stall leaves the surface unchanged, and cutting resumes from it.
    #[test]
    fn check_r3_the_surface_buffer_returns_the_delayed_cut() {
        let l = law();
        for advance in [0.3, 57.0] {
            let bins = 2048;
            let h = l.sector / bins as f64;
            let rate = 2.7e-3 / 7.85; // m per rad
            let mut s = Surface::flat(bins, l.sector, 0.0);
            let (mut phi, mut x) = (0.0, 0.0);
            let mut worst: f64 = 0.0;
            for _ in 0..(3.0 * l.sector / (advance * h)) as usize {
                let (p1, x1) = (phi + advance * h, x + rate * advance * h);
                if p1 > l.sector + h {
                    // Fresh rock: one sector back, X at that angle.
                    let got = s.under(p1).unwrap();
                    let want = rate * (p1 - l.sector);
                    worst = worst.max((got - want).abs() / (rate * l.sector));
                }
                assert!(s.cut(phi, x, p1, x1));
                (phi, x) = (p1, x1);
            }
            assert!(worst < 1e-12, "advance {advance} bins: relative error {worst:e}");
            // A stall: nothing is written, the surface under the bit stays.
            let before = s.under(phi).unwrap();
            assert!(s.cut(phi, x, phi, x + 1e-4));
            assert_eq!(s.under(phi).unwrap(), before);
            // Backward rotation: the blade's own last pass.
            let back = phi - 0.25 * l.sector;
            let own = s.under(back).unwrap();
            assert!((own - rate * back).abs() < 1e-12 * rate * l.sector, "{own} vs {}", rate * back);
            // Forward again from the stall: the cut resumes from the stored surface, and
            // new rock is one sector behind.
            let next = phi + 2.0 * h;
            assert!(s.cut(phi, x + 1e-4, next, x + 1e-4));
            assert!((s.under(next + h).unwrap() - rate * (next + h - l.sector)).abs() < 1e-12);
        }
        // A step past more than a sector of new rock is refused.
        let mut s = Surface::flat(2048, l.sector, 0.0);
        assert!(!s.cut(0.0, 0.0, l.sector, 0.0));
    }

    /// The cut writes each new grid point j as x0 + slope (j h - phi0), bit for bit, in
    /// runs of consecutive slots that wrap around the ring, from negative angles through
    /// zero (negative j) and past more than the ring's length in all.
    #[test]
    fn the_cut_writes_each_grid_point_with_the_bits_of_its_formula() {
        let sector = std::f64::consts::PI / 2.0;
        let mut s = Surface::flat(100, sector, 0.0);
        (s.max_angle, s.at_max) = (-3.3 * sector, 1e-3);
        s.last = floor(s.max_angle / s.h);
        let (mut phi, mut x) = (s.max_angle, s.at_max);
        let mut written = 0usize;
        for k in 0..400 {
            // Advances of 0.3 to 60 bins, never more than a sector less two bins.
            let advance = s.h * (0.3 + (k * 37 % 600) as f64 / 10.0);
            let (p1, x1) = (phi + advance, x + 2e-6 * (1.0 + (k % 7) as f64));
            let (from, end) = (s.last + 1, floor(p1 / s.h));
            assert!(s.cut(phi, x, p1, x1));
            let slope = (x1 - x) / (p1 - phi);
            for j in from..=end {
                let want = x + slope * (j as f64 * s.h - phi);
                assert_eq!(s.ring[s.slot(j)].to_bits(), want.to_bits(), "step {k}, j {j}");
                written += 1;
            }
            (phi, x) = (p1, x1);
        }
        assert!(phi > 0.0 && written > 3 * s.ring.len(), "{phi} {written}");
    }

    /// The lanes' axial inclusion is the scalar one in every lane, bit for bit: lanes of
    /// four over states of every branch (off bottom, down, on the face, stuck, on the
    /// face within round-off, up), each lane under its own law, and non-finite ones.
    #[test]
    fn the_lanes_inclusion_is_the_scalar_one_bit_for_bit() {
        let a = law();
        let b = RgdLaw { kc: 0.6 * a.kc, flat_force: 1.7 * a.flat_force, ..a };
        let (w, a1) = (3.1e-9, 2.0 / 1e-3);
        let mut states = Vec::new();
        let mut seed = 11u64;
        let mut uniform = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..4000 {
            let s = 1e-3 * (uniform() - 0.5);
            // Within a few flat forces' compliance of the face, speeds of both signs.
            let x = s + w * a.flat_force * 6.0 * (uniform() - 0.3);
            // Speeds of both signs, small and beyond a1 w a l sigma (which down needs).
            let v = if uniform() < 0.5 { 1e-3 } else { 0.4 } * (uniform() - 0.4);
            states.push((x, v, s));
        }
        // The face and stuck branches where they meet, and states that are not finite.
        states.extend([(0.2, 0.0, 0.2), (0.2 + 1e-17, 0.0, 0.2), (0.2, -1e-9, 0.2), (f64::NAN, 0.0, 0.0)]);
        states.extend([(0.0, f64::INFINITY, 0.0), (1e-5, 1e-3, f64::NEG_INFINITY)]);
        let mut branches = Vec::new();
        for chunk in states.chunks_exact(4) {
            let laws = [&a, &b, &a, &b];
            let lanes = axial_lanes(
                &laws,
                &std::array::from_fn(|l| chunk[l].0),
                &std::array::from_fn(|l| chunk[l].1),
                &std::array::from_fn(|l| chunk[l].2),
                &[w; 4],
                a1,
            );
            for l in 0..4 {
                let (x, v, s) = chunk[l];
                let alone = laws[l].axial(x, v, s, w, a1);
                let bits = |b: &Option<AxialBit>| {
                    b.map(|b| (b.branch, [b.wob, b.flat, b.x, b.depth].map(f64::to_bits)))
                };
                assert_eq!(bits(&lanes[l]), bits(&alone), "{chunk:?} lane {l}");
                let branch = alone.map(|b| b.branch);
                if !branches.contains(&branch) {
                    branches.push(branch);
                }
            }
        }
        assert_eq!(branches.len(), 6, "every branch and None: {branches:?}");
    }

    /// docs/model.md check R4: each branch satisfies its equation to 1e-12 with W_f in
    /// [0, a l sigma], and over a grid of (x_lin, v_lin, S) exactly one is admissible.
    #[test]
    fn check_r4_exactly_one_axial_branch_is_admissible() {
        let l = law();
        let (w, a1) = (1e-10, 2000.0);
        let admissible = |branch: Branch, x_lin: f64, v_lin: f64, s: f64| -> Option<AxialBit> {
            // Each branch's own solution, then its conditions.
            let wk = w * l.kc;
            let (wob, flat) = match branch {
                Branch::OffBottom => (0.0, 0.0),
                Branch::Down => {
                    let x = s + (x_lin - s - w * l.flat_force) / (1.0 + wk);
                    (l.kc * (x - s) + l.flat_force, l.flat_force)
                }
                Branch::Face => ((x_lin - s) / w, (x_lin - s) / w),
                Branch::Stuck => {
                    let wob = v_lin / (a1 * w);
                    (wob, wob - l.kc * (x_lin - w * wob - s).max(0.0))
                }
                Branch::Up => (l.kc * (x_lin - s) / (1.0 + wk), 0.0),
            };
            let x = x_lin - w * wob;
            let v = v_lin - a1 * w * wob;
            let cut = l.kc * (x - s).max(0.0);
            let on = x >= s;
            let ok = match branch {
                Branch::OffBottom => x_lin < s,
                Branch::Down => x > s && v > 0.0 && ((wob - cut - flat).abs() <= 1e-12 * wob.abs().max(1.0)),
                Branch::Face => (0.0..=l.flat_force).contains(&wob) && v > 0.0 && (x - s).abs() <= 1e-15,
                Branch::Stuck => on && (0.0..=l.flat_force).contains(&flat),
                Branch::Up => on && v < 0.0 && ((wob - cut).abs() <= 1e-12 * wob.abs().max(1.0)),
            };
            ok.then_some(AxialBit { branch, wob, flat, x, depth: x - s })
        };
        let mut counts = [0usize; 5];
        for i in 0..41 {
            for j in 0..41 {
                let s = 1e-3 * (i as f64 - 20.0) / 20.0;
                let x_lin = 1e-3 * (j as f64 - 20.0) / 20.0;
                // Speeds off the grid's coincidences (where two branches meet exactly,
                // round-off decides), and 0.
                for v_lin in [-0.5, -1e-3, -1e-6, 0.0, 1e-6, 1e-4, 1e-3, 0.05, 0.5, 2.0].map(|v| v * 1.0137) {
                    let found: Vec<AxialBit> =
                        [Branch::OffBottom, Branch::Down, Branch::Face, Branch::Stuck, Branch::Up]
                            .into_iter()
                            .filter_map(|b| admissible(b, x_lin, v_lin, s))
                            .collect();
                    assert_eq!(found.len(), 1, "x_lin {x_lin} v_lin {v_lin} S {s}: {found:?}");
                    let solved = l.axial(x_lin, v_lin, s, w, a1).unwrap();
                    assert_eq!(solved.branch, found[0].branch, "x_lin {x_lin} v_lin {v_lin} S {s}");
                    assert!((solved.wob - found[0].wob).abs() <= 1e-12 * found[0].wob.abs().max(1.0));
                    assert!((0.0..=l.flat_force).contains(&solved.flat));
                    counts[solved.branch as usize] += 1;
                }
            }
        }
        assert!(counts.iter().all(|c| *c > 0), "every branch met: {counts:?}");
    }
}
