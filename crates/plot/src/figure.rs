//! Rendering one figure as PNG and SVG from the same drawing code, with an embedded
//! font (DejaVu Sans through ab_glyph) so that PNG text needs no system font.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::PlotError;

/// The font family every figure uses.
pub const FONT: &str = "sans-serif";

static FONTS: Once = Once::new();

/// Registers DejaVu Sans (regular and bold) as the figures' font, once.
pub fn register_fonts() {
    FONTS.call_once(|| {
        // The bytes are DejaVu's own TTF files: registering cannot fail on them.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// A figure that draws itself on any plotters backend.
pub trait Figure {
    /// Pixel size (width, height).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// The legend of a chart, in the upper right on a translucent white box.
pub fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    font_size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, font_size))
        .draw()
        .map_err(err)
}

/// One panel of a stack against time: its chart over [t0, t1] x [y0, y1] with the mesh
/// drawn, the y axis titled by column `name`, the time axis titled on the `last` panel.
pub fn time_panel<'a, DB: DrawingBackend + 'a>(
    area: &'a DrawingArea<DB, Shift>,
    (t0, t1): (f64, f64),
    (y0, y1): (f64, f64),
    name: &str,
    last: bool,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, String> {
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_right(30)
        .x_label_area_size(if last { 46 } else { 30 })
        .y_label_area_size(90)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-9), y0..y1)
        .map_err(err)?;
    let f = factor(name);
    let formatter = move |v: &f64| tick(*v / f, (y1 - y0) / f);
    let t_formatter = move |v: &f64| tick(*v, t1 - t0);
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(label(name))
        .y_label_formatter(&formatter)
        .x_label_formatter(&t_formatter)
        .axis_desc_style((FONT, 17))
        .label_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235));
    if last {
        mesh.x_desc("time (s)");
    }
    mesh.draw().map_err(err)?;
    Ok(chart)
}

/// Turns a plotters error into our message: without its wrappers' words, and the
/// reason itself where the bitmap backend gives only its Debug form
/// (`ImageError(IoError(Os { code: 2, kind: NotFound, message: "No such file" }))`).
pub fn err<E: std::fmt::Display>(e: E) -> String {
    plain(&e.to_string())
}

fn plain(text: &str) -> String {
    let mut t = text;
    for prefix in ["backend error: ", "Drawing backend error: "] {
        t = t.strip_prefix(prefix).unwrap_or(t);
    }
    for key in ["message: \"", "error: \""] {
        if let Some(at) = t.find(key) {
            let rest = &t[at + key.len()..];
            if let Some(end) = rest.find('"') {
                return rest[..end].to_string();
            }
        }
    }
    t.to_string()
}

#[cfg(test)]
mod plain_tests {
    /// Issue 28: drawing errors printed Rust's Debug form.
    #[test]
    fn backend_errors_are_said_plainly() {
        let debug = "backend error: Drawing backend error: ImageError(IoError(Os { code: 2, kind: NotFound, \
                     message: \"No such file or directory\" }))";
        assert_eq!(super::plain(debug), "No such file or directory");
        let custom = "backend error: Drawing backend error: ImageError(IoError(Custom { kind: Other, error: \"disk full\" }))";
        assert_eq!(super::plain(custom), "disk full");
        assert_eq!(super::plain("Bad layout"), "Bad layout");
    }
}

/// Draws `figure` for `stem.png` and `stem.svg` into two new temporary files beside
/// them (`stem.png.<pid>-<k>.stickslip-tmp.png`: the backend takes the format from the
/// extension, and no existing file is ever written over); returns (temporary, final)
/// pairs for the caller to rename into place once it has recorded them.
pub fn render(figure: &impl Figure, stem: &Path) -> Result<Vec<(PathBuf, PathBuf)>, PlotError> {
    register_fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let (_, png_tmp) = stickslip_study::temporary(&png, ".png")?;
    let (_, svg_tmp) = stickslip_study::temporary(&svg, ".svg")?;
    let fail = |path: &Path| {
        let path = path.display().to_string();
        move |message: String| PlotError::Draw { path: path.clone(), message }
    };
    let drawn = (|| {
        {
            let root = BitMapBackend::new(&png_tmp, figure.size()).into_drawing_area();
            root.fill(&WHITE).map_err(err).map_err(fail(&png))?;
            figure.draw(&root).map_err(fail(&png))?;
            root.present().map_err(err).map_err(fail(&png))?;
        }
        let root = SVGBackend::new(&svg_tmp, figure.size()).into_drawing_area();
        root.fill(&WHITE).map_err(err).map_err(fail(&svg))?;
        figure.draw(&root).map_err(fail(&svg))?;
        root.present().map_err(err).map_err(fail(&svg))
    })();
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&png_tmp);
        let _ = std::fs::remove_file(&svg_tmp);
        return Err(e);
    }
    Ok(vec![(png_tmp, png), (svg_tmp, svg)])
}

/// How figures and the report write a stored quantity of `path`'s unit, and the factor
/// its SI value is divided by: forces in kN, torques in kN m and pressures in MPa (issue
/// 26: 15000 N and 5400 N m read better as 15 kN and 5.4 kN m), one way everywhere;
/// every other unit as the column stores it.
pub fn shown(path: &str) -> (&'static str, f64) {
    match stickslip_study::columns::unit_of(path) {
        Some(("n", _)) => ("kN", 1e3),
        Some(("nm", _)) => ("kN m", 1e3),
        Some(("pa", _)) => ("MPa", 1e6),
        Some((_, unit)) => (unit, 1.0),
        None => ("", 1.0),
    }
}

/// The factor [`shown`] divides `path`'s stored values by.
pub fn factor(path: &str) -> f64 {
    shown(path).1
}

/// An axis title from a parameter path or column name, with its unit from the suffix:
/// `table.speed_rpm` -> "table speed (rpm)", `wob.amplitude_n` -> "WOB amplitude (N)".
pub fn label(path: &str) -> String {
    let last = path.rsplit('.').next().unwrap_or(path);
    let parent = path.rsplit('.').nth(1);
    let (stem, unit) = match stickslip_study::columns::unit_of(last) {
        Some((suffix, _)) => (&last[..last.len() - suffix.len() - 1], shown(last).0),
        None => (last, ""),
    };
    let mut words = String::new();
    if let Some(p) = parent
        && !p.chars().all(|c| c.is_ascii_digit())
        && p != "simulation"
    {
        words.push_str(&p.replace('_', " "));
        words.push(' ');
    }
    words.push_str(&stem.replace('_', " "));
    let words = words.replace("stick slip", "stick-slip");
    let words = acronyms(&words);
    if unit.is_empty() { words } else { format!("{words} ({unit})") }
}

/// A figure's heading for a study: its description when that is short enough for a
/// title line, else its name in words ("table-speed-map" -> "Table speed map").
pub fn heading(name: &str, description: &str) -> String {
    let description = description.trim();
    if !description.is_empty() && description.chars().count() <= 80 {
        return description.to_string();
    }
    // Hyphens and underscores are spaces, but a hyphen between digits is a range.
    let chars: Vec<char> = name.chars().collect();
    let words: String = chars
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let digits = i > 0
                && i + 1 < chars.len()
                && chars[i - 1].is_ascii_digit()
                && chars[i + 1].is_ascii_digit();
            if (c == '-' && !digits) || c == '_' { ' ' } else { c }
        })
        .collect();
    let mut chars = words.chars();
    match chars.next() {
        Some(c) => c.to_uppercase().chain(chars).collect(),
        None => words,
    }
}

/// A nice range around `values` (finite ones), padded by 5%, never empty.
pub fn range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    // A (nearly) constant signal gets 10% of its size either side, so that it shows as
    // the flat line it is, not as round-off magnified to fill the panel (nor on an
    // axis of +-30 N that says nothing).
    let size = lo.abs().max(hi.abs());
    if hi - lo < 1e-3 * size.max(1e-9) {
        let mid = 0.5 * (lo + hi);
        let half = if size > 0.0 { 0.1 * size } else { 1.0 };
        return (mid - half, mid + half);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// A tick label with as many decimals as a span of `span` needs.
pub fn tick(value: f64, span: f64) -> String {
    let decimals = if span > 0.0 { (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize } else { 2 };
    let text = format!("{value:.decimals$}");
    if text.starts_with('-') && text.trim_start_matches(['-', '0', '.']).is_empty() {
        text[1..].to_string()
    } else {
        text
    }
}

/// `label(path) = value` with the unit after the value: "WOB amplitude = 7500 N".
pub fn label_with_value(path: &str, value: f64) -> String {
    let text = label(path);
    let value = value / factor(path);
    // A switch (a boolean field, given as 0 or 1) reads as on or off.
    if let Some(name) = text.strip_suffix(" enabled")
        && (value == 0.0 || value == 1.0)
    {
        return format!("{name} {}", if value == 1.0 { "on" } else { "off" });
    }
    let value = if value.fract() == 0.0 && value.abs() < 1e15 {
        format!("{value:.0}")
    } else {
        stickslip_dynamics::short_value(value)
    };
    match text.rsplit_once(" (") {
        Some((name, unit)) => format!("{name} = {value} {}", unit.trim_end_matches(')')),
        None => format!("{text} = {value}"),
    }
}

/// Words with their acronyms in capitals: WOB, RGD, PI.
fn acronyms(words: &str) -> String {
    words
        .split(' ')
        .map(|w| match w {
            "wob" => "WOB",
            "rgd" => "RGD",
            "pi" => "PI",
            _ => w,
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `label(path) name` for a choice field's value: "bit law RGD", "top drive tuning soft
/// torque".
pub fn label_with_choice(path: &str, name: &str) -> String {
    format!("{} {}", label(path), acronyms(&name.replace('_', " ")))
}

/// The colour of line `k` of `count`: the palette's while it has enough, else a colour
/// along viridis in the lines' order (more lines than distinct colours are an ordered
/// series, the values of a grid axis, which a sequential scale reads rightly).
pub fn line_colour(k: usize, count: usize) -> RGBColor {
    if count <= PALETTE.len() {
        return PALETTE[k];
    }
    // Short of viridis' palest yellow, which a white background washes out.
    let (r, g, b) = crate::colormap::colour(k as f64, 0.0, (count - 1) as f64 / 0.9);
    RGBColor(r, g, b)
}

/// Distinct, colour-blind-safe line colours (Okabe-Ito).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_carry_their_units() {
        assert_eq!(label("table.speed_rpm"), "table speed (rpm)");
        assert_eq!(label("wob.amplitude_n"), "WOB amplitude (kN)");
        assert_eq!(label("bit.friction"), "bit friction");
        assert_eq!(label("peak_surface_torque_nm"), "peak surface torque (kN m)");
        assert_eq!(label("stick_slip_period_s"), "stick-slip period (s)");
        assert_eq!(label("wob_n"), "WOB (kN)");
        // Issue 26, defect 10: forces in kN and torques in kN m, on legends and axes alike.
        assert_eq!(label_with_value("wob.amplitude_n", 7500.0), "WOB amplitude = 7.5 kN");
        assert_eq!(label_with_value("bit.static_torque_nm", 5400.0), "bit static torque = 5.4 kN m");
        assert_eq!(shown("mse_bit_pa"), ("MPa", 1e6));
        assert_eq!(shown("table.speed_rpm"), ("rpm", 1.0));
        assert_eq!(label_with_value("bit.friction", 0.45), "bit friction = 0.45");
        assert_eq!(label_with_value("axial.enabled", 0.0), "axial off");
        assert_eq!(heading("table-speed-map", ""), "Table speed map");
        assert_eq!(heading("paper-figs-2-4", ""), "Paper figs 2-4");
        assert_eq!(heading("x", "WOB against speed"), "WOB against speed");
        assert_eq!(tick(18000.0, 20000.0), "18000");
        assert_eq!(tick(0.25, 1.0), "0.2");
        assert_eq!(tick(0.25, 0.5), "0.25");
        assert_eq!(tick(-0.0001, 1.0), "0.0");
        assert_eq!(label("sections.0.length_m"), "length (m)");
        assert_eq!(label("simulation.dt_s"), "dt (s)");
        assert_eq!(label("damping.torsional_ratio"), "damping torsional ratio");
    }

    #[test]
    fn many_lines_take_distinct_colours_in_order() {
        assert_eq!(line_colour(2, 3), PALETTE[2]);
        let colours: Vec<RGBColor> = (0..9).map(|k| line_colour(k, 9)).collect();
        for (k, c) in colours.iter().enumerate() {
            assert!(colours[..k].iter().all(|d| d != c), "line {k} repeats a colour");
        }
        // Dark to light along viridis, short of its palest yellow.
        assert_eq!(colours[0], RGBColor(68, 1, 84));
        assert_ne!(colours[8], RGBColor(253, 231, 37));
    }
}
