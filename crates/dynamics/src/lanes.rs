//! Samples in SIMD lanes (docs/model.md section 5.7): runs that share a factor (the same
//! chain, damping, integrator and fields) step in lockstep, one per lane, over one pair of
//! passes; each lane's loads, contact, bit law and metrics stay its own, and give the bits
//! of its scalar run. `STICKSLIP_LANES` forces the width, else [`lane_width`] takes the
//! CPU's best. The instructions are chosen at run time: AVX-512 for 8 lanes, AVX2 for 4
//! and 8 (with AVX-512VL's 32 registers for 4 where the CPU has them), else SSE2.

use crate::bit::{BitStep, solve_steps};
use crate::chain::{Discretisation, discretise};
use crate::drill::{BitPasses, Drill, passes_lanes};
use crate::drive::{Gains, gains};
use crate::error::{FieldName, SimError};
use crate::hertz::{Hertz, axial_field};
use crate::metrics::Run;
use crate::model::{AxialTop, BitLaw, DriveMode, Model, Simulation};
use crate::newmark::{Field, LaneField, Newmark, Nodes};
use crate::setup::Setup;
use crate::simulate::{Options, checked, run_checked};
use crate::sine::Sines;
use crate::solver::SparseCholesky;
use crate::stribeck_lanes::StribeckLanes;
use crate::threshold_lanes::ThresholdLanes;
use crate::torsion::Torsion;
use crate::validate::InvalidInput;

/// The environment variable that forces the lane width (docs/model.md section 5.7).
pub const LANES_VARIABLE: &str = "STICKSLIP_LANES";

/// The lane width that `STICKSLIP_LANES` forces: `None` where it is unset or empty, the
/// width where it is 1 (every sample alone, the scalar step), 2, 4 or 8, and an error
/// naming the variable for anything else.
pub fn forced_lane_width() -> Result<Option<usize>, InvalidInput> {
    let Some(value) = std::env::var_os(LANES_VARIABLE) else { return Ok(None) };
    let text = value.to_string_lossy();
    match text.trim() {
        "" => Ok(None),
        w @ ("1" | "2" | "4" | "8") => Ok(Some(w.parse().expect("a digit"))),
        other => Err(InvalidInput {
            path: LANES_VARIABLE.into(),
            message: format!(
                "must be 1, 2, 4 or 8 (the lanes a batch of samples fills; 1: one by one), got {other:?}"
            ),
        }),
    }
}

/// The lane width a study runs: the one `STICKSLIP_LANES` forces, else the CPU's best
/// ([`best_width`]). A value of the variable that [`forced_lane_width`] refuses counts as
/// unset here: the front ends check it first.
pub fn lane_width() -> usize {
    if let Ok(Some(width)) = forced_lane_width() {
        return width;
    }
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        best_width(has!("avx2"), has!("avx512f"))
    }
    #[cfg(not(target_arch = "x86_64"))]
    best_width(false, false)
}

/// The fastest width measured (BENCHMARKS.md): with AVX-512, 4 (in 256-bit registers, 32
/// of them: 8 lanes in 512-bit ones were slower on the Xeon measured); with AVX2 alone, 8
/// (two 256-bit registers a value: as fast as 4 on a Zen 2, 3-11% faster on a Zen 1,
/// whose 256-bit operations are two 128-bit halves); else 2.
fn best_width(avx2: bool, avx512f: bool) -> usize {
    match (avx2, avx512f) {
        (_, true) => 4,
        (true, false) => 8,
        (false, false) => 2,
    }
}

/// The lanes a batch of `len` runs that share a factor fills, at most `width` (2, 4 or
/// 8): a batch of eight lanes with four runs or fewer fills four instead (the lanes'
/// copies would be work thrown away). Every width gives the same bits.
fn batch_lanes(width: usize, len: usize) -> usize {
    if width == 8 && len <= 4 { 4 } else { width }
}

/// What two runs must share to share a factor.
#[derive(PartialEq)]
struct FactorKey {
    chain: Discretisation,
    damping: (f64, f64),
    integrator: (f64, f64),
    axial: bool,
    /// A PI drive's inertia and gains, which make the torsional chain's node 0.
    drive: Option<(f64, Gains)>,
    /// Under the RGD law, its axial top (a free top makes node 0 of the axial chain);
    /// `None` for the laws of the Hertz contact. Runs of the two families never share
    /// a batch: their step loops differ.
    rgd: Option<AxialTop>,
}

/// The key of a model and simulation that [`checked`] accepted.
fn key(model: &Model, sim: &Simulation) -> FactorKey {
    let chain = discretise(model, sim.elements_for(model) as usize);
    let drive = (model.top_drive.mode == DriveMode::Pi)
        .then(|| (model.top_drive.inertia_kg_m2, gains(model, &chain.torsion)));
    FactorKey {
        chain,
        damping: (model.damping.torsional_ratio, model.damping.axial_ratio),
        integrator: (model.integrator.beta, model.integrator.gamma),
        axial: model.axial.enabled,
        drive,
        rgd: (model.bit.law == BitLaw::Rgd).then(|| model.axial.top_for(BitLaw::Rgd)),
    }
}

/// Runs every model of `models` under `sim`, as [`crate::simulate()`] would one by one, with
/// consecutive models that share a factor in lanes of `width` (2, 4 or 8; 1 runs all
/// alone; a width between them takes the one below). Each result is bit for bit the scalar run's.
pub fn simulate_batch(
    models: &[Model],
    sim: &Simulation,
    options: Options,
    width: usize,
) -> Vec<Result<Run, SimError>> {
    // The lanes a batch fills: 8, 4 or 2 (a width between them takes the one below).
    let width = match width {
        0 | 1 => 1,
        2 | 3 => 2,
        4..=7 => 4,
        _ => 8,
    };
    // Each run's input checked once: the key and the set-up take it as checked.
    let checks: Vec<Result<u64, SimError>> = models.iter().map(|m| checked(m, sim, options)).collect();
    let keys: Vec<Option<FactorKey>> =
        models.iter().zip(&checks).map(|(m, c)| (width > 1 && c.is_ok()).then(|| key(m, sim))).collect();
    let mut out = Vec::with_capacity(models.len());
    let mut i = 0;
    while i < models.len() {
        // The run of consecutive models that share the first's factor, up to `width`.
        let mut len = 1;
        while keys[i].is_some() && len < width && i + len < models.len() && keys[i + len] == keys[i] {
            len += 1;
        }
        let group: Vec<(&Model, u64)> =
            (i..i + len).filter_map(|j| checks[j].as_ref().ok().map(|&every| (&models[j], every))).collect();
        match len {
            1 => out.push(
                checks[i].clone().and_then(|every| run_checked::<SparseCholesky>(&models[i], sim, every)),
            ),
            _ => match batch_lanes(width, len) {
                8 => out.extend(lanes::<8>(&group, sim)),
                4 => out.extend(lanes::<4>(&group, sim)),
                _ => out.extend(lanes::<2>(&group, sim)),
            },
        }
        i += len;
    }
    out
}

/// Runs up to L models in L lanes (the last repeated to fill them; its copies are
/// dropped), with the widest instructions the machine has.
fn lanes<const L: usize>(models: &[(&Model, u64)], sim: &Simulation) -> Vec<Result<Run, SimError>> {
    let full: [(&Model, u64); L] = std::array::from_fn(|l| models[l.min(models.len() - 1)]);
    let rgd = models[0].0.bit.law == BitLaw::Rgd;
    #[cfg(target_arch = "x86_64")]
    let mut r = {
        use std::arch::is_x86_feature_detected as has;
        // SAFETY: each branch runs code compiled for features the CPU was just found to have.
        unsafe {
            if L >= 8 && has!("avx512f") {
                run_avx512::<L>(&full, sim, rgd)
            } else if L == 4 && has!("avx512f") && has!("avx512vl") {
                run_avx512vl::<L>(&full, sim, rgd)
            } else if L >= 4 && has!("avx2") {
                run_avx2::<L>(&full, sim, rgd)
            } else {
                both::<L>(&full, sim, rgd)
            }
        }
    };
    #[cfg(not(target_arch = "x86_64"))]
    let mut r = both::<L>(&full, sim, rgd);
    r.truncate(models.len());
    r
}

/// `$name`: the lanes' step loop compiled with the target features `$features`.
macro_rules! with_features {
    ($name:ident, $features:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        fn $name<const L: usize>(
            models: &[(&Model, u64); L],
            sim: &Simulation,
            rgd: bool,
        ) -> Vec<Result<Run, SimError>> {
            both::<L>(models, sim, rgd)
        }
    };
}

with_features!(run_avx512, "avx512f");
with_features!(run_avx512vl, "avx2,avx512f,avx512vl");
with_features!(run_avx2, "avx2");

/// The step loop of the batch's family: the RGD law's, or the Hertz contact's.
#[inline(always)]
fn both<const L: usize>(
    models: &[(&Model, u64); L],
    sim: &Simulation,
    rgd: bool,
) -> Vec<Result<Run, SimError>> {
    if rgd { run_rgd::<L>(models, sim) } else { run::<L>(models, sim) }
}

/// The lanes' step loop: [`crate::hertz::run`]'s, with the passes shared.
#[inline(always)]
fn run<const L: usize>(models: &[(&Model, u64); L], sim: &Simulation) -> Vec<Result<Run, SimError>> {
    let nm = Newmark::new(sim.dt_s, models[0].0.integrator.beta, models[0].0.integrator.gamma);
    // The set-up a batch shares: the chain, the modes for the damping, both factors and
    // the bit responses, once (the lanes' models share them; a PI drive's torsion, which
    // carries the lane's own controller, is set up for each lane). Then each lane's own:
    // its loads, contact and static state (a lane that cannot start fails alone).
    let d = discretise(models[0].0, sim.elements_for(models[0].0) as usize);
    let shared = Torsion::<SparseCholesky>::new(models[0].0, &d, nm)
        .and_then(|torsion| Ok((torsion, axial_field::<SparseCholesky>(models[0].0, &d, nm)?)));
    let mut runs: Vec<Result<Hertz<SparseCholesky>, SimError>> = models
        .iter()
        .map(|&(m, every)| {
            let (torsion, axial) = shared.as_ref().map_err(Clone::clone)?;
            let torsion = match m.top_drive.mode {
                DriveMode::Imposed => torsion.at_speed(m.table.speed_rad_s()),
                DriveMode::Pi => Torsion::new(m, &d, nm)?,
            };
            Hertz::with_fields(&Setup { model: m, sim, every, d: &d, nm }, torsion, axial.clone())
        })
        .collect();
    let Some((mut torsion, mut axial)) = gather(&runs, |h| (&h.torsion.field, h.axial.as_ref())) else {
        return runs.into_iter().map(|r| r.map(|_| unreachable!())).collect();
    };
    let mut alive: [bool; L] = std::array::from_fn(|l| runs[l].is_ok());
    let mut failed: Vec<Option<SimError>> = vec![None; L];

    let zero = BitStep {
        state: crate::bit::BitState { stuck: true, torque_nm: 0.0, threshold_nm: 0.0, kinetic_rest_nm: 0.0 },
        torque_nm: 0.0,
        applied_torque_nm: 0.0,
        speed_rad_s: 0.0,
        breakaway_fraction: None,
    };
    let contact_c: [f64; L] =
        std::array::from_fn(|l| runs[l].as_ref().map_or(0.0, |h| h.at_bit.compliance_stiffness()));
    let mut f_app = [0.0; L];
    let mut v_free = [0.0; L];
    let mut bits = [zero; L];
    // The bit law of all lanes at once when they all step under the threshold law, or
    // all under the Stribeck law.
    let rocks = std::array::from_fn(|l| runs[l].as_ref().ok().map(|h| &h.rock));
    let threshold = ThresholdLanes::of(rocks);
    let stribeck = threshold.is_none().then(|| StribeckLanes::of(rocks)).flatten();
    // The harmonic WOB's sines of all lanes, taken ahead (the scalar loop's, lane by lane).
    let mut wob_sines = Sines::<L>::new(
        std::array::from_fn(|l| runs[l].as_ref().ok().and_then(|h| h.wob.harmonic())),
        sim.dt_s,
    );
    for k in 1..=sim.steps() {
        let t = k as f64 * sim.dt_s;
        let sines = wob_sines.at(k);
        for l in 0..L {
            if let Ok(h) = &runs[l] {
                f_app[l] = h.wob.with_sine(sines[l]);
            }
        }
        let fa: [(f64, f64); L] = std::array::from_fn(|l| (0.0, f_app[l]));
        let ft: [(f64, f64); L] =
            std::array::from_fn(|l| (runs[l].as_ref().map_or(0.0, |h| h.torsion.load()), 0.0));
        let y_torsion = match axial.as_mut() {
            Some(ax) => {
                let (y_axial, y_torsion) = LaneField::predict_pair(ax, &fa, &mut torsion, &ft);
                // The lanes' contact equations in lockstep (a lane no longer alive is
                // given an x_lin off bottom, which ends at once).
                let ax = &*ax;
                let x_lin: [f64; L] =
                    std::array::from_fn(
                        |l| if alive[l] { ax.bit_displacement_at(l, y_axial[l]) } else { 0.0 },
                    );
                let guess: [f64; L] =
                    std::array::from_fn(|l| runs[l].as_ref().map_or(0.0, |h| h.at_bit.guess()));
                let roots = solve_steps(&contact_c, &x_lin, &guess);
                for l in 0..L {
                    if !alive[l] {
                        continue;
                    }
                    let h = runs[l].as_mut().unwrap();
                    let r = roots[l]
                        .ok_or(SimError::ScalarSolve { time_s: t, field: FieldName::Axial })
                        .and_then(|root| {
                            h.at_bit.settle(t, root, |g| {
                                let y_bit = y_axial[l] + g;
                                (ax.bit_displacement_at(l, y_bit), ax.bit_velocity_at(l, y_bit))
                            })
                        });
                    if let Err(e) = r {
                        (alive[l], failed[l]) = (false, Some(e));
                    }
                }
                y_torsion
            }
            None => {
                for l in 0..L {
                    if let Ok(h) = runs[l].as_mut() {
                        h.no_axial(f_app[l]);
                    }
                }
                torsion.predict(&ft)
            }
        };
        // The bit law works on the bit's own speed, theta' = phi' + Omega.
        for l in 0..L {
            if let (true, Ok(h)) = (alive[l], &runs[l]) {
                v_free[l] = torsion.bit_velocity_at(l, y_torsion[l]) + h.omega;
            }
        }
        match (&threshold, &stribeck) {
            (Some(law), _) => {
                let (prev, s, fc) = law_inputs(&runs, &alive, zero.state);
                law.step(&prev, &v_free, &s, &fc, &mut bits);
            }
            (None, Some(law)) => {
                let (prev, s, fc) = law_inputs(&runs, &alive, zero.state);
                let solved = law.step(&prev, &v_free, &s, &fc, &mut bits);
                for l in 0..L {
                    if alive[l] && !solved[l] {
                        (alive[l], failed[l]) =
                            (false, Some(SimError::ScalarSolve { time_s: t, field: FieldName::Torsional }));
                    }
                }
            }
            (None, None) => {
                for l in 0..L {
                    if !alive[l] {
                        continue;
                    }
                    if !runs[l].as_ref().unwrap().bit_into(v_free[l], &mut bits[l]) {
                        (alive[l], failed[l]) =
                            (false, Some(SimError::ScalarSolve { time_s: t, field: FieldName::Torsional }));
                    }
                }
            }
        }
        let g_axial: [f64; L] =
            std::array::from_fn(|l| if alive[l] { -runs[l].as_ref().unwrap().at_bit.fc } else { 0.0 });
        let g_torsion: [f64; L] =
            std::array::from_fn(|l| if alive[l] { -bits[l].applied_torque_nm } else { 0.0 });
        match axial.as_mut() {
            Some(ax) => LaneField::correct_pair(ax, &g_axial, &mut torsion, &g_torsion),
            None => torsion.correct(&g_torsion),
        }
        for l in 0..L {
            if !alive[l] {
                continue;
            }
            let h = runs[l].as_mut().unwrap();
            let Hertz { rock, state, at_bit, torsion: own, .. } = &mut *h;
            let mut lane = torsion.lane(l);
            let settled = match own
                .drive
                .settle(&mut lane, bits[l], v_free[l], t, |v, s| rock.step(state, v, s, at_bit.fc))
            {
                Ok(settled) => settled,
                Err(e) => {
                    (alive[l], failed[l]) = (false, Some(e));
                    continue;
                }
            };
            let bit = settled.bit;
            let sample = h.sample(
                t,
                lane.bit_state(),
                h.torsion.drive.top(&lane),
                settled.drive_torque,
                &bit,
                f_app[l],
            );
            let done = h.record.step(k, &sample, h.state.stuck, settled.saturated, bit.breakaway_fraction);
            h.state = bit.state;
            if done {
                // The lane's run is over (its window found, or its last step): it steps
                // on with the others, ignored, as a failed lane does.
                alive[l] = false;
            }
        }
        if !alive.iter().any(|&a| a) {
            break;
        }
    }
    finished(runs, failed, |h| h.record.finish())
}

/// The state, compliance and contact force of every lane that a bit law of all lanes at
/// once takes (a lane no longer alive steps with the others, ignored, from `rest`).
#[inline(always)]
fn law_inputs<const L: usize>(
    runs: &[Result<Hertz<SparseCholesky>, SimError>],
    alive: &[bool; L],
    rest: crate::bit::BitState,
) -> ([crate::bit::BitState; L], [f64; L], [f64; L]) {
    let (mut prev, mut s, mut fc) = ([rest; L], [1.0; L], [0.0; L]);
    for l in 0..L {
        if let (true, Ok(h)) = (alive[l], &runs[l]) {
            (prev[l], s[l], fc[l]) = (h.state, h.torsion.drive.compliance, h.at_bit.fc);
        }
    }
    (prev, s, fc)
}

/// The lanes' step loop under the RGD law: [`crate::drill::run`]'s, with the passes
/// shared. Each lane is set up as its scalar run is (its own fields, factored alike:
/// the lanes' key makes them the same), and the batch steps the lanes' state gathered.
#[inline(always)]
fn run_rgd<const L: usize>(models: &[(&Model, u64); L], sim: &Simulation) -> Vec<Result<Run, SimError>> {
    let nm = Newmark::new(sim.dt_s, models[0].0.integrator.beta, models[0].0.integrator.gamma);
    let d = discretise(models[0].0, sim.elements_for(models[0].0) as usize);
    let mut runs: Vec<Result<Drill<SparseCholesky>, SimError>> = models
        .iter()
        .map(|&(m, every)| Drill::new(&Setup { model: m, sim, every, d: &d, nm }, Torsion::new(m, &d, nm)?))
        .collect();
    let Some((mut torsion, mut axial)) = gather(&runs, |r| (&r.torsion.field, r.axial.as_ref())) else {
        return runs.into_iter().map(|r| r.map(|_| unreachable!())).collect();
    };
    let mut alive: [bool; L] = std::array::from_fn(|l| runs[l].is_ok());
    let mut failed: Vec<Option<SimError>> = vec![None; L];
    let mut passes: [Option<BitPasses>; L] = [None; L];
    let mut wob_sines = Sines::<L>::new(
        std::array::from_fn(|l| runs[l].as_ref().ok().and_then(|r| r.bit.harmonic())),
        sim.dt_s,
    );
    for k in 1..=sim.steps() {
        let t = k as f64 * sim.dt_s;
        // The applied WOB of all lanes, with their sines taken ahead (the scalar loop's).
        let sines = wob_sines.at(k);
        let f_app: [f64; L] =
            std::array::from_fn(|l| runs[l].as_ref().map_or(0.0, |r| r.bit.applied_with(sines[l])));
        let loads: [((f64, f64), (f64, f64)); L] = std::array::from_fn(|l| {
            runs[l].as_ref().map_or(((0.0, 0.0), (0.0, 0.0)), |r| r.bit.loads(t, f_app[l], &r.torsion.drive))
        });
        let fa: [(f64, f64); L] = std::array::from_fn(|l| loads[l].0);
        let ft: [(f64, f64); L] = std::array::from_fn(|l| loads[l].1);
        match axial.as_mut() {
            Some(ax) => {
                let (y_axial, y_torsion) = LaneField::predict_pair(ax, &fa, &mut torsion, &ft);
                let bits: [Option<&Drill<SparseCholesky>>; L] =
                    std::array::from_fn(|l| runs[l].as_ref().ok().filter(|_| alive[l]));
                let lin: [(f64, f64); L] = std::array::from_fn(|l| {
                    (ax.bit_displacement_at(l, y_axial[l]), ax.bit_velocity_at(l, y_axial[l]))
                });
                let twist_lin: [f64; L] =
                    std::array::from_fn(|l| torsion.bit_displacement_at(l, y_torsion[l]));
                let v_free: [f64; L] = std::array::from_fn(|l| {
                    torsion.bit_velocity_at(l, y_torsion[l]) + bits[l].map_or(0.0, |r| r.bit.omega())
                });
                let compliance: [f64; L] =
                    std::array::from_fn(|l| bits[l].map_or(1.0, |r| r.torsion.drive.compliance));
                let stepped =
                    passes_lanes(&bits.map(|r| r.map(|r| &r.bit)), t, &lin, &twist_lin, &v_free, &compliance);
                for (l, p) in stepped.into_iter().enumerate() {
                    match p {
                        Some(Ok(p)) => passes[l] = Some(p),
                        Some(Err(e)) => (alive[l], failed[l]) = (false, Some(e)),
                        None => {}
                    }
                }
            }
            None => {
                let y_torsion = torsion.predict(&ft);
                for l in 0..L {
                    if !alive[l] {
                        continue;
                    }
                    let r = runs[l].as_mut().unwrap();
                    let v_free = torsion.bit_velocity_at(l, y_torsion[l]) + r.bit.omega();
                    passes[l] = Some(r.bit.without_axial(f_app[l], v_free, &r.torsion.drive));
                }
            }
        }
        let force = |l: usize, f: fn(&BitPasses) -> f64| match passes[l] {
            Some(p) if alive[l] => -f(&p),
            _ => 0.0,
        };
        let g_axial: [f64; L] = std::array::from_fn(|l| force(l, |p| p.ax.wob));
        let g_torsion: [f64; L] = std::array::from_fn(|l| force(l, |p| p.bit.applied_torque_nm));
        match axial.as_mut() {
            Some(ax) => LaneField::correct_pair(ax, &g_axial, &mut torsion, &g_torsion),
            None => torsion.correct(&g_torsion),
        }
        for l in 0..L {
            if !alive[l] {
                continue;
            }
            let r = runs[l].as_mut().unwrap();
            let p = passes[l].take().expect("a live lane's passes");
            let done = match axial.as_mut() {
                Some(ax) => r.bit.finish_step(
                    (k, t, f_app[l]),
                    p,
                    Some(&mut ax.lane(l)),
                    &mut torsion.lane(l),
                    &mut r.torsion.drive,
                ),
                None => r.bit.finish_step(
                    (k, t, f_app[l]),
                    p,
                    None::<&mut crate::newmark::Lane<'_, L>>,
                    &mut torsion.lane(l),
                    &mut r.torsion.drive,
                ),
            };
            match done {
                Ok(false) => {}
                // The lane's run is over: it steps on with the others, ignored.
                Ok(true) => alive[l] = false,
                Err(e) => (alive[l], failed[l]) = (false, Some(e)),
            }
        }
        if !alive.iter().any(|&a| a) {
            break;
        }
    }
    finished(runs, failed, |r| r.bit.record.finish())
}

/// The lanes' fields of a batch, gathered from each lane's own set-up (`fields` gives a
/// run's torsional field and its axial one): a lane that failed at set-up steps with the
/// first good lane's state, ignored. `None` when no lane could start.
fn gather<const L: usize, R>(
    runs: &[Result<R, SimError>],
    fields: impl Fn(&R) -> (&Field<SparseCholesky>, Option<&Field<SparseCholesky>>),
) -> Option<(LaneField<L>, Option<LaneField<L>>)> {
    let first = runs.iter().position(|r| r.is_ok())?;
    let good: Vec<(&Field<SparseCholesky>, Option<&Field<SparseCholesky>>)> = (0..L)
        .map(|l| fields(runs[l].as_ref().unwrap_or_else(|_| runs[first].as_ref().expect("a good lane"))))
        .collect();
    let torsion = LaneField::<L>::new(&std::array::from_fn(|l| good[l].0));
    let axial =
        good[0].1.is_some().then(|| LaneField::<L>::new(&std::array::from_fn(|l| good[l].1.unwrap())));
    Some((torsion, axial))
}

/// Each lane's result: its set-up's error, the error it failed with, or its run's
/// metrics (`finish`).
fn finished<R>(
    runs: Vec<Result<R, SimError>>,
    failed: Vec<Option<SimError>>,
    finish: impl Fn(R) -> Run,
) -> Vec<Result<Run, SimError>> {
    runs.into_iter()
        .zip(failed)
        .map(|(r, e)| match (r, e) {
            (Err(e), _) | (Ok(_), Some(e)) => Err(e),
            (Ok(r), None) => Ok(finish(r)),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{batch_lanes, best_width};

    #[test]
    fn the_default_width_is_the_fastest_measured_for_the_cpu() {
        assert_eq!(best_width(true, true), 4);
        assert_eq!(best_width(true, false), 8);
        assert_eq!(best_width(false, false), 2);
    }

    #[test]
    fn a_batch_of_eight_lanes_with_four_runs_or_fewer_fills_four() {
        for len in 2..=4 {
            assert_eq!(batch_lanes(8, len), 4);
        }
        for len in 5..=8 {
            assert_eq!(batch_lanes(8, len), 8);
        }
        for len in 2..=4 {
            assert_eq!(batch_lanes(4, len), 4);
        }
        assert_eq!(batch_lanes(2, 2), 2);
    }
}
