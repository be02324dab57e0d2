//! Which steps a run measures, and when a run is done (docs/model.md section 6.1): the
//! fixed window skip_s < t <= duration_s, or the steady-state search over consecutive
//! blocks. The [`Recorder`] keeps a run's statistics, its decimated time series and its
//! first breakaway; the three step loops (Hertz, RGD, lanes) record through it.

use crate::metrics::{Accumulator, Metrics, RPM_PER_RAD_S, Run, Sample, TimeSeries};
use crate::model::{Simulation, Steady, Window};

/// Index of the first step of the metrics window: the smallest k with k dt > skip_s.
pub(crate) fn first_window_step(skip_s: f64, dt_s: f64) -> u64 {
    let mut k = (skip_s / dt_s).floor() as u64;
    while k > 0 && (k - 1) as f64 * dt_s > skip_s {
        k -= 1;
    }
    while k as f64 * dt_s <= skip_s {
        k += 1;
    }
    k
}

/// Whether two windows' metrics agree within `tolerance` of each metric's scale
/// (docs/model.md section 6.1): the same regime; the severity, stick fraction and bit
/// speeds within `tolerance` of 1, 1 and the table speed; the peak torques, the peak
/// WOB, the period and the rate of penetration relative to the larger of the two; the
/// least WOB relative to the peak WOB.
pub fn agree(a: &Metrics, b: &Metrics, tolerance: f64, table_speed_rpm: f64) -> bool {
    let within = |x: f64, y: f64, scale: f64| (x - y).abs() <= tolerance * scale;
    let relative = |x: f64, y: f64| within(x, y, x.abs().max(y.abs()));
    let speed = table_speed_rpm.abs();
    let period = match (a.stick_slip_period_s, b.stick_slip_period_s) {
        (Some(x), Some(y)) => relative(x, y),
        (None, None) => true,
        _ => false,
    };
    a.regime == b.regime
        && period
        && within(a.severity, b.severity, 1.0)
        && within(a.stick_fraction, b.stick_fraction, 1.0)
        && within(a.max_bit_speed_rpm, b.max_bit_speed_rpm, speed)
        && within(a.min_bit_speed_rpm, b.min_bit_speed_rpm, speed)
        && within(a.mean_bit_speed_rpm, b.mean_bit_speed_rpm, speed)
        && relative(a.peak_bit_torque_nm, b.peak_bit_torque_nm)
        && relative(a.peak_surface_torque_nm, b.peak_surface_torque_nm)
        && relative(a.peak_drive_torque_nm, b.peak_drive_torque_nm)
        && relative(a.peak_wob_n, b.peak_wob_n)
        && within(a.min_wob_n, b.min_wob_n, a.peak_wob_n.abs().max(b.peak_wob_n.abs()))
        && relative(a.rop_m_per_h, b.rop_m_per_h)
}

/// Adds step `k` to a window `whole` and to its second half `second` (from step
/// `half`). The first half, `first`, is the window so far when the second begins: a
/// copy then (the same sums in the same order), so a step in the first half adds to
/// one accumulator, not two.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn add_halved(
    k: u64,
    half: u64,
    whole: &mut Accumulator,
    first: &mut Accumulator,
    second: &mut Accumulator,
    sample: &Sample,
    was_stuck: bool,
    saturated: bool,
) {
    if k == half {
        *first = whole.clone();
    }
    whole.add(sample, was_stuck, saturated);
    if k >= half {
        second.add(sample, was_stuck, saturated);
    }
}

/// The window's bookkeeping, by mode. (One per run, read at every step: its
/// accumulators stay inline rather than behind a box.)
#[allow(clippy::large_enum_variant)]
enum Mode {
    /// The fixed window from step `start` to `end`; its second half from step `half`,
    /// whose statistics go to `second`. The first half's, `first`, are a copy of the
    /// window's taken as the second half begins (the same sums in the same order).
    Fixed { start: u64, half: u64, end: u64, tolerance: f64, first: Accumulator, second: Accumulator },
    /// The search: blocks of at least `min_steps`, each closed at a stick onset when the
    /// bit sticks (or after `2 min_steps`); `previous` is the last closed block. `late`
    /// holds the second half of the longest run (from step `late_start`), and `quarters`
    /// its two halves (the second from step `late_half`; the first a copy of `late` as
    /// the second begins): the window of a run that reaches the cap.
    Search {
        steady: Steady,
        min_steps: u64,
        end: u64,
        block_steps: u64,
        previous: Option<Metrics>,
        late_start: u64,
        late_half: u64,
        late: Accumulator,
        quarters: [Accumulator; 2],
    },
}

/// What a run keeps of its steps: the window's statistics, the decimated time series
/// and the first breakaway; shared by the step loops.
pub(crate) struct Recorder {
    /// The fixed window, or the search's current block.
    acc: Accumulator,
    mode: Mode,
    series: Option<TimeSeries>,
    every: u64,
    dt: f64,
    omega: f64,
    drilling: Option<(f64, f64)>,
    first_slip_s: Option<f64>,
    /// The search's result once it has one: the metrics and whether they are steady.
    done: Option<(Metrics, bool)>,
}

impl Recorder {
    /// Keeps every `every`-th step (0: none) of `sim`, and the statistics of its window;
    /// `drilling` as for [`Accumulator::new`]. `start` is the state at t = 0.
    pub fn new(
        sim: &Simulation,
        every: u64,
        omega: f64,
        drilling: Option<(f64, f64)>,
        start: &Sample,
    ) -> Recorder {
        let end = sim.steps();
        let mut series = (every > 0).then(|| TimeSeries::with_capacity((end / every.max(1) + 1) as usize));
        if let Some(ts) = series.as_mut() {
            ts.push(start);
        }
        let fresh = || Accumulator::new(omega, sim.dt_s, drilling);
        let mode = match sim.window() {
            Window::Fixed { skip_s, .. } => {
                let start = first_window_step(skip_s, sim.dt_s);
                let half = start + (end + 1 - start.min(end + 1)) / 2;
                Mode::Fixed {
                    start,
                    half,
                    end,
                    tolerance: sim.steady.tolerance,
                    first: fresh(),
                    second: fresh(),
                }
            }
            Window::Search(steady) => Mode::Search {
                steady,
                min_steps: ((steady.window_s / sim.dt_s).round() as u64).max(1),
                end,
                block_steps: 0,
                previous: None,
                late_start: end / 2 + 1,
                late_half: end / 2 + 1 + (end - end / 2) / 2,
                late: fresh(),
                quarters: [fresh(), fresh()],
            },
        };
        Recorder {
            acc: fresh(),
            mode,
            series,
            every,
            dt: sim.dt_s,
            omega,
            drilling,
            first_slip_s: None,
            done: None,
        }
    }

    /// Records step `k` (at t = k dt): its sample, whether the bit was stuck the step
    /// before, whether the drive was at its limit, and the breakaway fraction of a
    /// breakaway step (the first one is interpolated within its step). Returns whether
    /// the run is done: the search has found its steady window (the step is then not
    /// part of it), or this was the last step.
    #[inline(always)]
    pub fn step(
        &mut self,
        k: u64,
        sample: &Sample,
        was_stuck: bool,
        saturated: bool,
        breakaway: Option<f64>,
    ) -> bool {
        if let Some(f) = breakaway
            && self.first_slip_s.is_none()
        {
            self.first_slip_s = Some(sample.t_s - self.dt * (1.0 - f));
        }
        if self.every > 0
            && k.is_multiple_of(self.every)
            && let Some(ts) = self.series.as_mut()
        {
            ts.push(sample);
        }
        match &mut self.mode {
            Mode::Fixed { start, half, end, first, second, .. } => {
                if k >= *start {
                    add_halved(k, *half, &mut self.acc, first, second, sample, was_stuck, saturated);
                }
                k >= *end
            }
            Mode::Search { min_steps, block_steps, .. } => {
                let onset = sample.stuck && !was_stuck;
                if *block_steps >= 2 * *min_steps
                    || (*block_steps >= *min_steps && (self.acc.onsets() == 0 || onset))
                {
                    self.close_block();
                    if self.done.is_some() {
                        return true;
                    }
                }
                let Mode::Search { block_steps, end, late_start, late_half, late, quarters, .. } =
                    &mut self.mode
                else {
                    unreachable!()
                };
                *block_steps += 1;
                let last = k >= *end;
                self.acc.add(sample, was_stuck, saturated);
                if k >= *late_start {
                    let [q0, q1] = quarters;
                    add_halved(k, *late_half, late, q0, q1, sample, was_stuck, saturated);
                }
                last
            }
        }
    }

    /// Closes the search's current block: done if it agrees with the one before, else
    /// it becomes the one before and a new block begins.
    #[cold]
    fn close_block(&mut self) {
        let Mode::Search { steady, block_steps, previous, .. } = &mut self.mode else { return };
        let block = self.acc.finish(self.first_slip_s);
        let speed_rpm = self.omega * RPM_PER_RAD_S;
        if previous.as_ref().is_some_and(|p| agree(p, &block, steady.tolerance, speed_rpm)) {
            self.done = Some((block, true));
            return;
        }
        *previous = Some(block);
        *block_steps = 0;
        self.acc = Accumulator::new(self.omega, self.dt, self.drilling);
    }

    /// The run's metrics and series.
    pub fn finish(self) -> Run {
        let metrics = match (self.done, self.mode) {
            (Some((metrics, steady)), _) => Metrics { steady, ..metrics },
            (None, Mode::Fixed { first, second, tolerance, .. }) => {
                let (a, b) = (first.finish(self.first_slip_s), second.finish(self.first_slip_s));
                let steady = agree(&a, &b, tolerance, self.omega * RPM_PER_RAD_S);
                Metrics { steady, ..self.acc.finish(self.first_slip_s) }
            }
            // The cap. A last block of a whole window that agrees with the one before is
            // the steady window, as it would have been one step later. Otherwise the run
            // is measured over the second half of its time, which holds the most cycles of
            // whatever it does; steady if that window's halves agree (a state that repeats
            // over more than a block, such as cycles that alternate), not steady if not.
            (None, Mode::Search { steady, min_steps, block_steps, previous, late, quarters, .. }) => {
                let speed_rpm = self.omega * RPM_PER_RAD_S;
                let current = self.acc.finish(self.first_slip_s);
                match previous {
                    Some(p)
                        if block_steps >= min_steps && agree(&p, &current, steady.tolerance, speed_rpm) =>
                    {
                        Metrics { steady: true, ..current }
                    }
                    _ => {
                        let halves = quarters.map(|q| q.finish(self.first_slip_s));
                        let settled = agree(&halves[0], &halves[1], steady.tolerance, speed_rpm);
                        Metrics { steady: settled, ..late.finish(self.first_slip_s) }
                    }
                }
            }
        };
        Run { metrics, timeseries: self.series }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_window_step_is_the_first_after_skip() {
        for (skip, dt) in [(20.0, 1e-3), (0.0, 1e-3), (0.3, 0.1), (7.0, 0.7), (1e-9, 1e-3)] {
            let k = first_window_step(skip, dt);
            assert!(k as f64 * dt > skip && (k - 1) as f64 * dt <= skip, "{skip} {dt}: {k}");
        }
        assert_eq!(first_window_step(0.0, 1e-3), 1);
    }

    /// A sample of a made-up run at step k: speeds and torques that stick and slip, so
    /// that every sum, extreme and count of the statistics moves.
    fn made_up(k: u64, dt: f64) -> Sample {
        let t = k as f64 * dt;
        let x = (0.37 * k as f64).sin() + 0.3 * (1.9 * k as f64).cos();
        Sample {
            t_s: t,
            bit_speed_rad_s: x * 7.0,
            bit_torque_nm: 1e3 * x + 0.1 * k as f64,
            surface_torque_nm: 2e3 * (1.0 - x),
            drive_torque_nm: 5e2 * x * x,
            drive_speed_rad_s: 6.0 + x,
            wob_n: 1e5 * (0.2 + x),
            stuck: x < -0.4,
            ..Sample::at_rest(6.0)
        }
    }

    /// The statistics that the recorder keeps of steps `from..=to`, accumulated apart.
    fn apart(from: u64, to: u64, dt: f64) -> Metrics {
        let mut acc = Accumulator::new(6.0, dt, None);
        for k in from..=to {
            acc.add(&made_up(k, dt), made_up(k - 1, dt).stuck, k % 7 == 0);
        }
        acc.finish(None)
    }

    #[test]
    fn the_first_half_copied_is_the_first_half_accumulated() {
        // The fixed window: steps 301..=1000, its second half from step 651.
        let dt = 0.01;
        let sim = Simulation::fixed(10.0, dt, 3.0, 10);
        let mut r = Recorder::new(&sim, 0, 6.0, None, &Sample::at_rest(6.0));
        let mut k = 1;
        while !r.step(k, &made_up(k, dt), made_up(k - 1, dt).stuck, k % 7 == 0, None) {
            k += 1;
        }
        let Mode::Fixed { start, half, ref first, ref second, .. } = r.mode else { unreachable!() };
        assert_eq!((start, half, k), (301, 651, 1000));
        assert_eq!(first.finish(None), apart(301, 650, dt));
        assert_eq!(second.finish(None), apart(651, 1000, dt));
        assert_eq!(r.acc.finish(None), apart(301, 1000, dt));
        // The search that reaches its cap: the late window's halves.
        let mut sim = sim;
        (sim.duration_s, sim.skip_s) = (None, None);
        sim.steady = Steady { window_s: 1.0, tolerance: 1e-12, max_duration_s: 10.0 };
        let mut r = Recorder::new(&sim, 0, 6.0, None, &Sample::at_rest(6.0));
        let mut k = 1;
        while !r.step(k, &made_up(k, dt), made_up(k - 1, dt).stuck, k % 7 == 0, None) {
            k += 1;
        }
        assert!(r.done.is_none(), "blocks this strict never agree");
        let Mode::Search { late_start, late_half, ref late, ref quarters, .. } = r.mode else {
            unreachable!()
        };
        assert_eq!((late_start, late_half, k), (501, 751, 1000));
        assert_eq!(late.finish(None), apart(501, 1000, dt));
        assert_eq!(quarters[0].finish(None), apart(501, 750, dt));
        assert_eq!(quarters[1].finish(None), apart(751, 1000, dt));
    }

    fn metrics(severity: f64, torque: f64, period: Option<f64>) -> Metrics {
        let mut acc = Accumulator::new(1.0, 1e-3, None);
        acc.add(&Sample::at_rest(1.0), true, false);
        Metrics { severity, peak_surface_torque_nm: torque, stick_slip_period_s: period, ..acc.finish(None) }
    }

    #[test]
    fn blocks_agree_within_the_tolerance_of_each_scale() {
        let a = metrics(0.5, 4000.0, Some(4.0));
        assert!(agree(&a, &metrics(0.5 + 0.009, 4000.0 * 1.009, Some(4.0 * 1.009)), 0.01, 60.0));
        // Severity on the scale 1, torque and period relative to the larger.
        assert!(!agree(&a, &metrics(0.5 + 0.011, 4000.0, Some(4.0)), 0.01, 60.0));
        assert!(!agree(&a, &metrics(0.5, 4000.0 * 1.011, Some(4.0)), 0.01, 60.0));
        assert!(!agree(&a, &metrics(0.5, 4000.0, Some(4.0 * 1.011)), 0.01, 60.0));
        // A period on one side only, another regime, a NaN: no agreement.
        assert!(!agree(&a, &metrics(0.5, 4000.0, None), 0.01, 60.0));
        assert!(!agree(&a, &Metrics { regime: crate::metrics::Regime::StickSlip, ..a.clone() }, 0.01, 60.0));
        assert!(!agree(&a, &metrics(f64::NAN, 4000.0, Some(4.0)), 0.01, 60.0));
        assert!(agree(&a, &a, 0.01, 60.0));
    }
}
