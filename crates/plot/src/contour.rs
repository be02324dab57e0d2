//! A level line of a field sampled on a rectangular grid (marching squares, linear
//! interpolation along cell edges): the stick-slip boundary of the maps.

/// A segment of a contour, from one point (x, y) to another.
pub type Segment = ((f64, f64), (f64, f64));

/// Where `level` is crossed on the edge from (x0, v0) to (x1, v1), if it is.
fn crossing(x0: f64, v0: f64, x1: f64, v1: f64, level: f64) -> Option<f64> {
    if !(v0.is_finite() && v1.is_finite()) || (v0 < level) == (v1 < level) {
        return None;
    }
    Some(x0 + (level - v0) / (v1 - v0) * (x1 - x0))
}

/// The segments of the contour at `level` of `values[j][i]` sampled at (xs[i], ys[j]).
/// In each grid cell the crossings of its four edges are joined in pairs (a saddle cell
/// joins them in edge order).
pub fn segments(xs: &[f64], ys: &[f64], values: &[Vec<f64>], level: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    for j in 0..ys.len().saturating_sub(1) {
        for i in 0..xs.len().saturating_sub(1) {
            let (v00, v10, v01, v11) =
                (values[j][i], values[j][i + 1], values[j + 1][i], values[j + 1][i + 1]);
            let mut points = Vec::with_capacity(4);
            // Bottom, right, top, left edges.
            if let Some(x) = crossing(xs[i], v00, xs[i + 1], v10, level) {
                points.push((x, ys[j]));
            }
            if let Some(y) = crossing(ys[j], v10, ys[j + 1], v11, level) {
                points.push((xs[i + 1], y));
            }
            if let Some(x) = crossing(xs[i], v01, xs[i + 1], v11, level) {
                points.push((x, ys[j + 1]));
            }
            if let Some(y) = crossing(ys[j], v00, ys[j + 1], v01, level) {
                points.push((xs[i], y));
            }
            for pair in points.chunks_exact(2) {
                out.push((pair[0], pair[1]));
            }
        }
    }
    out
}

/// Along one row, the places where `level` is crossed between samples.
#[cfg(test)]
fn crossings_along(xs: &[f64], row: &[f64], level: f64) -> Vec<f64> {
    xs.windows(2).zip(row.windows(2)).filter_map(|(x, v)| crossing(x[0], v[0], x[1], v[1], level)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_boundary_falls_where_the_table_crosses_one_half() {
        // Stick-slip probability against table speed (x) and WOB amplitude (y): certain
        // at low speed, gone at high speed, the boundary moving right as y grows.
        let xs = [30.0, 60.0, 90.0, 120.0];
        let ys = [0.0, 15000.0];
        let values = vec![vec![1.0, 0.75, 0.0, 0.0], vec![1.0, 1.0, 0.25, 0.0]];
        assert_eq!(crossings_along(&xs, &values[0], 0.5), vec![70.0]);
        assert_eq!(crossings_along(&xs, &values[1], 0.5), vec![80.0]);
        let segs = segments(&xs, &ys, &values, 0.5);
        assert_eq!(segs, vec![((70.0, 0.0), (80.0, 15000.0))]);
    }

    #[test]
    fn a_field_that_never_crosses_has_no_contour() {
        let values = vec![vec![1.0, 1.0], vec![0.9, 0.6]];
        assert!(segments(&[0.0, 1.0], &[0.0, 1.0], &values, 0.5).is_empty());
    }
}
