//! The grid of a study (docs/study.md section 1): its axes, each a field of the model
//! with its values, crossed in full factorial (the first axis varies slowest), and the
//! grid points checked as models before anything runs.

use crate::error::StudyError;
use crate::params::{Base, Misfit, Param};
use crate::spec::{Axis, Study};

/// A grid of up to this many points is checked point by point before it runs; a
/// larger one value by value (docs/study.md, limits).
pub const MAX_CHECKED_POINTS: u64 = 100_000;

/// Most values one grid axis may have.
pub const MAX_AXIS_VALUES: u64 = 1_000_000;

/// The values of one grid axis, checked (`path` is where the axis was written).
pub fn axis_values(axis: &Axis, path: &str) -> Result<Vec<f64>, StudyError> {
    let finite = |x: f64, field: &str| {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(StudyError::invalid(format!("{path}.{field}"), format!("must be a finite number, got {x}")))
        }
    };
    let values = match axis {
        // A choice field's values are the indices of its names.
        Axis::Choices(names) => (0..names.len()).map(|i| i as f64).collect(),
        Axis::List(values) => {
            if values.is_empty() {
                return Err(StudyError::invalid(path, "an empty list: give at least one value"));
            }
            values.clone()
        }
        Axis::Steps(a) => {
            let (from, to) = (finite(a.from, "from")?, finite(a.to, "to")?);
            if a.steps == 0 || a.steps > MAX_AXIS_VALUES {
                return Err(StudyError::invalid(
                    format!("{path}.steps"),
                    format!("must be between 1 and {MAX_AXIS_VALUES}, got {}", a.steps),
                ));
            }
            if a.steps == 1 {
                vec![from]
            } else {
                let n = a.steps - 1;
                (0..=n).map(|i| if i == n { to } else { from + (to - from) * i as f64 / n as f64 }).collect()
            }
        }
        Axis::Step(a) => {
            let (from, to, step) = (finite(a.from, "from")?, finite(a.to, "to")?, finite(a.step, "step")?);
            if step == 0.0 || (to - from) * step < 0.0 {
                return Err(StudyError::invalid(
                    format!("{path}.step"),
                    format!("must lead from `from` ({from}) towards `to` ({to}), got {step}"),
                ));
            }
            // Counted in f64 first: a tiny step's count saturates a u64 (and wrapped to 0).
            let intervals = ((to - from) / step + 1e-9).floor();
            if intervals >= MAX_AXIS_VALUES as f64 {
                let count = if intervals < 1e15 {
                    (intervals as u64 + 1).to_string()
                } else {
                    format!("{:.3e}", intervals + 1.0)
                };
                return Err(StudyError::invalid(
                    format!("{path}.step"),
                    format!("gives {count} values; at most {MAX_AXIS_VALUES} are allowed"),
                ));
            }
            let count = intervals as u64 + 1;
            (0..count).map(|i| from + step * i as f64).collect()
        }
    };
    if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
        return Err(StudyError::invalid(path, format!("values must be finite, got {bad}")));
    }
    Ok(values)
}

/// A grid's axes, each a parameter with its values, in file order.
pub type Axes = Vec<(Param, Vec<f64>)>;

/// The grid's axes of `study`, checked (each resolves, its values fit its field), in
/// file order, and the number of grid points they make.
pub fn axes(study: &Study, base: &Base) -> Result<(Axes, u64), StudyError> {
    let mut grid = Vec::new();
    let mut points: u64 = 1;
    for (path, axis) in study.grid.iter() {
        let at = format!("grid.{path}");
        let param = match axis {
            Axis::Choices(names) => base.resolve_choice(path, "grid", names)?,
            _ => base.resolve(path, "grid")?,
        };
        let values = axis_values(axis, &at)?;
        if let Some((bad, misfit)) = values.iter().find_map(|&v| param.setting(v).err().map(|m| (v, m))) {
            let why = match misfit {
                Misfit::NotBoolean => format!("`{path}` is a boolean: give 0 (false) or 1 (true), got {bad}"),
                _ => format!("`{path}` is an integer field; got {bad}"),
            };
            return Err(StudyError::invalid(at, why));
        }
        points = points
            .checked_mul(values.len() as u64)
            .ok_or_else(|| StudyError::invalid("grid", "the grid has more points than can be counted"))?;
        grid.push((param, values));
    }
    Ok((grid, points))
}

/// The grid points to check as models before a study runs: every point of a grid of
/// up to [`MAX_CHECKED_POINTS`]; of a larger one every value of each axis with the
/// other axes at their first value (a point that only a combination makes invalid is
/// then a failed row when it runs), so that `validate` of 10^12 points answers at once.
pub fn checked_points(grid: &[(Param, Vec<f64>)], points: u64) -> Vec<u64> {
    if points <= MAX_CHECKED_POINTS {
        return (0..points).collect();
    }
    let mut checked = Vec::new();
    let mut stride = 1u64;
    for (_, axis) in grid.iter().rev() {
        checked.extend((0..axis.len() as u64).map(|i| i * stride));
        stride *= axis.len() as u64;
    }
    checked.sort_unstable();
    checked.dedup();
    checked
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_expand_inclusively() {
        let s = |text: &str| axis_values(&serde_json::from_str(text).unwrap(), "grid.x").unwrap();
        assert_eq!(s(r#"{"from": 30, "to": 150, "steps": 5}"#), vec![30.0, 60.0, 90.0, 120.0, 150.0]);
        assert_eq!(s(r#"{"from": 0, "to": 1, "step": 0.25}"#), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(s(r#"{"from": 1, "to": 0, "step": -0.5}"#), vec![1.0, 0.5, 0.0]);
        assert_eq!(s("[3, 1, 2]"), vec![3.0, 1.0, 2.0]);
        let bad =
            |text: &str| axis_values(&serde_json::from_str(text).unwrap(), "grid.x").unwrap_err().to_string();
        assert!(bad(r#"{"from": 2, "to": 1, "step": 0.5}"#).starts_with("grid.x.step: must lead"));
        // A step so small that its count overflows (it once saturated and wrapped to 0
        // values, and the study had no sample).
        for step in ["1e-300", "5e-324"] {
            let e = bad(&format!(r#"{{"from": 30, "to": 150, "step": {step}}}"#));
            assert!(e.contains("at most 1000000 are allowed"), "{step}: {e}");
        }
        assert!(bad(r#"{"from": 1, "to": 2, "steps": 0}"#).starts_with("grid.x.steps"));
        assert!(bad("[]").starts_with("grid.x: an empty list"));
    }
}
