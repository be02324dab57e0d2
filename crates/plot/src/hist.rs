//! Histograms of a pure Monte-Carlo study: stick-slip period and peak surface torque.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figure::{FONT, Figure, PALETTE, err, label, range, tick};

/// Counts of `values` (finite ones) in `bins` equal bins over their range: the bin
/// edges and the counts.
pub fn bin(values: &[f64], bins: usize) -> (Vec<f64>, Vec<u64>) {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = match (finite.iter().copied().reduce(f64::min), finite.iter().copied().reduce(f64::max)) {
        (Some(lo), Some(hi)) if hi > lo => (lo, hi),
        (Some(v), Some(_)) => (v - 0.5, v + 0.5),
        _ => (0.0, 1.0),
    };
    let width = (hi - lo) / bins as f64;
    let edges: Vec<f64> = (0..=bins).map(|k| lo + width * k as f64).collect();
    let mut counts = vec![0u64; bins];
    for v in finite {
        counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
    }
    (edges, counts)
}

/// Stacked histograms, one per metric.
#[derive(Clone, Debug, PartialEq)]
pub struct Histograms {
    /// Title.
    pub title: String,
    /// (metric column, values) per panel.
    pub panels: Vec<(String, Vec<f64>)>,
}

impl Figure for Histograms {
    fn size(&self) -> (u32, u32) {
        (1000, 380 * self.panels.len() as u32 + 60)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(&self.title, (FONT, 24)).map_err(err)?;
        let areas = root.split_evenly((self.panels.len(), 1));
        for (k, ((name, values), area)) in self.panels.iter().zip(&areas).enumerate() {
            let (edges, counts) = bin(values, 20);
            let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
            let (x0, x1) = range(edges.iter().copied());
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .margin_right(30)
                .x_label_area_size(48)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, 0.0..top)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(label(name))
                .y_desc("samples")
                .x_label_formatter(&|v| {
                    tick(*v / crate::figure::factor(name), (x1 - x0) / crate::figure::factor(name))
                })
                .y_label_formatter(&|v| format!("{v:.0}"))
                .axis_desc_style((FONT, 18))
                .label_style((FONT, 15))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            let colour = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(counts.iter().enumerate().map(|(b, &c)| {
                    Rectangle::new([(edges[b], 0.0), (edges[b + 1], c as f64)], colour.mix(0.7).filled())
                }))
                .map_err(err)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_fall_in_their_bins() {
        let (edges, counts) = bin(&[0.0, 0.1, 0.5, 0.99, 1.0, f64::NAN], 4);
        assert_eq!(edges, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(counts, vec![2, 0, 1, 2]);
    }
}
