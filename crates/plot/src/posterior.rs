//! A calibration's figures: the marginal posteriors of every generation
//! (`posterior-marginals`), the last generation's pairs (`posterior-pairs`), the models'
//! probabilities by generation (`model-probabilities`, with several models) and the
//! posterior predictive check (`posterior-predictive`): the log with the series of
//! posterior draws under it.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figure::{FONT, Figure, PALETTE, err, label, line_colour, range, tick, time_panel};

/// A weighted histogram as a density: bin edges and heights.
fn density(values: &[f64], weights: &[f64], (lo, hi): (f64, f64), bins: usize) -> Vec<f64> {
    let width = (hi - lo) / bins as f64;
    let mut h = vec![0.0; bins];
    let total: f64 = weights.iter().sum();
    for (v, w) in values.iter().zip(weights) {
        if v.is_finite() && width > 0.0 {
            h[(((v - lo) / width).max(0.0) as usize).min(bins - 1)] += w / total / width;
        }
    }
    h
}

/// One generation's particles: the values of every parameter and their weights.
#[derive(Clone, Debug, PartialEq)]
pub struct Population {
    /// The generation.
    pub generation: u64,
    /// Per parameter, the particles' values.
    pub values: Vec<Vec<f64>>,
    /// The particles' weights.
    pub weights: Vec<f64>,
    /// The particles' models (indices into the figure's model names).
    pub models: Vec<usize>,
}

/// Marginal posteriors, one panel per parameter, a line per generation.
#[derive(Clone, Debug, PartialEq)]
pub struct Marginals {
    /// Title.
    pub title: String,
    /// Parameter paths.
    pub parameters: Vec<String>,
    /// Every generation, the first (the prior's draws) first.
    pub generations: Vec<Population>,
}

const BINS: usize = 30;

impl Figure for Marginals {
    fn size(&self) -> (u32, u32) {
        (1000, 330 * self.parameters.len() as u32 + 60)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(&self.title, (FONT, 22)).map_err(err)?;
        let areas = root.split_evenly((self.parameters.len(), 1));
        let count = self.generations.len();
        for (j, (path, area)) in self.parameters.iter().zip(&areas).enumerate() {
            let (lo, hi) = range(self.generations.iter().flat_map(|g| g.values[j].iter().copied()));
            let heights: Vec<Vec<f64>> =
                self.generations.iter().map(|g| density(&g.values[j], &g.weights, (lo, hi), BINS)).collect();
            let top = heights.iter().flatten().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE) * 1.1;
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .margin_right(30)
                .x_label_area_size(46)
                .y_label_area_size(80)
                .build_cartesian_2d(lo..hi, 0.0..top)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(label(path))
                .y_desc("posterior density")
                // Values in the unit the label writes (kN m for a torque), the density per
                // that unit.
                .x_label_formatter(&|v| {
                    tick(*v / crate::figure::factor(path), (hi - lo) / crate::figure::factor(path))
                })
                .y_label_formatter(&|v| {
                    tick(*v * crate::figure::factor(path), top * crate::figure::factor(path))
                })
                .axis_desc_style((FONT, 17))
                .label_style((FONT, 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            let width = (hi - lo) / BINS as f64;
            for (k, (g, h)) in self.generations.iter().zip(&heights).enumerate() {
                let colour = line_colour(k, count);
                let points: Vec<(f64, f64)> = h
                    .iter()
                    .enumerate()
                    .flat_map(|(b, &y)| [(lo + b as f64 * width, y), (lo + (b + 1) as f64 * width, y)])
                    .collect();
                let stroke = if k + 1 == count { 3 } else { 1 };
                let name = if g.generation == 0 {
                    "generation 0 (the prior's draws)".to_string()
                } else {
                    format!("generation {}", g.generation)
                };
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(stroke)))
                    .map_err(err)?
                    .label(name)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(3)));
            }
            if j == 0 {
                crate::figure::legend(&mut chart, 13)?;
            }
        }
        Ok(())
    }
}

/// The last generation's pairs: histograms on the diagonal, particles below it
/// (coloured by model, their area by weight).
#[derive(Clone, Debug, PartialEq)]
pub struct Pairs {
    /// Title.
    pub title: String,
    /// Parameter paths.
    pub parameters: Vec<String>,
    /// The models' names.
    pub models: Vec<String>,
    /// The last generation.
    pub last: Population,
}

impl Figure for Pairs {
    fn size(&self) -> (u32, u32) {
        let d = self.parameters.len() as u32;
        (300 * d + 120, 300 * d + 100)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(&self.title, (FONT, 20)).map_err(err)?;
        let d = self.parameters.len();
        let areas = root.split_evenly((d, d));
        let ranges: Vec<(f64, f64)> = self.last.values.iter().map(|v| range(v.iter().copied())).collect();
        let wmax = self.last.weights.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
        for a in 0..d {
            for b in 0..d {
                let area = &areas[a * d + b];
                if b > a {
                    continue;
                }
                let (x0, x1) = ranges[b];
                // The diagonal: the parameter's histogram; below it, the pair's particles.
                let h = (a == b).then(|| density(&self.last.values[a], &self.last.weights, (x0, x1), 20));
                let (y0, y1) = match &h {
                    Some(h) => (0.0, h.iter().copied().fold(0.0, f64::max).max(f64::MIN_POSITIVE) * 1.1),
                    None => ranges[a],
                };
                let mut chart = ChartBuilder::on(area)
                    .margin(8)
                    .x_label_area_size(if a + 1 == d { 40 } else { 20 })
                    .y_label_area_size(if b == 0 { 70 } else { 30 })
                    .build_cartesian_2d(x0..x1, y0..y1)
                    .map_err(err)?;
                // The diagonal's y is a density: per the x's unit; elsewhere the y parameter's.
                let (sx, sy) =
                    (crate::figure::factor(&self.parameters[b]), crate::figure::factor(&self.parameters[a]));
                let sy = if h.is_some() { 1.0 / sx } else { sy };
                let (fx, fy) = (
                    move |v: &f64| tick(*v / sx, (x1 - x0) / sx),
                    move |v: &f64| tick(*v / sy, (y1 - y0) / sy),
                );
                let mut mesh = chart.configure_mesh();
                mesh.x_label_formatter(&fx)
                    .y_label_formatter(&fy)
                    .label_style((FONT, 12))
                    .axis_desc_style((FONT, 14))
                    .light_line_style(RGBColor(235, 235, 235));
                if a + 1 == d {
                    mesh.x_desc(label(&self.parameters[b]));
                }
                if b == 0 {
                    mesh.y_desc(if h.is_some() { "density".to_string() } else { label(&self.parameters[a]) });
                }
                mesh.draw().map_err(err)?;
                if let Some(h) = h {
                    let width = (x1 - x0) / 20.0;
                    chart
                        .draw_series(h.iter().enumerate().map(|(k, &y)| {
                            Rectangle::new(
                                [(x0 + k as f64 * width, 0.0), (x0 + (k + 1) as f64 * width, y)],
                                PALETTE[0].mix(0.6).filled(),
                            )
                        }))
                        .map_err(err)?;
                    continue;
                }
                let present: Vec<usize> =
                    (0..self.models.len()).filter(|m| self.last.models.contains(m)).collect();
                for &m in &present {
                    let (name, colour) = (&self.models[m], PALETTE[m % PALETTE.len()]);
                    let points: Vec<(f64, f64, f64)> = (0..self.last.weights.len())
                        .filter(|&i| self.last.models[i] == m)
                        .map(|i| (self.last.values[b][i], self.last.values[a][i], self.last.weights[i]))
                        .collect();
                    let series = chart
                        .draw_series(points.into_iter().map(|(x, y, w)| {
                            Circle::new((x, y), 1.5 + 4.0 * (w / wmax).sqrt(), colour.mix(0.5).filled())
                        }))
                        .map_err(err)?;
                    if present.len() > 1 {
                        series
                            .label(name.clone())
                            .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
                    }
                }
                if present.len() > 1 && a == 1 && b == 0 {
                    crate::figure::legend(&mut chart, 12)?;
                }
            }
        }
        Ok(())
    }
}

/// The models' posterior probabilities against the generation.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelProbabilities {
    /// Title.
    pub title: String,
    /// Per model, its name and its probability in every generation.
    pub models: Vec<(String, Vec<f64>)>,
}

impl Figure for ModelProbabilities {
    fn size(&self) -> (u32, u32) {
        (900, 420)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(&self.title, (FONT, 20)).map_err(err)?;
        let last = self.models.first().map_or(1, |m| m.1.len()).max(2) - 1;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .margin_right(30)
            .x_label_area_size(46)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..last as f64, 0.0..1.05)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("generation")
            .y_desc("posterior probability")
            .x_labels(last + 1)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .axis_desc_style((FONT, 17))
            .label_style((FONT, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for (m, (name, p)) in self.models.iter().enumerate() {
            let colour = PALETTE[m % PALETTE.len()];
            let points: Vec<(f64, f64)> = p.iter().enumerate().map(|(g, &v)| (g as f64, v)).collect();
            chart
                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(3)))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(3)));
            chart.draw_series(points.into_iter().map(|p| Circle::new(p, 4, colour.filled()))).map_err(err)?;
        }
        // At the right the lines sit at 0 and 1: the legend goes between them.
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::MiddleRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(err)
    }
}

/// The posterior predictive check: per observed channel, the log (black) over the
/// series of posterior draws (light, one colour).
#[derive(Clone, Debug, PartialEq)]
pub struct Predictive {
    /// Title.
    pub title: String,
    /// The log's times, s.
    pub t_s: Vec<f64>,
    /// Per channel: its column, the log's values, and each draw's.
    pub channels: Vec<(String, Vec<f64>, Vec<Vec<f64>>)>,
}

impl Figure for Predictive {
    fn size(&self) -> (u32, u32) {
        (1200, 320 * self.channels.len() as u32 + 60)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(&self.title, (FONT, 20)).map_err(err)?;
        let areas = root.split_evenly((self.channels.len(), 1));
        let t = range(self.t_s.iter().copied());
        for (k, ((name, observed, draws), area)) in self.channels.iter().zip(&areas).enumerate() {
            let y = range(observed.iter().chain(draws.iter().flatten()).copied());
            let mut chart = time_panel(area, t, y, name, k + 1 == self.channels.len())?;
            for (d, draw) in draws.iter().enumerate() {
                let series = chart
                    .draw_series(LineSeries::new(
                        self.t_s.iter().copied().zip(draw.iter().copied()),
                        PALETTE[1].mix(0.35).stroke_width(1),
                    ))
                    .map_err(err)?;
                if d == 0 {
                    series
                        .label(format!("{} posterior draws", draws.len()))
                        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], PALETTE[1].stroke_width(3)));
                }
            }
            chart
                .draw_series(LineSeries::new(
                    self.t_s.iter().copied().zip(observed.iter().copied()),
                    BLACK.stroke_width(1),
                ))
                .map_err(err)?
                .label("the log")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2)));
            crate::figure::legend(&mut chart, 13)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_weighted_density_integrates_to_one() {
        let h = density(&[0.1, 0.2, 0.9], &[1.0, 1.0, 2.0], (0.0, 1.0), 10);
        let total: f64 = h.iter().map(|v| v * 0.1).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert!((h[9] - 5.0).abs() < 1e-12);
    }
}
