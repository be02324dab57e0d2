//! The pieces report.html is made of: text made safe, numbers for people, and the
//! curated tables (readable headings with units, intervals as "x [lo, hi]", no column
//! that is empty or always zero), which sort on a click and print whole.

use std::fmt::Write as _;

use stickslip_study::Columns;

/// Text made safe inside HTML.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A number for a table cell: four significant digits, or "-" for a null.
pub fn number(v: f64) -> String {
    if !v.is_finite() {
        return "-".to_string();
    }
    if v == v.trunc() && v.abs() < 1e9 {
        return format!("{v:.0}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
    format!("{v:.digits$}")
}

/// An estimate with its interval: "0.63 [0.41, 0.80]"; the estimate alone where the
/// interval is missing, "-" where the estimate is.
pub fn interval(x: f64, lo: f64, hi: f64) -> String {
    match (x.is_finite(), lo.is_finite() && hi.is_finite()) {
        (false, _) => "-".to_string(),
        (true, false) => number(x),
        (true, true) => format!("{} [{}, {}]", number(x), number(lo), number(hi)),
    }
}

/// A table cell: its text and its sort key (none: sorts as text).
pub type Cell = (String, Option<f64>);

/// One column of a curated table: a heading and its cells.
pub struct Column {
    pub heading: String,
    pub cells: Vec<Cell>,
    /// Kept even when every cell is empty or zero (a count, a cell of the map).
    pub always: bool,
    /// A column that says which row this is (a grid axis): kept, but a table of
    /// such columns alone says nothing and is not written.
    pub axis: bool,
}

impl Column {
    /// Column `name` of `t` as it is, under `heading`.
    pub fn plain(t: &Columns, name: &str, heading: String) -> Option<Column> {
        Column::plain_per(t, name, heading, 1.0)
    }

    /// Column `name` of `t` in the unit its heading writes: its numbers divided by
    /// `factor` (1000 for a force the heading writes in kN: `figure::shown`).
    pub fn plain_per(t: &Columns, name: &str, heading: String, factor: f64) -> Option<Column> {
        let cells = if let Some(v) = t.numbers(name) {
            v.iter().map(|&x| (number(x / factor), Some(x))).collect()
        } else {
            let s = t.strings(name)?;
            s.iter().map(|s| (s.clone().unwrap_or_else(|| "-".to_string()), None)).collect()
        };
        Some(Column { heading, cells, always: false, axis: false })
    }

    /// Column `name` of `t` with its interval from `lo` and `hi`, sorted by the estimate.
    pub fn with_interval(t: &Columns, name: &str, lo: &str, hi: &str, heading: String) -> Option<Column> {
        Column::with_interval_per(t, name, lo, hi, heading, 1.0)
    }

    /// [`Column::with_interval`] in the heading's unit, the numbers divided by `factor`.
    pub fn with_interval_per(
        t: &Columns,
        name: &str,
        lo: &str,
        hi: &str,
        heading: String,
        factor: f64,
    ) -> Option<Column> {
        let x = t.numbers(name)?;
        let nan = vec![f64::NAN; t.rows];
        let (l, h) = (t.numbers(lo).unwrap_or_else(|| nan.clone()), t.numbers(hi).unwrap_or(nan));
        let cells = (0..t.rows)
            .map(|r| (interval(x[r] / factor, l[r] / factor, h[r] / factor), Some(x[r])))
            .collect();
        Some(Column { heading, cells, always: false, axis: false })
    }

    /// A column that stays whatever its cells (a count).
    pub fn kept(mut self) -> Column {
        self.always = true;
        self
    }

    /// A column that says which row this is (a grid axis).
    pub fn axis(mut self) -> Column {
        self.axis = true;
        self
    }

    /// Whether the column says something: some cell neither empty nor zero.
    fn informative(&self) -> bool {
        self.always
            || self.axis
            || self.cells.iter().any(|(text, key)| match key {
                Some(k) => k.is_finite() && *k != 0.0,
                None => !text.is_empty() && text != "-",
            })
    }
}

/// Writes a sortable table of `columns`, leaving out those that say nothing; returns how
/// many columns it wrote (none: nothing is written).
pub fn table(out: &mut String, id: &str, columns: Vec<Column>) -> usize {
    let columns: Vec<Column> = columns.into_iter().filter(Column::informative).collect();
    let rows = columns.first().map_or(0, |c| c.cells.len());
    if columns.iter().all(|c| c.axis) {
        return 0;
    }
    let _ = write!(out, "<div class=\"scroll\"><table class=\"sortable\" id=\"{id}\"><thead><tr>");
    for c in &columns {
        let _ = write!(out, "<th title=\"sort\">{}</th>", escape(&c.heading));
    }
    out.push_str("</tr></thead><tbody>\n");
    for row in 0..rows {
        out.push_str("<tr>");
        for c in &columns {
            let (text, key) = &c.cells[row];
            match key {
                Some(k) if k.is_finite() => {
                    let _ = write!(out, "<td class=\"num\" data-v=\"{k}\">{}</td>", escape(text));
                }
                _ => {
                    let _ = write!(out, "<td>{}</td>", escape(text));
                }
            }
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody></table></div>\n");
    columns.len()
}

/// The page's style: for the screen, and for print (A4 landscape, every table whole:
/// no scroll boxes, headings repeated on each page, rows kept together).
pub const STYLE: &str = "body{font-family:DejaVu Sans,Verdana,sans-serif;margin:2em auto;max-width:1150px;color:#222}\
h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}table{border-collapse:collapse;font-size:.85em;margin:1em 0}\
th,td{border:1px solid #ddd;padding:.25em .5em}th{background:#f2f2f2;cursor:pointer;position:sticky;top:0}\
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}figure{margin:1.5em 0}figure svg{max-width:100%;height:auto}\
figcaption .file{color:#888;font-size:.85em}.scroll{max-height:32em;overflow:auto}code{background:#f4f4f4;padding:0 .2em}\
.answer{background:#f7f9fc;border-left:4px solid #3b6ea8;padding:.5em 1em}dl.model{columns:2;font-size:.85em}dl.model div{break-inside:avoid}dl.model dt{font-weight:bold;margin-top:.4em}dl.model dd{margin:0 0 0 1em}\
@page{size:A4 landscape;margin:12mm}\
@media print{body{margin:0;max-width:none;font-size:9pt}.scroll{max-height:none;overflow:visible}\
table{font-size:7pt;width:100%;page-break-inside:auto}thead{display:table-header-group}tr,figure{page-break-inside:avoid}\
th{position:static;cursor:auto}h2{page-break-after:avoid}figure svg{max-height:160mm;width:auto}code{background:none}}";

/// Sorting on a click of a heading (numbers by their value, text as text).
pub const SCRIPT: &str = "document.querySelectorAll('table.sortable').forEach(function(t){\
t.querySelectorAll('th').forEach(function(th,i){th.addEventListener('click',function(){\
var body=t.tBodies[0],rows=Array.prototype.slice.call(body.rows),up=th.dataset.up!=='1';\
t.querySelectorAll('th').forEach(function(h){delete h.dataset.up;});if(up){th.dataset.up='1';}\
rows.sort(function(a,b){var x=a.cells[i],y=b.cells[i],p=parseFloat(x.dataset.v),q=parseFloat(y.dataset.v);\
var c=(!isNaN(p)&&!isNaN(q))?p-q:x.textContent.localeCompare(y.textContent);return up?c:-c;});\
rows.forEach(function(r){body.appendChild(r);});});});});";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_numbers_are_short() {
        assert_eq!(escape("<a href='x'>&</a>"), "&lt;a href=&#39;x&#39;&gt;&amp;&lt;/a&gt;");
        assert_eq!(number(0.123456), "0.1235");
        assert_eq!(number(4321.0), "4321");
        assert_eq!(number(f64::NAN), "-");
        assert_eq!(interval(0.625, 0.41, 0.8), "0.6250 [0.4100, 0.8000]");
        assert_eq!(interval(0.5, f64::NAN, f64::NAN), "0.5000");
        assert_eq!(interval(f64::NAN, 0.1, 0.2), "-");
    }

    #[test]
    fn columns_that_say_nothing_are_left_out() {
        let col = |heading: &str, cells: Vec<Cell>| Column {
            heading: heading.into(),
            cells,
            always: false,
            axis: false,
        };
        let mut out = String::new();
        let written = table(
            &mut out,
            "t",
            vec![
                col("speed", vec![("40".into(), Some(40.0)), ("80".into(), Some(80.0))]).axis(),
                col("all null", vec![("-".into(), Some(f64::NAN)), ("-".into(), None)]),
                col("always zero", vec![("0".into(), Some(0.0)), ("0".into(), Some(0.0))]),
                col("severity", vec![("0".into(), Some(0.0)), ("1.5".into(), Some(1.5))]),
            ],
        );
        assert_eq!(written, 2);
        assert!(out.contains(">speed<") && out.contains(">severity<"));
        assert!(!out.contains("all null") && !out.contains("always zero"));
        // Only a grid axis: nothing to show, nothing written.
        let mut none = String::new();
        assert_eq!(table(&mut none, "t", vec![col("speed", vec![("40".into(), Some(40.0))]).axis()]), 0);
        assert!(none.is_empty());
    }
}
