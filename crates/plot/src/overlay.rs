//! Several samples' time series overlaid in one figure, as the paper's Figs 2-5 draw
//! them: bit speed, bit angle, bit torque, surface torque and weight on bit against
//! time, one colour per sample.

use plotters::coord::Shift;
use plotters::prelude::*;

use stickslip_study::columns as col;

use crate::figure::{FONT, Figure, PALETTE, err, legend, range, time_panel};

/// One sample's trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// Legend entry (the sample's parameters).
    pub name: String,
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Values of each panel's column, in the order of [`Overlay::panels`].
    pub values: Vec<Vec<f64>>,
}

/// The overlay figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Overlay {
    /// Title.
    pub title: String,
    /// The span of time drawn, s (a steady stretch: 60 s of a 3.75 Hz WOB would be a
    /// solid band).
    pub window: (f64, f64),
    /// Column names of the panels, top to bottom.
    pub panels: Vec<String>,
    /// One trace per sample.
    pub traces: Vec<Trace>,
}

/// The time-series columns an overlay draws.
pub const OVERLAY_COLUMNS: [&str; 5] =
    [col::BIT_SPEED, col::BIT_ANGLE, col::BIT_TORQUE, col::SURFACE_TORQUE, col::WOB];

impl Figure for Overlay {
    fn size(&self) -> (u32, u32) {
        (1100, 44 + 250 * self.panels.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (head, body) = root.split_vertically(44);
        head.draw_text(&self.title, &(FONT, 22).into_text_style(&head), (16, 8)).map_err(err)?;
        let areas = body.split_evenly((self.panels.len(), 1));
        let (t0, t1) = self.window;
        let inside = |t: &f64| (t0..=t1).contains(t);
        for (k, (name, area)) in self.panels.iter().zip(&areas).enumerate() {
            let last = k + 1 == self.panels.len();
            let (y0, y1) =
                range(self.traces.iter().flat_map(|tr| {
                    tr.t_s.iter().zip(&tr.values[k]).filter(|(t, _)| inside(t)).map(|(_, v)| *v)
                }));
            let mut chart = time_panel(area, (t0, t1), (y0, y1), name, last)?;
            for (j, trace) in self.traces.iter().enumerate() {
                let colour = PALETTE[j % PALETTE.len()];
                let series = chart
                    .draw_series(LineSeries::new(
                        trace
                            .t_s
                            .iter()
                            .copied()
                            .zip(trace.values[k].iter().copied())
                            .filter(|(t, _)| inside(t)),
                        colour.stroke_width(1),
                    ))
                    .map_err(err)?;
                if k == 0 {
                    series.label(trace.name.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
                    });
                }
            }
            if k == 0 {
                legend(&mut chart, 14)?;
            }
        }
        Ok(())
    }
}
