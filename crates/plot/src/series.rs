//! A time series in the style of the paper's Figs 2-4: bit speed (with the table speed
//! marked), bit torque, surface torque and weight on bit against time, each beside a
//! zoom over the last few seconds (60 s hold 90-225 WOB cycles, which the whole run
//! draws as a solid band); a drive that moves (a PI top drive) adds its speed and
//! torque. The metrics window is shaded, the stuck intervals marked on the bit speed,
//! and each panel's y scale holds all it draws: the whole run's, start-up included, and
//! the zoom's own.

use plotters::coord::Shift;
use plotters::prelude::*;

use stickslip_study::columns as col;

use crate::figure::{FONT, Figure, PALETTE, err, label, legend, range, time_panel};

/// The columns of one sample's time series.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Title.
    pub title: String,
    /// A second line under the title (the sample's parameters).
    pub subtitle: String,
    /// Table speed, rpm (marked on the bit speed panel).
    pub table_speed_rpm: f64,
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Whether the bit is stuck, at each time.
    pub stuck: Vec<bool>,
    /// The metrics window, s: (skip_s, duration_s).
    pub window: (f64, f64),
    /// (column name, values) of the four panels, top to bottom.
    pub panels: Vec<(String, Vec<f64>)>,
}

/// The zoom: the last few seconds, a tenth of the run and at least 2 s, at most 6 s.
pub fn zoom((t0, t1): (f64, f64)) -> (f64, f64) {
    let width = (0.1 * (t1 - t0)).clamp(2.0, 6.0).min(t1 - t0);
    (t1 - width, t1)
}

/// Runs of consecutive stuck samples, as time intervals.
fn stuck_intervals(t: &[f64], stuck: &[bool]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &s) in stuck.iter().enumerate() {
        match (s, start) {
            (true, None) => start = Some(t[i]),
            (false, Some(a)) => {
                out.push((a, t[i - 1].max(a)));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(a), Some(&b)) = (start, t.last()) {
        out.push((a, b));
    }
    out
}

impl Series {
    /// The y scale of panel `k` over `span`: all it draws, start-up included (issue 26:
    /// the metrics window's scale clipped the start-up into false plateaus, a torque
    /// limit that was not there); table speed and 0 on the bit speed panel. The zoom
    /// shows the late state at its own scale.
    fn y_range(&self, k: usize, span: (f64, f64)) -> (f64, f64) {
        let (name, values) = &self.panels[k];
        let shown = (0..values.len().min(self.t_s.len()))
            .filter(|&i| self.t_s[i] >= span.0 && self.t_s[i] <= span.1)
            .map(|i| values[i]);
        let extra = if name == col::BIT_SPEED { vec![self.table_speed_rpm, 0.0] } else { vec![] };
        range(shown.chain(extra))
    }

    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        k: usize,
        span: (f64, f64),
        legend_here: bool,
    ) -> Result<(), String> {
        let (name, values) = &self.panels[k];
        let marked = name == col::BIT_SPEED;
        let (y0, y1) = self.y_range(k, span);
        let last = k + 1 == self.panels.len();
        let mut chart = time_panel(area, span, (y0, y1), name, last)?;
        // The metrics window, shaded.
        let (w0, w1) = (self.window.0.max(span.0), self.window.1.min(span.1));
        if w1 > w0 {
            let shade = chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(w0, y0), (w1, y1)],
                    RGBColor(70, 110, 200).mix(0.09).filled(),
                )))
                .map_err(err)?;
            if marked && legend_here {
                shade.label("metrics window").legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 24, y + 6)], RGBColor(220, 228, 245).filled())
                });
            }
        }
        let colour = PALETTE[k % PALETTE.len()];
        let points: Vec<(f64, f64)> = self
            .t_s
            .iter()
            .zip(values)
            .filter(|(t, _)| **t >= span.0 && **t <= span.1)
            .map(|(t, v)| (*t, *v))
            .collect();
        let line = chart.draw_series(LineSeries::new(points, colour.stroke_width(1))).map_err(err)?;
        if legend_here {
            line.label(label(name))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
        }
        if marked {
            let table = self.table_speed_rpm;
            let dashed = chart.draw_series(DashedLineSeries::new(
                vec![(span.0, table), (span.1, table)],
                8,
                6,
                BLACK.stroke_width(2),
            ));
            let dashed = dashed.map_err(err)?;
            if legend_here {
                dashed.label(format!("table speed {table:.0} rpm")).legend(|(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (8, 0)], BLACK.stroke_width(2))
                        + PathElement::new(vec![(14, 0), (22, 0)], BLACK.stroke_width(2))
                });
            }
            // The stuck intervals, as a bar along zero.
            let red = RGBColor(200, 30, 30);
            let bars: Vec<_> = stuck_intervals(&self.t_s, &self.stuck)
                .into_iter()
                .filter(|(a, b)| *b >= span.0 && *a <= span.1)
                .map(|(a, b)| {
                    let h = 0.02 * (y1 - y0);
                    Rectangle::new([(a.max(span.0), -h), (b.min(span.1), h)], red.filled())
                })
                .collect();
            if !bars.is_empty() {
                let stuck = chart.draw_series(bars).map_err(err)?;
                if legend_here {
                    stuck
                        .label("stuck")
                        .legend(move |(x, y)| Rectangle::new([(x, y - 3), (x + 24, y + 3)], red.filled()));
                }
            }
        }
        if legend_here {
            legend(&mut chart, 13)?;
        }
        Ok(())
    }
}

impl Figure for Series {
    fn size(&self) -> (u32, u32) {
        // 1100 px for the four panels; more for a moving drive's two.
        (1400, 88 + 253 * self.panels.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (head, body) = root.split_vertically(64);
        head.draw_text(&self.title, &(FONT, 22).into_text_style(&head), (16, 6)).map_err(err)?;
        head.draw_text(&self.subtitle, &(FONT, 15).into_text_style(&head), (16, 38)).map_err(err)?;
        let full = (self.t_s.first().copied().unwrap_or(0.0), self.t_s.last().copied().unwrap_or(1.0));
        let near = zoom(full);
        let (left, right) = body.split_horizontally(930);
        let right_head_height = 24;
        let (right_head, right) = right.split_vertically(right_head_height);
        right_head
            .draw_text(
                &format!("zoom: the last {:.0} s", near.1 - near.0),
                &(FONT, 15).into_text_style(&right_head),
                (40, 4),
            )
            .map_err(err)?;
        let (_, left) = left.split_vertically(right_head_height);
        let rows = self.panels.len();
        for (k, (l, r)) in left.split_evenly((rows, 1)).iter().zip(right.split_evenly((rows, 1))).enumerate()
        {
            self.panel(l, k, full, true)?;
            self.panel(&r, k, near, false)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 26, defect 4: the panels took the metrics window's scale, so a start-up
    /// peak was cut off flat at the window's largest value (rgd-wob-map's surface torque
    /// read as a torque limit at 9600 N m). The whole panel holds the whole run.
    #[test]
    fn a_panel_holds_the_start_up_and_the_zoom_its_own_span() {
        let t: Vec<f64> = (0..=100).map(f64::from).collect();
        let torque: Vec<f64> =
            t.iter().map(|&t| if t < 20.0 { 12_000.0 } else { 9_000.0 + (t - 20.0) }).collect();
        let s = Series {
            title: String::new(),
            subtitle: String::new(),
            table_speed_rpm: 60.0,
            t_s: t.clone(),
            stuck: vec![false; t.len()],
            window: (50.0, 100.0),
            panels: vec![(col::SURFACE_TORQUE.to_string(), torque)],
        };
        let (_, top) = s.y_range(0, (0.0, 100.0));
        assert!(top >= 12_000.0, "the start-up's 12000 N m is cut at {top}");
        let (bottom, top) = s.y_range(0, (90.0, 100.0));
        assert!(bottom >= 9_000.0 && top < 9_200.0, "the zoom's scale is its own: {bottom}-{top}");
    }

    #[test]
    fn the_zoom_is_the_last_few_seconds_and_stuck_runs_are_intervals() {
        assert_eq!(zoom((0.0, 60.0)), (54.0, 60.0));
        assert_eq!(zoom((0.0, 16.0)), (14.0, 16.0));
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(stuck_intervals(&t, &[true, true, false, true, true]), vec![(0.0, 1.0), (3.0, 4.0)]);
    }
}
