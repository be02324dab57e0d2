//! The one list of column names: of runs.parquet, summary.parquet, sensitivity.parquet
//! and the time series (docs/study.md section 2). The tables, the summary, the
//! sensitivity analysis, `inspect` and the figures all take their names from here, so
//! adding a metric is one entry in [`METRICS`].

use stickslip_dynamics::{Metrics, TimeSeries};

/// The sample's index.
pub const SAMPLE: &str = "sample";
/// The sample's grid point.
pub const GRID_POINT: &str = "grid_point";
/// The sample's replicate of the random design.
pub const REPLICATE: &str = "replicate";
/// A sensitivity study's block of Saltelli's design (`A`, `B` or `AB`).
pub const DESIGN_BLOCK: &str = "design_block";
/// The parameter whose column an `AB` row takes from B.
pub const DESIGN_COLUMN: &str = "design_column";
/// The row of Saltelli's design.
pub const DESIGN_ROW: &str = "design_row";
/// The bit's regime: one of [`Regime`](stickslip_dynamics::Regime)'s names, or
/// [`FAILED`].
pub const REGIME: &str = "regime";
/// `ok` or `failed` ([`OK`], [`FAILED`]).
pub const STATUS: &str = "status";
/// Why a sample failed (null when it ran).
pub const ERROR: &str = "error";
/// Wall time of the sample, s: the one column that differs between identical runs.
pub const WALL_TIME: &str = "wall_time_s";
/// The status of a sample that ran.
pub const OK: &str = "ok";
/// The status, and the regime, of a sample that failed.
pub const FAILED: &str = "failed";
/// The regime of a sample in stick-slip.
pub const STICK_SLIP: &str = "stick_slip";

/// The parameter column of the table speed, rpm: the x axis of the figures where it
/// is a grid axis.
pub const TABLE_SPEED: &str = "table.speed_rpm";

/// A calibration's generation (runs, posterior and calibration.parquet).
pub const GENERATION: &str = "generation";
/// A calibration's proposal within its generation (runs.parquet).
pub const PROPOSAL: &str = "proposal";
/// A calibration's model: the values of its choice fields (`bit.law=stribeck`).
pub const MODEL: &str = "model";
/// A calibration run's scaled distance from the log's statistics.
pub const DISTANCE: &str = "distance";
/// Whether a calibration run is a particle of its generation.
pub const ACCEPTED: &str = "accepted";
/// posterior.parquet: the particle's number in its generation.
pub const PARTICLE: &str = "particle";
/// posterior.parquet: the particle's normalised importance weight.
pub const WEIGHT: &str = "weight";
/// predictive.parquet: `observed` (the log) or `posterior` (a draw's run).
pub const SOURCE: &str = "source";
/// predictive.parquet: the posterior draw's number.
pub const DRAW: &str = "draw";
/// calibration.parquet: what a row describes (`model`, `parameter`, `generation`).
pub const KIND: &str = "kind";

/// runs.parquet of a boundary study: `scan` or `bisect`.
pub const STAGE: &str = "stage";
/// The stage of a scan run.
pub const SCAN: &str = "scan";
/// The stage of a bisection run.
pub const BISECT: &str = "bisect";

/// boundary.parquet: the transition's number on its line (0, 1, ... up the axis).
pub const TRANSITION: &str = "transition";
/// boundary.parquet: the regime below the transition.
pub const FROM_REGIME: &str = "from_regime";
/// boundary.parquet: the regime above it.
pub const TO_REGIME: &str = "to_regime";
/// boundary.parquet: the bracket's lower end (a run in `from_regime`), named in the
/// axis's unit by [`on_axis`] (`lower_rpm`).
pub const LOWER: &str = "lower";
/// boundary.parquet: the bracket's upper end (a run in `to_regime`), `upper_rpm`.
pub const UPPER: &str = "upper";
/// boundary.parquet: the bracket's midpoint, `critical_rpm`; boundary_summary.parquet:
/// its statistics (`critical_rpm_p50`).
pub const CRITICAL: &str = "critical";

/// The units a field's name carries as its suffix, each with how a figure or a table
/// writes it, the longer suffixes first (`_rad_s` before `_s`).
pub const UNITS: [(&str, &str); 13] = [
    ("rad_s", "rad/s"),
    ("m_h", "m/h"),
    ("kg_m3", "kg/m³"),
    ("kg_m2", "kg m²"),
    ("rpm", "rpm"),
    ("nm", "N m"),
    ("pa", "Pa"),
    ("kg", "kg"),
    ("deg", "deg"),
    ("rad", "rad"),
    ("m", "m"),
    ("n", "N"),
    ("s", "s"),
];

/// The unit suffix of a parameter path's last field (`table.speed_rpm`: `rpm`), with
/// how it is written, or none (`bit.friction`).
pub fn unit_of(path: &str) -> Option<(&'static str, &'static str)> {
    let last = path.rsplit('.').next().unwrap_or(path);
    UNITS.iter().find(|(u, _)| last.strip_suffix(u).is_some_and(|stem| stem.ends_with('_'))).copied()
}

/// A boundary table's column of values on the boundary `axis`, named with the axis's
/// unit (issue 26: `critical` said no unit): `critical_rpm` for `table.speed_rpm`;
/// `critical_value` for an axis whose name carries no unit (`bit.friction`), so that
/// no name means two things (a bare `critical_n` would be the count of the summary's
/// statistics, and is the critical load in N over `wob.static_n`).
pub fn on_axis(name: &str, axis: &str) -> String {
    match unit_of(axis) {
        Some((unit, _)) => format!("{name}_{unit}"),
        None => format!("{name}_value"),
    }
}
/// boundary.parquet: whether the bisection reached the tolerance.
pub const CONVERGED: &str = "converged";
/// boundary_summary.parquet: replicates per grid point.
pub const REPLICATES: &str = "replicates";
/// boundary_summary.parquet: replicates with more than one transition.
pub const MULTIPLE_TRANSITIONS: &str = "multiple_transitions";
/// boundary_summary.parquet: replicates in stick-slip at every scan point.
pub const ALWAYS_STICK_SLIP: &str = "always_stick_slip";
/// boundary_summary.parquet: replicates in stick-slip at no scan point.
pub const NEVER_STICK_SLIP: &str = "never_stick_slip";
/// boundary_summary.parquet: replicates with a transition but in stick-slip at the
/// top of the range (their stick-slip does not stop inside it).
pub const STICK_SLIP_ABOVE: &str = "stick_slip_above";
/// boundary_summary.parquet: brackets whose bisection a failed run stopped.
pub const UNCONVERGED: &str = "unconverged";
/// boundary_summary.parquet: stretches of the grid point's lines where a window of
/// another regime may hide unseen.
pub const SUSPECTED_WINDOWS: &str = "suspected_windows";
/// boundary_summary.parquet: those stretches, `replicate r: lower to upper (why)`,
/// joined by `; ` (null where there is none).
pub const SUSPECTED: &str = "suspected";

/// How a metric is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Float64.
    Real,
    /// Int64 (a count).
    Count,
    /// Boolean (a flag, read as 1 or 0).
    Flag,
}

/// One metric column of runs.parquet: its name (the field's name in
/// [`Metrics`]), its type and how to read it.
#[derive(Clone, Copy)]
pub struct Metric {
    /// The column's name.
    pub name: &'static str,
    /// Its type.
    pub kind: Kind,
    /// Its value for a sample that ran (`None`: undefined, such as the period of a run
    /// without two stick onsets).
    pub get: fn(&Metrics) -> Option<f64>,
}

/// Every metric column of runs.parquet, after `regime`, in table order.
pub const METRICS: [Metric; 32] = [
    Metric { name: "stick_slip_period_s", kind: Kind::Real, get: |m| m.stick_slip_period_s },
    Metric { name: STICK_SLIP_CYCLES, kind: Kind::Count, get: |m| Some(m.stick_slip_cycles as f64) },
    Metric { name: "stick_fraction", kind: Kind::Real, get: |m| Some(m.stick_fraction) },
    Metric { name: "peak_bit_torque_nm", kind: Kind::Real, get: |m| Some(m.peak_bit_torque_nm) },
    Metric { name: "peak_surface_torque_nm", kind: Kind::Real, get: |m| Some(m.peak_surface_torque_nm) },
    Metric { name: "severity", kind: Kind::Real, get: |m| Some(m.severity) },
    Metric { name: "max_bit_speed_rpm", kind: Kind::Real, get: |m| Some(m.max_bit_speed_rpm) },
    Metric { name: "min_bit_speed_rpm", kind: Kind::Real, get: |m| Some(m.min_bit_speed_rpm) },
    Metric { name: "mean_bit_speed_rpm", kind: Kind::Real, get: |m| Some(m.mean_bit_speed_rpm) },
    Metric { name: "peak_wob_n", kind: Kind::Real, get: |m| Some(m.peak_wob_n) },
    Metric { name: "min_wob_n", kind: Kind::Real, get: |m| Some(m.min_wob_n) },
    Metric { name: "bounce_fraction", kind: Kind::Real, get: |m| Some(m.bounce_fraction) },
    Metric { name: "first_slip_s", kind: Kind::Real, get: |m| m.first_slip_s },
    Metric { name: "mean_drive_torque_nm", kind: Kind::Real, get: |m| Some(m.mean_drive_torque_nm) },
    Metric { name: PEAK_DRIVE_TORQUE, kind: Kind::Real, get: |m| Some(m.peak_drive_torque_nm) },
    Metric { name: "min_drive_torque_nm", kind: Kind::Real, get: |m| Some(m.min_drive_torque_nm) },
    Metric { name: SATURATION, kind: Kind::Real, get: |m| Some(m.torque_saturation_fraction) },
    Metric { name: "mean_drive_speed_rpm", kind: Kind::Real, get: |m| Some(m.mean_drive_speed_rpm) },
    Metric { name: "max_drive_speed_rpm", kind: Kind::Real, get: |m| Some(m.max_drive_speed_rpm) },
    Metric { name: "min_drive_speed_rpm", kind: Kind::Real, get: |m| Some(m.min_drive_speed_rpm) },
    Metric { name: "mean_wob_n", kind: Kind::Real, get: |m| Some(m.mean_wob_n) },
    Metric { name: "mean_bit_torque_nm", kind: Kind::Real, get: |m| Some(m.mean_bit_torque_nm) },
    Metric {
        name: "backward_rotation_fraction",
        kind: Kind::Real,
        get: |m| Some(m.backward_rotation_fraction),
    },
    Metric { name: ROP, kind: Kind::Real, get: |m| Some(m.rop_m_per_h) },
    Metric { name: "depth_drilled_m", kind: Kind::Real, get: |m| Some(m.depth_drilled_m) },
    Metric { name: "mean_depth_of_cut_m", kind: Kind::Real, get: |m| m.mean_depth_of_cut_m },
    Metric { name: MSE_BIT, kind: Kind::Real, get: |m| m.mse_bit_pa },
    Metric { name: "mse_surface_pa", kind: Kind::Real, get: |m| m.mse_surface_pa },
    Metric { name: "axial_stick_fraction", kind: Kind::Real, get: |m| m.axial_stick_fraction },
    Metric { name: STEADY, kind: Kind::Flag, get: |m| Some(f64::from(u8::from(m.steady))) },
    Metric { name: WINDOW_START, kind: Kind::Real, get: |m| Some(m.window_start_s) },
    Metric { name: WINDOW_END, kind: Kind::Real, get: |m| Some(m.window_end_s) },
];

/// Whether the window measured is the run's steady state (docs/model.md section 6.1).
pub const STEADY: &str = "steady";
/// The start of the window measured, s (exclusive).
pub const WINDOW_START: &str = "window_start_s";
/// The end of the window measured, s.
pub const WINDOW_END: &str = "window_end_s";

/// The stick-slip period, s.
pub const PERIOD: &str = "stick_slip_period_s";
/// The peak torque the table delivers, N m.
pub const PEAK_SURFACE_TORQUE: &str = "peak_surface_torque_nm";
/// The peak bit torque, N m.
pub const PEAK_BIT_TORQUE: &str = "peak_bit_torque_nm";
/// The severity, (max - min bit speed) / (2 Omega).
pub const SEVERITY: &str = "severity";
/// The stuck fraction of the metrics window.
pub const STICK_FRACTION: &str = "stick_fraction";
/// The stick onsets in the metrics window.
pub const STICK_SLIP_CYCLES: &str = "stick_slip_cycles";
/// The peak torque of the drive (the PI motor's, or the table's), N m.
pub const PEAK_DRIVE_TORQUE: &str = "peak_drive_torque_nm";
/// The fraction of the metrics window with the drive at its torque limit.
pub const SATURATION: &str = "torque_saturation_fraction";
/// The rate of penetration, m/h.
pub const ROP: &str = "rop_m_per_h";
/// The mechanical specific energy at the bit, Pa.
pub const MSE_BIT: &str = "mse_bit_pa";

/// The metrics summarised per grid point in summary.parquet, each with the statistics
/// of [`STATISTICS`].
pub const SUMMARISED: [&str; 9] = [
    PERIOD,
    PEAK_BIT_TORQUE,
    PEAK_SURFACE_TORQUE,
    SEVERITY,
    STICK_FRACTION,
    PEAK_DRIVE_TORQUE,
    SATURATION,
    ROP,
    MSE_BIT,
];

/// summary.parquet's statistics of each summarised metric, as column suffixes in table
/// order: the count, mean, standard deviation, p05, the median with its interval, and
/// p95 with its interval.
pub const STATISTICS: [&str; 10] =
    ["n", "mean", "std", "p05", "p50", "p50_lo", "p50_hi", "p95", "p95_lo", "p95_hi"];

/// The summary column of `statistic` (one of [`STATISTICS`]) of `metric`.
pub fn stat(metric: &str, statistic: &str) -> String {
    format!("{metric}_{statistic}")
}

/// summary.parquet: the samples of a grid point.
pub const SAMPLES: &str = "samples";
/// summary.parquet: the failed samples of a grid point.
pub const FAILED_SAMPLES: &str = "failed";
/// summary.parquet: the fraction of a grid point's samples that ran in stick-slip,
/// with its interval ([`PROBABILITY_LO`], [`PROBABILITY_HI`]).
pub const PROBABILITY: &str = "stick_slip_probability";
/// The lower bound of [`PROBABILITY`]'s interval.
pub const PROBABILITY_LO: &str = "stick_slip_probability_lo";
/// The upper bound of [`PROBABILITY`]'s interval.
pub const PROBABILITY_HI: &str = "stick_slip_probability_hi";

/// summary.parquet: the index of a grid point's value of grid axis `path` among that
/// axis's values (0, 1, ... in the order the study gives them).
pub fn axis_index(path: &str) -> String {
    format!("{path}_index")
}

/// The metrics a sensitivity analysis covers: `stick_slip` (1 for a run in stick-slip,
/// 0 otherwise) and every metric of [`METRICS`].
pub fn sensitivity_metrics() -> impl Iterator<Item = &'static str> {
    std::iter::once(STICK_SLIP).chain(METRICS.iter().map(|m| m.name))
}

/// sensitivity.parquet: the metric of a row.
pub const METRIC: &str = "metric";
/// sensitivity.parquet: the parameter of a row.
pub const PARAMETER: &str = "parameter";
/// sensitivity.parquet: the indices and their intervals, in table order.
pub const INDICES: [&str; 6] = ["S1", "S1_lo", "S1_hi", "ST", "ST_lo", "ST_hi"];
/// sensitivity.parquet: the point estimates of S1 and ST from the first N/4 and N/2
/// base rows (what a study of that size gives), to show whether the indices have settled.
pub const SETTLING: [&str; 4] = ["S1_N4", "ST_N4", "S1_N2", "ST_N2"];
/// sensitivity.parquet: the base rows the indices used.
pub const BASE_ROWS: &str = "n";
/// sensitivity.parquet: the base rows left out (a run without a value).
pub const MISSING: &str = "missing";
/// sensitivity.parquet: why a row has no indices.
pub const NOTE: &str = "note";

/// One column of a time series file: its name and how to read it from a
/// [`TimeSeries`].
#[derive(Clone, Copy)]
pub struct SeriesColumn {
    /// The column's name.
    pub name: &'static str,
    /// Its values (`None` for the boolean [`STUCK`] column).
    pub get: fn(&TimeSeries) -> Option<&[f64]>,
}

/// Time, s.
pub const T: &str = "t_s";
/// Bit speed, rpm.
pub const BIT_SPEED: &str = "bit_speed_rpm";
/// Bit angle, rad.
pub const BIT_ANGLE: &str = "bit_angle_rad";
/// Torque on the bit, N m.
pub const BIT_TORQUE: &str = "bit_torque_nm";
/// Torque in the top string element, N m.
pub const SURFACE_TORQUE: &str = "surface_torque_nm";
/// Drive speed, rpm.
pub const DRIVE_SPEED: &str = "drive_speed_rpm";
/// Drive torque, N m.
pub const DRIVE_TORQUE: &str = "drive_torque_nm";
/// Contact force, N.
pub const WOB: &str = "wob_n";
/// Whether the bit is stuck (Boolean).
pub const STUCK: &str = "stuck";

/// Every column of a time series file, in file order.
pub const SERIES: [SeriesColumn; 15] = [
    SeriesColumn { name: T, get: |t| Some(&t.t_s) },
    SeriesColumn { name: "table_angle_rad", get: |t| Some(&t.table_angle_rad) },
    SeriesColumn { name: BIT_ANGLE, get: |t| Some(&t.bit_angle_rad) },
    SeriesColumn { name: BIT_SPEED, get: |t| Some(&t.bit_speed_rpm) },
    SeriesColumn { name: BIT_TORQUE, get: |t| Some(&t.bit_torque_nm) },
    SeriesColumn { name: SURFACE_TORQUE, get: |t| Some(&t.surface_torque_nm) },
    SeriesColumn { name: DRIVE_SPEED, get: |t| Some(&t.drive_speed_rpm) },
    SeriesColumn { name: DRIVE_TORQUE, get: |t| Some(&t.drive_torque_nm) },
    SeriesColumn { name: WOB, get: |t| Some(&t.wob_n) },
    SeriesColumn { name: "bit_axial_displacement_m", get: |t| Some(&t.bit_axial_displacement_m) },
    SeriesColumn { name: "depth_of_cut_m", get: |t| Some(&t.depth_of_cut_m) },
    SeriesColumn { name: "cutting_force_n", get: |t| Some(&t.cutting_force_n) },
    SeriesColumn { name: "wear_flat_force_n", get: |t| Some(&t.wear_flat_force_n) },
    SeriesColumn { name: "hole_depth_m", get: |t| Some(&t.hole_depth_m) },
    SeriesColumn { name: STUCK, get: |_| None },
];

/// The column lists that README.md and docs/study.md print, made from the lists above:
/// each a marker's name and its text (names in backticks, comma-separated). The docs
/// hold each between `<!-- columns:NAME -->` and `<!-- /columns -->`, and a test checks
/// that they are these (`STICKSLIP_BLESS=1` rewrites them).
pub fn doc_lists() -> Vec<(&'static str, String)> {
    let list = |names: &mut dyn Iterator<Item = String>| {
        names.map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
    };
    vec![
        (
            "runs-metrics",
            list(&mut std::iter::once(REGIME).chain(METRICS.iter().map(|m| m.name)).map(String::from)),
        ),
        ("summary-metrics", list(&mut SUMMARISED.iter().map(|m| m.to_string()))),
        ("summary-statistics", list(&mut STATISTICS.iter().map(|s| format!("_{s}")))),
        ("series", list(&mut std::iter::once(SAMPLE).chain(SERIES.iter().map(|c| c.name)).map(String::from))),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 26, defect 10: boundary.parquet's `lower`, `upper` and `critical` named no
    /// unit; they take the boundary axis's.
    #[test]
    fn values_on_the_boundary_axis_are_named_in_its_unit() {
        assert_eq!(on_axis(CRITICAL, "table.speed_rpm"), "critical_rpm");
        assert_eq!(on_axis(LOWER, "wob.static_n"), "lower_n");
        assert_eq!(on_axis(UPPER, "bit.stribeck_speed_rad_s"), "upper_rad_s");
        assert_eq!(on_axis(CRITICAL, "bit.friction"), "critical_value");
        assert_ne!(stat(&on_axis(CRITICAL, "bit.friction"), "n"), on_axis(CRITICAL, "wob.static_n"));
        assert_eq!(unit_of("axial.feed_rate_m_h"), Some(("m_h", "m/h")));
        assert_eq!(unit_of("s"), None);
    }

    /// Issue 26, defect 8: the docs listed columns that had changed (runs.parquet had nine
    /// unlisted, the series four). The lists in README.md and docs/study.md are made from
    /// this file's; with STICKSLIP_BLESS=1 this test writes them.
    #[test]
    fn the_docs_list_the_columns_this_file_lists() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let lists = doc_lists();
        for (doc, wanted) in [
            ("README.md", &["runs-metrics", "summary-metrics", "series"][..]),
            ("docs/study.md", &["runs-metrics", "summary-metrics", "summary-statistics", "series"][..]),
        ] {
            let path = root.join(doc);
            let text = std::fs::read_to_string(&path).unwrap();
            let mut made = String::new();
            let mut rest = text.as_str();
            let mut found = Vec::new();
            while let Some(at) = rest.find("<!-- columns:") {
                let open_end = at + rest[at..].find("-->").expect("a marker ends") + 3;
                let name = rest[at + "<!-- columns:".len()..open_end - 3].trim();
                let close = open_end + rest[open_end..].find("<!-- /columns -->").expect("a block ends");
                let (_, text) = lists
                    .iter()
                    .find(|(n, _)| *n == name)
                    .unwrap_or_else(|| panic!("{doc}: no list `{name}`"));
                made.push_str(&rest[..open_end]);
                made.push_str(text);
                found.push(name.to_string());
                rest = &rest[close..];
            }
            made.push_str(rest);
            for name in wanted {
                assert!(found.iter().any(|f| f == name), "{doc} has no generated list `{name}`");
            }
            if std::env::var_os("STICKSLIP_BLESS").is_some() {
                std::fs::write(&path, &made).unwrap();
            } else {
                assert!(
                    made == text,
                    "{doc}: a column list differs from columns.rs (STICKSLIP_BLESS=1 cargo test rewrites it)"
                );
            }
        }
    }

    /// The metric columns are the fields of `Metrics` (which `simulate` prints as JSON),
    /// in the same order, so the two cannot drift apart.
    #[test]
    fn the_metric_columns_are_the_fields_of_metrics() {
        let m = Metrics {
            regime: stickslip_dynamics::Regime::Rotating,
            stick_slip_period_s: None,
            stick_slip_cycles: 0,
            stick_fraction: 0.0,
            peak_bit_torque_nm: 0.0,
            peak_surface_torque_nm: 0.0,
            severity: 0.0,
            max_bit_speed_rpm: 0.0,
            min_bit_speed_rpm: 0.0,
            mean_bit_speed_rpm: 0.0,
            peak_wob_n: 0.0,
            min_wob_n: 0.0,
            bounce_fraction: 0.0,
            mean_drive_torque_nm: 0.0,
            peak_drive_torque_nm: 0.0,
            min_drive_torque_nm: 0.0,
            torque_saturation_fraction: 0.0,
            mean_drive_speed_rpm: 0.0,
            max_drive_speed_rpm: 0.0,
            min_drive_speed_rpm: 0.0,
            mean_wob_n: 0.0,
            mean_bit_torque_nm: 0.0,
            backward_rotation_fraction: 0.0,
            rop_m_per_h: 0.0,
            depth_drilled_m: 0.0,
            mean_depth_of_cut_m: None,
            mse_bit_pa: None,
            mse_surface_pa: None,
            axial_stick_fraction: None,
            first_slip_s: None,
            steady: true,
            window_start_s: 0.0,
            window_end_s: 0.0,
        };
        let value = serde_json::to_value(&m).unwrap();
        let fields: Vec<&str> =
            value.as_object().unwrap().keys().map(String::as_str).filter(|k| *k != REGIME).collect();
        let mut names: Vec<&str> = METRICS.iter().map(|m| m.name).collect();
        let mut sorted = fields.clone();
        sorted.sort();
        names.sort();
        assert_eq!(names, sorted);
    }
}
