//! Sobol' indices of a sensitivity study: S1 and ST of each parameter with their
//! intervals, one panel per metric, against the grid's first axis (table speed where it
//! is an axis) or, for a study without a grid, as bars.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figure::{FONT, Figure, PALETTE, err, label, tick};

/// One index of one parameter: its values and intervals at each x (NaN where null).
#[derive(Clone, Debug, PartialEq)]
pub struct Index {
    /// The point estimates.
    pub mid: Vec<f64>,
    /// Lower bounds.
    pub lo: Vec<f64>,
    /// Upper bounds.
    pub hi: Vec<f64>,
    /// The point estimates from the first N/4 and N/2 base rows: where they sit on
    /// `mid`, the index has settled.
    pub fewer: [Vec<f64>; 2],
}

/// One parameter's S1 and ST.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Its path.
    pub path: String,
    /// First-order index.
    pub s1: Index,
    /// Total index.
    pub st: Index,
}

/// One metric's panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// The metric.
    pub metric: String,
    /// Its parameters.
    pub parameters: Vec<Parameter>,
}

/// The figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensitivity {
    /// Title.
    pub title: String,
    /// The x axis (a grid parameter) and its values; `None` draws bars.
    pub x: Option<(String, Vec<f64>)>,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// The label of a metric in a panel: `stick_slip` is an indicator.
fn metric_label(metric: &str) -> String {
    if metric == "stick_slip" { "stick-slip (0/1)".to_string() } else { label(metric) }
}

impl Figure for Sensitivity {
    fn size(&self) -> (u32, u32) {
        (1100, 340 * self.panels.len() as u32 + 60)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(&self.title, (FONT, 24)).map_err(err)?;
        let areas = root.split_evenly((self.panels.len(), 1));
        for (panel, both) in self.panels.iter().zip(&areas) {
            // The legend stands beside the chart, where it hides no interval.
            let (area, side) = both.split_horizontally(both.dim_in_pixel().0.saturating_sub(250));
            let finite = panel
                .parameters
                .iter()
                .flat_map(|p| [&p.s1, &p.st])
                .flat_map(|i| i.mid.iter().chain(&i.lo).chain(&i.hi))
                .copied()
                .filter(|v| v.is_finite());
            // Indices live in [0, 1]; estimates beyond it are sampling noise, so the axis
            // stops at -0.5 and 1.5 (intervals that reach further are cut at the frame, and
            // estimates beyond it are drawn only as the cross of an impossible estimate
            // at the frame: sensitivity.parquet has them).
            let (lo, hi) = finite.fold((0.0f64, 1.0f64), |(a, b), v| (a.min(v), b.max(v)));
            let (y0, y1) = ((lo - 0.05).max(-0.5), (hi + 0.05).min(1.5));
            let (xs, x_desc, categorical) = match &self.x {
                Some((path, xs)) => (xs.clone(), label(path), false),
                None => {
                    ((0..panel.parameters.len()).map(|k| k as f64).collect(), "parameter".to_string(), true)
                }
            };
            let (x0, x1) = match (xs.first(), xs.last()) {
                _ if categorical => (-0.6, xs.len() as f64 - 0.4),
                (Some(&a), Some(&b)) if b > a => {
                    let pad = 0.06 * (b - a);
                    (a - pad, b + pad)
                }
                (Some(&a), _) => (a - 1.0, a + 1.0),
                _ => (0.0, 1.0),
            };
            let mut chart = ChartBuilder::on(&area)
                .margin(12)
                .margin_right(30)
                .x_label_area_size(48)
                .y_label_area_size(90)
                .caption(metric_label(&panel.metric), (FONT, 18))
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            let names: Vec<String> = panel.parameters.iter().map(|p| label(&p.path)).collect();
            let fx = self.x.as_ref().map_or(1.0, |(path, _)| crate::figure::factor(path));
            let x_formatter = move |v: &f64| {
                if categorical {
                    let k = v.round();
                    if (v - k).abs() < 1e-6 && k >= 0.0 {
                        names.get(k as usize).cloned().unwrap_or_default()
                    } else {
                        String::new()
                    }
                } else {
                    tick(*v / fx, (x1 - x0) / fx)
                }
            };
            let y_formatter = move |v: &f64| tick(*v, y1 - y0);
            let mut mesh = chart.configure_mesh();
            mesh.x_desc(x_desc)
                .y_desc("Sobol' index")
                .x_label_formatter(&x_formatter)
                .y_label_formatter(&y_formatter)
                .axis_desc_style((FONT, 17))
                .label_style((FONT, 14))
                .light_line_style(RGBColor(235, 235, 235));
            if categorical {
                mesh.x_labels(panel.parameters.len());
            }
            mesh.draw().map_err(err)?;
            let span = if categorical { 1.0 } else { (x1 - x0) / xs.len().max(1) as f64 };
            let mut any_crossed = false;
            for (k, p) in panel.parameters.iter().enumerate() {
                let colour = PALETTE[k % PALETTE.len()];
                for (which, index) in [("S1", &p.s1), ("ST", &p.st)] {
                    // S1 to the left of its x, ST to the right, so that the bars do not hide each other.
                    let offset = if categorical {
                        if which == "S1" { -0.15 } else { 0.15 }
                    } else {
                        span * (k as f64 - (panel.parameters.len() as f64 - 1.0) / 2.0) * 0.08
                            + if which == "S1" { -0.02 * span } else { 0.02 * span }
                    };
                    let at = |i: usize| if categorical { k as f64 + offset } else { xs[i] + offset };
                    let points: Vec<(f64, f64)> = (0..index.mid.len())
                        .filter(|&i| (y0..=y1).contains(&index.mid[i]))
                        .map(|i| (at(i), index.mid[i]))
                        .collect();
                    if categorical {
                        // Bars from zero, S1 solid and ST lighter, under their whiskers.
                        let shade = if which == "S1" { colour.mix(0.55) } else { colour.mix(0.25) };
                        chart
                            .draw_series(points.iter().map(|&(x, y)| {
                                Rectangle::new([(x - 0.12, 0.0), (x + 0.12, y)], shade.filled())
                            }))
                            .map_err(err)?;
                    }
                    chart
                        .draw_series(
                            (0..index.mid.len())
                                .filter(|&i| index.lo[i].is_finite() && index.hi[i].is_finite())
                                .map(|i| {
                                    PathElement::new(
                                        vec![(at(i), index.lo[i]), (at(i), index.hi[i])],
                                        colour.stroke_width(2),
                                    )
                                }),
                        )
                        .map_err(err)?;
                    // The estimates at N/4 and N/2, a thin trail that leads to the estimate
                    // at N from outside it (S1's from the left, ST's from the right): flat
                    // where the index has settled.
                    let step = if categorical { 0.06 } else { 0.012 * (x1 - x0) };
                    let step = if which == "S1" { -step } else { step };
                    for i in 0..index.mid.len() {
                        let trail: Vec<(f64, f64)> =
                            [(2.0, index.fewer[0][i]), (1.0, index.fewer[1][i]), (0.0, index.mid[i])]
                                .iter()
                                .filter(|(_, y)| (y0..=y1).contains(y))
                                .map(|&(k, y)| (at(i) + k * step, y))
                                .collect();
                        chart
                            .draw_series(LineSeries::new(trail.clone(), colour.stroke_width(1)))
                            .map_err(err)?;
                        // Hollow circles: a white disc under a ring of the colour.
                        let hollow = trail.len().saturating_sub(1);
                        for style in [WHITE.filled(), colour.stroke_width(1)] {
                            chart
                                .draw_series(trail.iter().take(hollow).map(|&q| Circle::new(q, 3, style)))
                                .map_err(err)?;
                        }
                    }
                    let name = format!("{which} {}", label(&p.path));
                    if which == "S1" {
                        if !categorical {
                            chart
                                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                                .map_err(err)?;
                        }
                        chart
                            .draw_series(points.iter().map(|&q| Circle::new(q, 5, colour.filled())))
                            .map_err(err)?;
                    } else {
                        if !categorical {
                            chart
                                .draw_series(DashedLineSeries::new(
                                    points.clone(),
                                    6,
                                    4,
                                    colour.stroke_width(2),
                                ))
                                .map_err(err)?;
                        }
                        chart
                            .draw_series(points.iter().map(|&q| TriangleMarker::new(q, 6, colour.filled())))
                            .map_err(err)?;
                    }
                    // Impossible estimates (S1 above ST, an index above 1) are crossed out,
                    // at the frame where they lie beyond it.
                    let crossed: Vec<(f64, f64)> = (0..index.mid.len())
                        .filter(|&i| {
                            index.mid[i].is_finite()
                                && stickslip_study::impossible_indices(p.s1.mid[i], p.st.mid[i]).is_some()
                        })
                        .map(|i| (at(i), index.mid[i].clamp(y0, y1)))
                        .collect();
                    chart
                        .draw_series(crossed.iter().map(|&q| Cross::new(q, 7, BLACK.stroke_width(2))))
                        .map_err(err)?;
                    any_crossed |= !crossed.is_empty();
                    let row = 2 * k as i32 + i32::from(which == "ST");
                    let (x, y) = (16, 40 + 24 * row);
                    if which == "S1" {
                        side.draw(&Circle::new((x + 12, y), 5, colour.filled())).map_err(err)?;
                    } else {
                        side.draw(&TriangleMarker::new((x + 12, y), 6, colour.filled())).map_err(err)?;
                    }
                    side.draw_text(&name, &(FONT, 14).into_text_style(&side), (x + 28, y - 8))
                        .map_err(err)?;
                }
            }
            let rows = 2 * panel.parameters.len() as i32;
            let y = 40 + 24 * rows;
            side.draw(&PathElement::new(vec![(16, y), (40, y)], BLACK.stroke_width(1))).map_err(err)?;
            side.draw(&Circle::new((16, y), 3, WHITE.filled())).map_err(err)?;
            side.draw(&Circle::new((16, y), 3, BLACK.stroke_width(1))).map_err(err)?;
            side.draw(&Circle::new((28, y), 3, WHITE.filled())).map_err(err)?;
            side.draw(&Circle::new((28, y), 3, BLACK.stroke_width(1))).map_err(err)?;
            side.draw_text("from N/4, N/2 base rows", &(FONT, 14).into_text_style(&side), (44, y - 8))
                .map_err(err)?;
            if any_crossed {
                let y = y + 24;
                side.draw(&Cross::new((28, y), 7, BLACK.stroke_width(2))).map_err(err)?;
                side.draw_text("impossible: not settled", &(FONT, 14).into_text_style(&side), (44, y - 8))
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}
