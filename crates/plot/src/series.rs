//! A time series in the style of the paper's Figs 2-4: bit speed (with the table speed
//! marked), bit torque, surface torque and weight on bit against time.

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
    /// (column name, values) of the four panels, top to bottom.
    pub panels: Vec<(String, Vec<f64>)>,
}

impl Figure for Series {
    fn size(&self) -> (u32, u32) {
        (1100, 1100)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (head, body) = root.split_vertically(64);
        head.draw_text(&self.title, &(FONT, 22).into_text_style(&head), (16, 6)).map_err(err)?;
        head.draw_text(&self.subtitle, &(FONT, 15).into_text_style(&head), (16, 38)).map_err(err)?;
        let areas = body.split_evenly((self.panels.len(), 1));
        let (t0, t1) = (self.t_s.first().copied().unwrap_or(0.0), self.t_s.last().copied().unwrap_or(1.0));
        for (k, ((name, values), area)) in self.panels.iter().zip(&areas).enumerate() {
            let marked = name == col::BIT_SPEED;
            let extra = if marked { vec![self.table_speed_rpm, 0.0] } else { vec![] };
            let (y0, y1) = range(values.iter().copied().chain(extra));
            let mut chart = time_panel(area, (t0, t1), (y0, y1), name, k + 1 == self.panels.len())?;
            let colour = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    self.t_s.iter().copied().zip(values.iter().copied()),
                    colour.stroke_width(1),
                ))
                .map_err(err)?
                .label(label(name))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
            if marked {
                let table = self.table_speed_rpm;
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(t0, table), (t1, table)],
                        8,
                        6,
                        BLACK.stroke_width(2),
                    ))
                    .map_err(err)?
                    .label(format!("table speed {table:.0} rpm"))
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
            }
            legend(&mut chart, 14)?;
        }
        Ok(())
    }
}
