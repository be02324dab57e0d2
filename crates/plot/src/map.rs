//! The stick-slip map: a heat map over table speed (x) and a second grid axis (y), with
//! a labelled colour bar, and the boundary: the boundary finder's critical value (its
//! median and p05-p95 over the replicates) where the study has one, else the contour of
//! probability 1/2, interpolated between cells and labelled so.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::colormap::colour;
use crate::contour::segments;
use crate::figure::{FONT, Figure, err, factor, label, legend, tick};

/// A map's data: values at grid points, row j for ys[j], column i for xs[i].
#[derive(Clone, Debug, PartialEq)]
pub struct Map {
    /// Title.
    pub title: String,
    /// Parameter path of the x axis.
    pub x_path: String,
    /// Parameter path of the y axis.
    pub y_path: String,
    /// Sorted x values.
    pub xs: Vec<f64>,
    /// Sorted y values.
    pub ys: Vec<f64>,
    /// The names of a choice y axis, one per value of `ys` (its indices); empty for a
    /// numeric one.
    pub y_names: Vec<String>,
    /// Name of the coloured metric.
    pub metric: String,
    /// The coloured values, `values[j][i]`.
    pub values: Vec<Vec<f64>>,
    /// Stick-slip probability at each point, for the boundary.
    pub probability: Vec<Vec<f64>>,
    /// The boundary finder's result, where the study has one.
    pub found: Option<Found>,
    /// The colour scale's range, shared by every facet of the study (issue 26: each
    /// facet took its own, 0-0.37 beside 0-1.6); `None`: the values' own.
    pub range: Option<(f64, f64)>,
}

/// The boundary finder's critical x at each y: its median and p05-p95 over the
/// replicates (NaN where a y has none).
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    /// The y values, sorted.
    pub ys: Vec<f64>,
    /// The median critical x.
    pub p50: Vec<f64>,
    /// Its p05.
    pub p05: Vec<f64>,
    /// Its p95.
    pub p95: Vec<f64>,
}

/// The axis range of sorted cell centres: the data's own span (the outer cells are
/// drawn half, so that the axis shows no value the study did not run), or a cell's
/// width around a single value.
pub fn span(centres: &[f64]) -> (f64, f64) {
    match centres {
        [first, .., last] if last > first => (*first, *last),
        _ => {
            let e = edges(centres);
            (e[0], e[e.len() - 1])
        }
    }
}

/// Cell edges around sorted centres: midpoints, and half a spacing beyond the ends.
pub fn edges(centres: &[f64]) -> Vec<f64> {
    match centres {
        [] => vec![0.0, 1.0],
        [c] => vec![c - 0.5 * c.abs().max(1.0), c + 0.5 * c.abs().max(1.0)],
        _ => {
            let n = centres.len();
            let mut e = Vec::with_capacity(n + 1);
            e.push(centres[0] - 0.5 * (centres[1] - centres[0]));
            for w in centres.windows(2) {
                e.push(0.5 * (w[0] + w[1]));
            }
            e.push(centres[n - 1] + 0.5 * (centres[n - 1] - centres[n - 2]));
            e
        }
    }
}

/// `v` if it lies within the span of the grid values (the outer half-cells get no
/// tick labels, which would show values the study never ran, such as negative WOB).
fn within(v: f64, centres: &[f64]) -> Option<f64> {
    let (lo, hi) = (centres.first()?, centres.last()?);
    let slack = 1e-9 * (hi - lo).abs().max(1.0);
    (v >= lo - slack && v <= hi + slack).then_some(v)
}

impl Map {
    /// The colour scale: [0, 1] for a probability or fraction, else the values' range.
    pub fn scale(&self) -> (f64, f64) {
        if self.metric.contains("probability") || self.metric.contains("fraction") {
            return (0.0, 1.0);
        }
        let own = self.values.iter().flatten().copied();
        let finite = self
            .range
            .map_or_else(|| own.collect::<Vec<_>>(), |(a, b)| vec![a, b])
            .into_iter()
            .filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi > lo {
            (lo, hi)
        } else {
            (lo, lo + 1.0)
        }
    }

    /// The colour of cell (i, j).
    pub fn cell_colour(&self, i: usize, j: usize) -> (u8, u8, u8) {
        let (lo, hi) = self.scale();
        colour(self.values[j][i], lo, hi)
    }
}

impl Figure for Map {
    fn size(&self) -> (u32, u32) {
        (1100, 720)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let root = root.titled(&self.title, (FONT, 26)).map_err(err)?;
        let (main, bar) = root.split_horizontally(920);
        let (xe, ye) = (edges(&self.xs), edges(&self.ys));
        // A choice axis shows each row whole, its name at the row's middle.
        let (x0, x1) = span(&self.xs);
        let (y0, y1) = if self.y_names.is_empty() { span(&self.ys) } else { (ye[0], ye[ye.len() - 1]) };
        let mut chart = ChartBuilder::on(&main)
            .margin(16)
            .x_label_area_size(56)
            .y_label_area_size(84)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        let choice = !self.y_names.is_empty();
        let (fx, fy) = (factor(&self.x_path), factor(&self.y_path));
        let x_ticks = |v: &f64| within(*v, &self.xs).map_or(String::new(), |v| tick(v / fx, (x1 - x0) / fx));
        let y_ticks = |v: &f64| within(*v, &self.ys).map_or(String::new(), |v| tick(v / fy, (y1 - y0) / fy));
        let mut mesh = chart.configure_mesh();
        mesh.disable_mesh()
            .x_desc(label(&self.x_path))
            .y_desc(label(&self.y_path))
            .x_label_formatter(&x_ticks)
            .y_label_formatter(&y_ticks)
            .axis_desc_style((FONT, 20))
            .label_style((FONT, 16));
        // A choice axis: its names at its rows' middles, and no ticks between them
        // (issue 26: plotters' ticks at 0.5, 1.5, ... stood there unlabelled).
        if choice {
            mesh.y_labels(0);
        }
        mesh.draw().map_err(err)?;
        if choice {
            let base = main.get_base_pixel();
            let style = (FONT, 16).into_text_style(&main).pos(Pos::new(HPos::Right, VPos::Center));
            for (j, name) in self.y_names.iter().enumerate() {
                let (px, py) = chart.backend_coord(&(x0, self.ys[j]));
                main.draw_text(&name.replace('_', " "), &style, (px - base.0 - 8, py - base.1))
                    .map_err(err)?;
                main.draw(&PathElement::new(
                    vec![(px - base.0 - 5, py - base.1), (px - base.0, py - base.1)],
                    BLACK,
                ))
                .map_err(err)?;
            }
        }
        let mut cells = Vec::new();
        for j in 0..self.ys.len() {
            for i in 0..self.xs.len() {
                let (r, g, b) = self.cell_colour(i, j);
                let (xa, xb) = (xe[i].max(x0), xe[i + 1].min(x1));
                let (ya, yb) = (ye[j].max(y0), ye[j + 1].min(y1));
                cells.push(Rectangle::new([(xa, ya), (xb, yb)], RGBColor(r, g, b).filled()));
            }
        }
        chart.draw_series(cells).map_err(err)?;
        // White lines edged in black read on dark and light cells alike.
        let edge = ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: 6 };
        let line = ShapeStyle { color: WHITE.to_rgba(), filled: false, stroke_width: 3 };
        let key = |(x, y): (i32, i32)| {
            PathElement::new(
                vec![(x, y), (x + 24, y)],
                ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: 4 },
            )
        };
        let mut labelled = false;
        if let Some(found) = &self.found {
            let points = |xs: &[f64]| -> Vec<(f64, f64)> {
                xs.iter().zip(&found.ys).filter(|(x, _)| x.is_finite()).map(|(x, y)| (*x, *y)).collect()
            };
            let (mid, lo, hi) = (points(&found.p50), points(&found.p05), points(&found.p95));
            // The p05-p95 spread as its two edges, dashed: a fill would tint the cells
            // away from the colour bar (issue 26).
            for (k, side) in [&lo, &hi].into_iter().enumerate() {
                let dashed = chart
                    .draw_series(DashedLineSeries::new(side.clone(), 6, 4, BLACK.stroke_width(2)))
                    .map_err(err)?;
                if k == 0 {
                    dashed.label("p05 and p95 over the replicates").legend(|(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (8, 0)], BLACK.stroke_width(2))
                            + PathElement::new(vec![(14, 0), (22, 0)], BLACK.stroke_width(2))
                    });
                }
            }
            chart.draw_series(LineSeries::new(mid.clone(), edge)).map_err(err)?;
            chart
                .draw_series(LineSeries::new(mid.clone(), line))
                .map_err(err)?
                .label("critical value, median (boundary finder)")
                .legend(key);
            chart
                .draw_series(mid.iter().map(|&p| {
                    Circle::new(p, 5, ShapeStyle { color: BLACK.to_rgba(), filled: true, stroke_width: 1 })
                }))
                .map_err(err)?;
            labelled = true;
        } else if self.y_names.is_empty() {
            // (Between the rows of a choice axis there is nothing to interpolate.)
            let boundary = segments(&self.xs, &self.ys, &self.probability, 0.5);
            for &(a, b) in &boundary {
                chart.draw_series(LineSeries::new(vec![a, b], edge)).map_err(err)?;
            }
            for (a, b) in boundary {
                let series = chart.draw_series(LineSeries::new(vec![a, b], line)).map_err(err)?;
                if !labelled {
                    series.label("probability 1/2, interpolated between cells").legend(key);
                    labelled = true;
                }
            }
        }
        if labelled {
            legend(&mut chart, 16)?;
        }

        // The colour bar.
        let (lo, hi) = self.scale();
        let mut bar_chart = ChartBuilder::on(&bar)
            .margin_top(16)
            .margin_bottom(72)
            .margin_right(8)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(err)?;
        bar_chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(label(&self.metric))
            .y_label_formatter(&|v| tick(*v / factor(&self.metric), (hi - lo) / factor(&self.metric)))
            .axis_desc_style((FONT, 18))
            .label_style((FONT, 15))
            .draw()
            .map_err(err)?;
        let steps = 100;
        bar_chart
            .draw_series((0..steps).map(|k| {
                let (a, b) = (
                    lo + (hi - lo) * k as f64 / steps as f64,
                    lo + (hi - lo) * (k + 1) as f64 / steps as f64,
                );
                let (r, g, bl) = colour(0.5 * (a + b), lo, hi);
                Rectangle::new([(0.0, a), (1.0, b)], RGBColor(r, g, bl).filled())
            }))
            .map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> Map {
        Map {
            title: "t".into(),
            x_path: "table.speed_rpm".into(),
            y_path: "wob.amplitude_n".into(),
            xs: vec![30.0, 60.0, 90.0],
            ys: vec![0.0, 15000.0],
            y_names: Vec::new(),
            metric: "stick_slip_probability".into(),
            values: vec![vec![1.0, 0.5, 0.0], vec![1.0, 1.0, 0.25]],
            probability: vec![vec![1.0, 0.5, 0.0], vec![1.0, 1.0, 0.25]],
            found: None,
            range: None,
        }
    }

    #[test]
    fn each_cell_gets_the_colour_of_its_value() {
        let m = map();
        assert_eq!(m.scale(), (0.0, 1.0));
        assert_eq!(m.cell_colour(0, 0), (253, 231, 37)); // probability 1: yellow
        assert_eq!(m.cell_colour(1, 0), (33, 144, 141)); // 1/2: the middle of viridis
        assert_eq!(m.cell_colour(2, 0), (68, 1, 84)); // 0: dark purple
        assert_eq!(m.cell_colour(2, 1), (59, 81, 139)); // 1/4
        let severity = Map {
            metric: "severity_mean".into(),
            values: vec![vec![2.0, 1.0, 0.0], vec![2.0, 1.5, 0.5]],
            ..m
        };
        assert_eq!(severity.scale(), (0.0, 2.0));
        assert_eq!(severity.cell_colour(1, 0), (33, 144, 141));
        // Issue 26: a facet of a figure takes the figure's range, not its own.
        let facet = Map { range: Some((0.0, 4.0)), ..severity };
        assert_eq!(facet.scale(), (0.0, 4.0));
        assert_eq!(facet.cell_colour(0, 0), (33, 144, 141), "2 is the middle of 0-4");
    }

    #[test]
    fn ticks_stay_within_the_grid() {
        assert_eq!(within(-2000.0, &[0.0, 15000.0]), None);
        assert_eq!(within(0.0, &[0.0, 15000.0]), Some(0.0));
        assert_eq!(within(16000.0, &[0.0, 15000.0]), None);
    }

    #[test]
    fn the_axes_span_the_data() {
        assert_eq!(span(&[0.0, 7500.0, 15000.0]), (0.0, 15000.0));
        assert_eq!(span(&[40.0]), (20.0, 60.0));
    }

    #[test]
    fn cells_are_centred_on_the_grid_values() {
        assert_eq!(edges(&[30.0, 60.0, 90.0]), vec![15.0, 45.0, 75.0, 105.0]);
        assert_eq!(edges(&[0.0, 7500.0, 15000.0]), vec![-3750.0, 3750.0, 11250.0, 18750.0]);
    }
}
