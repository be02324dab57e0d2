//! Metrics against table speed: stick-slip period, peak surface torque and severity,
//! one line per value of the second grid axis, the p05-p95 band shaded when the study
//! has random samples.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::figure::{FONT, Figure, err, label, legend, line_colour, range, tick};

/// One line: its legend, x values, and p50 (or the single value), p05 and p95 per x.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Legend text.
    pub name: String,
    /// x values, sorted.
    pub xs: Vec<f64>,
    /// Median (or the value of a pure grid), NaN where undefined.
    pub mid: Vec<f64>,
    /// 5th percentile.
    pub low: Vec<f64>,
    /// 95th percentile.
    pub high: Vec<f64>,
}

/// One panel: a metric and its lines.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// The metric's column stem (`stick_slip_period_s`).
    pub metric: String,
    /// The lines.
    pub lines: Vec<Line>,
}

/// Stacked panels sharing the x axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Lines {
    /// Title.
    pub title: String,
    /// A second line under the title: what the lines and bands are.
    pub subtitle: String,
    /// Parameter path of the x axis.
    pub x_path: String,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Whether to shade the p05-p95 band.
    pub bands: bool,
}

/// Runs of consecutive indices where every value is finite.
fn finite_runs(values: &[&[f64]]) -> Vec<std::ops::Range<usize>> {
    let n = values.first().map_or(0, |v| v.len());
    let ok = |i: usize| values.iter().all(|v| v[i].is_finite());
    let mut runs = Vec::new();
    let mut i = 0;
    while i < n {
        if ok(i) {
            let start = i;
            while i < n && ok(i) {
                i += 1;
            }
            runs.push(start..i);
        } else {
            i += 1;
        }
    }
    runs
}

/// `runs` split where a stick-slip period jumps by more than a factor of two between
/// neighbours: another mode (issue 26: rgd-wob-map joined bursts of 0.39 s at the bit,
/// in an unsettled run, to the string's 4.2 s stick-slip), not a trend to draw a line
/// through.
fn mode_runs(runs: Vec<std::ops::Range<usize>>, period: &[f64]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    for run in runs {
        let mut start = run.start;
        for i in run.start + 1..run.end {
            let (a, b) = (period[i - 1].abs(), period[i].abs());
            if a.max(b) > 2.0 * a.min(b) {
                out.push(start..i);
                start = i;
            }
        }
        out.push(start..run.end);
    }
    out
}

/// A panel's axis title: the metric in words, with its definition where the name
/// alone does not say it.
fn metric_label(metric: &str) -> String {
    match metric {
        "severity" => "severity, (max - min bit speed) / 2 Ω".to_string(),
        _ => label(metric),
    }
}

impl Figure for Lines {
    fn size(&self) -> (u32, u32) {
        (1100, 330 * self.panels.len() as u32 + 60)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (head, root) = root.split_vertically(60);
        head.draw_text(&self.title, &(FONT, 24).into_text_style(&head), (16, 4)).map_err(err)?;
        head.draw_text(&self.subtitle, &(FONT, 15).into_text_style(&head), (16, 36)).map_err(err)?;
        let areas = root.split_evenly((self.panels.len(), 1));
        let all_x = self.panels.iter().flat_map(|p| p.lines.iter().flat_map(|l| l.xs.iter().copied()));
        let (x0, x1) = range(all_x);
        for (panel, area) in self.panels.iter().zip(&areas) {
            let values = panel.lines.iter().flat_map(|l| {
                let band =
                    if self.bands { [l.low.as_slice(), l.high.as_slice()] } else { [&[][..], &[][..]] };
                l.mid.iter().chain(band[0]).chain(band[1]).copied().collect::<Vec<_>>()
            });
            let (y0, y1) = range(values);
            let (fx, fy) = (crate::figure::factor(&self.x_path), crate::figure::factor(&panel.metric));
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .margin_right(30)
                .x_label_area_size(48)
                .y_label_area_size(90)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(label(&self.x_path))
                .y_desc(metric_label(&panel.metric))
                .x_label_formatter(&|v| tick(*v / fx, (x1 - x0) / fx))
                .y_label_formatter(&|v| tick(*v / fy, (y1 - y0) / fy))
                .axis_desc_style((FONT, 18))
                .label_style((FONT, 15))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            let mut any = false;
            for (k, line) in panel.lines.iter().enumerate() {
                let colour = line_colour(k, panel.lines.len());
                if self.bands {
                    for run in finite_runs(&[&line.low, &line.high]) {
                        let mut polygon: Vec<(f64, f64)> =
                            run.clone().map(|i| (line.xs[i], line.low[i])).collect();
                        polygon.extend(run.rev().map(|i| (line.xs[i], line.high[i])));
                        chart
                            .draw_series(std::iter::once(Polygon::new(polygon, colour.mix(0.18).filled())))
                            .map_err(err)?;
                    }
                }
                let mut labelled = false;
                let runs = finite_runs(&[&line.mid]);
                let runs = if panel.metric == stickslip_study::columns::PERIOD {
                    mode_runs(runs, &line.mid)
                } else {
                    runs
                };
                for run in runs {
                    let points: Vec<(f64, f64)> = run.map(|i| (line.xs[i], line.mid[i])).collect();
                    let marks = points.clone();
                    let series =
                        chart.draw_series(LineSeries::new(points, colour.stroke_width(2))).map_err(err)?;
                    if !labelled {
                        series.label(&line.name).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
                        });
                        labelled = true;
                        any = true;
                    }
                    chart
                        .draw_series(marks.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
                        .map_err(err)?;
                }
            }
            // A panel with nothing to draw (no period where no run sticks and slips) has
            // no legend, which would suggest lines that are missing, but a note that says
            // why it is empty.
            if any {
                legend(&mut chart, 15)?;
            } else {
                let why = if panel.metric == stickslip_study::columns::PERIOD {
                    "no period to draw: no grid point has half its runs or more in stick-slip with a period measured"
                } else {
                    "no value to draw"
                };
                let (w, h) = area.dim_in_pixel();
                area.draw_text(
                    why,
                    &(FONT, 17).into_text_style(area),
                    (w as i32 / 2 - 300, h as i32 / 2 - 10),
                )
                .map_err(err)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_line_breaks_where_the_period_jumps_to_another_mode() {
        let period = [0.65, 0.39, 4.2, 4.4, 4.0];
        assert_eq!(mode_runs(finite_runs(&[&period]), &period), vec![0..2, 2..5]);
        let steady = [4.1, 4.3, 5.0, 6.1];
        assert_eq!(mode_runs(finite_runs(&[&steady]), &steady), vec![0..4]);
    }

    #[test]
    fn lines_break_where_a_value_is_undefined() {
        let nan = f64::NAN;
        let v = [1.0, 2.0, nan, 3.0, nan, nan, 4.0, 5.0];
        assert_eq!(finite_runs(&[&v]), vec![0..2, 3..4, 6..8]);
    }
}
