//! `report.html`: one self-contained page to share a finished study (no network, no
//! other file): the study in words, its figures inlined as SVG, the summary as a table
//! that sorts on a click, the sensitivity indices where there are some, the failures
//! with their reasons, and how the directory was made.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use stickslip_study::columns::{self as col, stat};
use stickslip_study::{Columns, ResultsDir, StudyError, Table};

use crate::PlotError;
use crate::figure::label;

/// Text made safe inside HTML.
fn escape(text: &str) -> String {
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
fn number(v: f64) -> String {
    if !v.is_finite() {
        return "-".to_string();
    }
    if v == v.trunc() && v.abs() < 1e9 {
        return format!("{v:.0}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 8) as usize;
    format!("{v:.digits$}")
}

/// One sortable table: `header` and rows of (text, sort key) cells.
fn table(out: &mut String, id: &str, header: &[String], rows: &[Vec<(String, Option<f64>)>]) {
    let _ = write!(out, "<table class=\"sortable\" id=\"{id}\"><thead><tr>");
    for h in header {
        let _ = write!(out, "<th title=\"sort\">{}</th>", escape(h));
    }
    out.push_str("</tr></thead><tbody>\n");
    for row in rows {
        out.push_str("<tr>");
        for (text, key) in row {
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
    out.push_str("</tbody></table>\n");
}

/// A numeric cell of column `name` at `row`.
fn cell(c: &Columns, name: &str, row: usize) -> (String, Option<f64>) {
    if let Some(v) = c.numbers(name) {
        return (number(v[row]), Some(v[row]));
    }
    let text = c.strings(name).and_then(|s| s[row].clone()).unwrap_or_default();
    (text, None)
}

/// The caption of figure `stem`: what it shows, in words (the file name follows it).
fn caption(stem: &str) -> String {
    let facet = |prefix: &str| {
        let rest = stem.strip_prefix(prefix).unwrap_or("").trim_start_matches('-').replace('-', " ");
        if rest.is_empty() { String::new() } else { format!(", {rest}") }
    };
    let (what, rest) = match stem {
        // A metric's map (`plot --metric`): map-<summary column>, whose name has an
        // underscore, then any facet (whose words do not).
        s if s.strip_prefix("map-").and_then(|r| r.split('-').next()).is_some_and(|w| w.contains('_')) => {
            let rest = s.trim_start_matches("map-");
            let (metric, facet) = rest.split_once('-').unwrap_or((rest, ""));
            let facet = if facet.is_empty() { String::new() } else { format!(", {}", facet.replace('-', " ")) };
            (format!("The map of {} over the grid", metric.replace('_', " ")), facet)
        }
        s if s.starts_with("map") => (
            "The map over the grid: the colour its metric, the contour the stick-slip boundary (probability 1/2)"
                .to_string(),
            facet("map"),
        ),
        s if s.starts_with("lines") => (
            "Stick-slip period, peak surface torque and severity against the x axis, one line per value of the other"
                .to_string(),
            facet("lines"),
        ),
        s if s.starts_with("timeseries-") => {
            (format!("The time series of sample {}", s.trim_start_matches("timeseries-")), String::new())
        }
        "overlay" => ("The kept time series overlaid, from the start of the metrics window".to_string(), String::new()),
        "histograms" => ("Stick-slip period and peak surface torque over the samples".to_string(), String::new()),
        "sensitivity" => (
            "Sobol' indices S1 and ST with their bootstrap intervals; crosses mark impossible (unsettled) estimates"
                .to_string(),
            String::new(),
        ),
        "posterior-marginals" => ("Each parameter's posterior, generation by generation".to_string(), String::new()),
        "posterior-pairs" => ("The last generation's particles, pair by pair".to_string(), String::new()),
        "model-probabilities" => ("Each model's posterior probability by generation".to_string(), String::new()),
        "posterior-predictive" => {
            ("The posterior predictive check: the log over the series of posterior draws".to_string(), String::new())
        }
        other => (other.to_string(), String::new()),
    };
    format!("{what}{rest}.")
}

/// The order figures appear in: maps and lines first, the time series last.
fn figure_rank(name: &str) -> (usize, String) {
    let rank = [
        "map",
        "lines",
        "sensitivity",
        "histograms",
        "posterior-marginals",
        "posterior-pairs",
        "model",
        "posterior-predictive",
        "overlay",
    ]
    .iter()
    .position(|p| name.starts_with(p))
    .unwrap_or(9);
    (rank, name.to_string())
}

const STYLE: &str = "body{font-family:DejaVu Sans,Verdana,sans-serif;margin:2em auto;max-width:1150px;color:#222}\
h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}table{border-collapse:collapse;font-size:.85em;margin:1em 0}\
th,td{border:1px solid #ddd;padding:.25em .5em}th{background:#f2f2f2;cursor:pointer;position:sticky;top:0}\
td.num{text-align:right;font-variant-numeric:tabular-nums}figure{margin:1.5em 0}figure svg{max-width:100%;height:auto}figcaption .file{color:#888;font-size:.85em}\
.scroll{max-height:32em;overflow:auto}code{background:#f4f4f4;padding:0 .2em}";

const SCRIPT: &str = "document.querySelectorAll('table.sortable').forEach(function(t){\
t.querySelectorAll('th').forEach(function(th,i){th.addEventListener('click',function(){\
var body=t.tBodies[0],rows=Array.prototype.slice.call(body.rows),up=th.dataset.up!=='1';\
t.querySelectorAll('th').forEach(function(h){delete h.dataset.up;});if(up){th.dataset.up='1';}\
rows.sort(function(a,b){var x=a.cells[i],y=b.cells[i],p=parseFloat(x.dataset.v),q=parseFloat(y.dataset.v);\
var c=(!isNaN(p)&&!isNaN(q))?p-q:x.textContent.localeCompare(y.textContent);return up?c:-c;});\
rows.forEach(function(r){body.appendChild(r);});});});});";

/// The words of a calibration: its log, what it compares and what it calibrates.
fn calibration_words(
    out: &mut String,
    c: &stickslip_study::calibration::CalibrationPlan,
    s: &stickslip_study::Study,
) {
    let (particles, most) = c.budget();
    let data = match s.calibration.as_ref().map(|c| &c.data) {
        Some(stickslip_study::Import::Table(t)) => {
            t.file.clone().unwrap_or_else(|| "a table in the study".into())
        }
        _ => String::new(),
    };
    let _ = write!(
        out,
        "<h2>The study</h2>\n<p>A Bayesian calibration (ABC-SMC with model selection) on the log <code>{}</code>: \
         the statistics of {} from {} s on, {} particles per generation, at most {} runs, each simulating the log's span at \
         dt = {} s on {} elements. Models: {}.</p>\n<ul>\n",
        escape(&data),
        escape(&c.observed_columns().join(", ")),
        number(s.simulation.skip_s.unwrap_or(0.0)),
        particles,
        most,
        s.simulation.dt_s,
        s.simulation.elements,
        escape(&c.models.iter().map(|m| m.label.clone()).collect::<Vec<_>>().join("; ")),
    );
    for (path, dist) in s.calibration.iter().flat_map(|c| c.parameters.iter()) {
        let text = serde_json::to_string(dist).unwrap_or_default();
        let _ = writeln!(out, "<li>prior: {} ~ <code>{}</code></li>", escape(&label(path)), escape(&text));
    }
}

/// Writes `dir/report.html` for the finished study in `dir`; returns its path, or why
/// it was not written (a report.html there that stickslip did not write, which stays).
pub fn write_report(dir: &Path) -> Result<Result<PathBuf, String>, PlotError> {
    let (results, _) = ResultsDir::open(dir)?;
    // Held until the report is written: no drawing changes the figures meanwhile.
    let mut figures = crate::figures::FigureDir::open(results.figures_dir())?;
    let study_json = results.study_json()?;
    let plan = results.plan()?;
    let summary = match plan.calibration {
        Some(_) => Columns::default(),
        None => results.columns(Table::Summary)?,
    };
    let runs = results.columns(Table::Runs)?;
    let s = &plan.study;
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{} - stickslip report</title><style>{STYLE}</style></head><body>\n",
        escape(&s.name)
    );
    let _ = write!(out, "<h1>{}</h1>\n<p>{}</p>\n", escape(&s.name), escape(&s.description));

    // The study in words.
    let sim = &s.simulation;
    if let Some(c) = &plan.calibration {
        calibration_words(&mut out, c, s);
    } else {
        // A boundary study's runs are its lines' scans, probes and bisections.
        let counted = match &plan.boundary {
            Some(b) => format!(
                "{} runs on {} lines ({} grid point(s) &times; {} replicate(s), each a scan of {} points, its probes \
                 and bisections)",
                runs.rows,
                b.lines,
                b.lines / b.replicates,
                b.replicates,
                b.scan.len()
            ),
            None => format!(
                "{} samples: {} grid point(s) &times; {} replicate(s)",
                plan.samples(),
                plan.grid_points,
                plan.replicates
            ),
        };
        let _ = write!(
            out,
            "<h2>The study</h2>\n<p>{counted}. Each simulates at most {} s at dt = {} s \
         on {} elements; the metrics cover {}. The model is the paper's Table 1 except for the \
         overrides in <code>study.json</code>; <code>docs/model.md</code> in the repository states every equation.</p>\n<ul>\n",
            sim.max_duration_s(),
            sim.dt_s,
            sim.elements,
            escape(&sim.window_text())
        );
    }
    for (param, values) in &plan.grid {
        let shown: Vec<String> = values.iter().take(8).map(|v| number(*v)).collect();
        let more = if values.len() > 8 { format!(", ... ({} values)", values.len()) } else { String::new() };
        let _ = writeln!(out, "<li>grid: {} = {}{more}</li>", escape(&label(&param.path)), shown.join(", "));
    }
    let drawn = s
        .random
        .as_ref()
        .map(|r| (&r.parameters, "random"))
        .or(s.sensitivity.as_ref().map(|r| (&r.parameters, "sensitivity")));
    if let Some((parameters, kind)) = drawn {
        for (path, dist) in parameters.iter() {
            let text = serde_json::to_string(dist).unwrap_or_default();
            let _ =
                writeln!(out, "<li>{kind}: {} ~ <code>{}</code></li>", escape(&label(path)), escape(&text));
        }
    }
    out.push_str("</ul>\n");

    // Figures, inlined.
    // Only the figures stickslip drew: a file of the user's is not ours to publish.
    let mut svgs: Vec<PathBuf> = figures.svgs();
    svgs.sort_by_key(|p| figure_rank(&p.file_name().unwrap_or_default().to_string_lossy()));
    if !svgs.is_empty() {
        out.push_str("<h2>Figures</h2>\n");
    }
    for svg in &svgs {
        let text = std::fs::read_to_string(svg).map_err(StudyError::io(svg))?;
        let body = text.find("<svg").map_or(text.as_str(), |i| &text[i..]);
        let name = svg.file_stem().unwrap_or_default().to_string_lossy();
        let _ = writeln!(
            out,
            "<figure>{body}<figcaption>{} <span class=\"file\">({name}.svg)</span></figcaption></figure>",
            escape(&caption(&name))
        );
    }

    // A calibration's answer: its models and parameters, then its generations.
    if results.has(Table::Calibration) {
        let t = results.columns(Table::Calibration)?;
        let kind = t.strings(col::KIND).unwrap_or(&[]);
        let sections: [(&str, &str, &[&str]); 3] = [
            (
                "parameter",
                "The posterior of each parameter (per model, and over all models where there are several) against its prior; <code>ess</code> is the effective sample size of its particles.",
                &[
                    "model",
                    "parameter",
                    "prior_mean",
                    "prior_p05",
                    "prior_p95",
                    "mean",
                    "sd",
                    "p05",
                    "p50",
                    "p95",
                    "ess",
                ],
            ),
            (
                "model",
                "Each model's probability, generation by generation.",
                &["generation", "model", "prior_probability", "probability"],
            ),
            (
                "generation",
                "Each generation's tolerance (the distance a run had to come within), its share of runs accepted, and why the last one was the last.",
                &["generation", "tolerance", "acceptance_rate", "runs", "proposals", "ess", "note"],
            ),
        ];
        out.push_str("<h2>The calibration</h2>\n");
        for (which, words, header) in sections {
            let header: Vec<String> = header.iter().map(|h| h.to_string()).collect();
            let rows: Vec<_> = (0..t.rows)
                .filter(|&r| kind[r].as_deref() == Some(which))
                .map(|r| header.iter().map(|c| cell(&t, c, r)).collect())
                .collect();
            let _ = write!(out, "<p>{words}</p>\n<div class=\"scroll\">");
            table(&mut out, which, &header, &rows);
            out.push_str("</div>\n");
        }
    }

    // The summary.
    let grid: Vec<String> = plan.grid.iter().map(|(p, _)| p.path.clone()).collect();
    let mut columns: Vec<String> = grid.clone();
    columns.extend(
        [col::SAMPLES, col::FAILED_SAMPLES, col::PROBABILITY, col::PROBABILITY_LO, col::PROBABILITY_HI]
            .map(String::from),
    );
    for m in col::SUMMARISED {
        for suffix in ["n", "p50", "p50_lo", "p50_hi", "p95"] {
            columns.push(stat(m, suffix));
        }
    }
    let rows: Vec<Vec<(String, Option<f64>)>> =
        (0..summary.rows).map(|r| columns.iter().map(|c| cell(&summary, c, r)).collect()).collect();
    if plan.calibration.is_none() {
        let _ = write!(
            out,
            "<h2>Summary</h2>\n<p>One row per grid point (click a heading to sort). Intervals are 95%: Wilson's for the \
         probability, order statistics for the median; <code>_n</code> counts the samples used. \
         <code>summary.parquet</code> has every statistic.</p>\n<div class=\"scroll\">"
        );
        table(&mut out, "summary", &columns, &rows);
        out.push_str("</div>\n");
    }

    // Sensitivity.
    if results.has(Table::Sensitivity) {
        let t = results.columns(Table::Sensitivity)?;
        let mut header = grid.clone();
        header.extend([col::METRIC, col::PARAMETER].map(String::from));
        header.extend(col::INDICES.map(String::from));
        header.push(col::NOTE.to_string());
        let rows: Vec<_> = (0..t.rows).map(|r| header.iter().map(|c| cell(&t, c, r)).collect()).collect();
        out.push_str("<h2>Sensitivity</h2>\n<p>Sobol' indices (first order S1, total ST) with their bootstrap intervals.</p>\n<div class=\"scroll\">");
        table(&mut out, "sensitivity", &header, &rows);
        out.push_str("</div>\n");
    }

    // The boundary: the critical value per grid point of the study's own grid.
    if results.has(Table::BoundarySummary) {
        let t = results.columns(Table::BoundarySummary)?;
        let own = &grid[..grid.len().saturating_sub(1)];
        let mut header: Vec<String> = own.to_vec();
        header.push(col::REPLICATES.to_string());
        header.extend(["n", "p05", "p50", "p50_lo", "p50_hi", "p95", "mean"].map(|s| stat(col::CRITICAL, s)));
        header.extend(
            [col::MULTIPLE_TRANSITIONS, col::ALWAYS_STICK_SLIP, col::NEVER_STICK_SLIP, col::STICK_SLIP_ABOVE]
                .map(String::from),
        );
        let rows: Vec<_> = (0..t.rows).map(|r| header.iter().map(|c| cell(&t, c, r)).collect()).collect();
        let axis = s.boundary.as_ref().map_or(String::new(), |b| label(&b.axis));
        let _ = write!(
            out,
            "<h2>The boundary</h2>\n<p>The critical {} above which stick-slip stops, found by a scan and bisection: \
             its statistics over the replicates that have one (<code>_n</code> of them), the median's 95% interval \
             from order statistics, and the replicates without one. <code>boundary.parquet</code> has every \
             transition.</p>\n<div class=\"scroll\">",
            escape(&axis)
        );
        table(&mut out, "boundary", &header, &rows);
        out.push_str("</div>\n");
    }

    // Numerical error bars.
    if results.has(Table::Convergence) {
        let warnings = results.discretisation_warnings(&plan)?;
        let _ = write!(
            out,
            "<h2>Numerical error bars</h2>\n<p><code>convergence.parquet</code> holds replicates rerun at refinements \
             of the discretisation; the summary's <code>_discretisation_error</code> columns give the largest \
             estimated relative error of the study's own runs per grid point{}.</p>\n",
            s.convergence.as_ref().map_or(String::new(), |c| format!(
                " ({} replicate(s) per grid point, {} refinement(s){})",
                c.samples,
                c.levels,
                if c.dt { " of mesh and time step" } else { " of the mesh" }
            ))
        );
        if warnings.is_empty() {
            out.push_str("<p>No discretisation error exceeds its sampling interval, and no regime changes under refinement.</p>\n");
        } else {
            out.push_str("<ul class=\"warnings\">\n");
            for w in &warnings {
                let _ = writeln!(out, "<li>warning: {}</li>", escape(w));
            }
            out.push_str("</ul>\n");
        }
    }

    // Failures.
    let status = runs.strings(col::STATUS).unwrap_or(&[]);
    let failed: Vec<usize> = (0..runs.rows).filter(|&r| status[r].as_deref() == Some(col::FAILED)).collect();
    let what = if plan.boundary.is_some() || plan.calibration.is_some() { "runs" } else { "samples" };
    let _ = write!(out, "<h2>Failures</h2>\n<p>{} of {} {what} failed.</p>\n", failed.len(), runs.rows);
    if !failed.is_empty() {
        let header = [col::SAMPLE.to_string(), col::ERROR.to_string()];
        let rows: Vec<_> =
            failed.iter().take(200).map(|&r| header.iter().map(|c| cell(&runs, c, r)).collect()).collect();
        out.push_str("<div class=\"scroll\">");
        table(&mut out, "failures", &header, &rows);
        out.push_str("</div>\n");
        if failed.len() > 200 {
            let _ = writeln!(out, "<p>The first 200 are shown; runs.parquet has all {}.</p>", failed.len());
        }
    }

    // Provenance.
    out.push_str("<h2>How this was made</h2>\n");
    match stickslip_study::describe_provenance(&study_json) {
        Some(text) => {
            let _ = writeln!(out, "<pre>{}</pre>", escape(&text));
        }
        None => out.push_str("<p>study.json records no provenance.</p>\n"),
    }
    let _ = write!(out, "<script>{SCRIPT}</script>\n</body></html>\n");

    Ok(match figures.write_report(&out)? {
        Some(path) => Ok(path),
        None => Err(figures.skipped.join("; ")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 26, defect 7: the report's captions were the figures' file names.
    #[test]
    fn figures_have_captions_in_words() {
        assert!(caption("map").starts_with("The map over the grid"));
        assert_eq!(caption("map-severity_p95"), "The map of severity p95 over the grid.");
        assert!(caption("map-bit-law-rgd").ends_with("(probability 1/2), bit law rgd."));
        assert!(caption("lines-bit-law-stribeck").ends_with(", bit law stribeck."));
        assert_eq!(caption("timeseries-17"), "The time series of sample 17.");
        assert!(caption("posterior-predictive").contains("predictive check"));
    }

    #[test]
    fn text_is_escaped_and_numbers_are_short() {
        assert_eq!(escape("a < b & \"c\""), "a &lt; b &amp; &quot;c&quot;");
        assert_eq!(number(f64::NAN), "-");
        assert_eq!(number(40.0), "40");
        assert_eq!(number(0.123456), "0.1235");
        assert_eq!(number(5719.0631), "5719");
        assert_eq!(number(3.872), "3.872");
    }
}
