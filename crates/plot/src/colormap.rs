//! The colour scale of the maps: viridis (perceptually uniform, readable in grey and by
//! colour-blind readers), interpolated linearly between nine anchors.

/// Viridis at 0, 1/8, ..., 1 (matplotlib's values, rounded to 8 bits).
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

/// Colour of `value` on a scale from `lo` to `hi` (clamped; NaN is grey).
pub fn colour(value: f64, lo: f64, hi: f64) -> (u8, u8, u8) {
    if !value.is_finite() {
        return (200, 200, 200);
    }
    let t = if hi > lo { ((value - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values_get_known_colours() {
        assert_eq!(colour(0.0, 0.0, 1.0), (68, 1, 84));
        assert_eq!(colour(1.0, 0.0, 1.0), (253, 231, 37));
        assert_eq!(colour(0.5, 0.0, 1.0), (33, 144, 141));
        // Halfway between the anchors at 0 and 1/8.
        assert_eq!(colour(1.0 / 16.0, 0.0, 1.0), (70, 23, 103));
        // The scale is the study's range; values outside it are clamped; NaN is grey.
        assert_eq!(colour(15.0, 10.0, 20.0), (33, 144, 141));
        assert_eq!(colour(-3.0, 0.0, 1.0), (68, 1, 84));
        assert_eq!(colour(f64::NAN, 0.0, 1.0), (200, 200, 200));
    }
}
