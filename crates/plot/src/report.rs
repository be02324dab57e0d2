//! `report.html`: one self-contained page to share or file a finished study (no network,
//! no other file), in the order a reader asks: the study's question and its answer
//! first (`answer`), then the study (its design, the model's values, its identity), its
//! figures inlined as SVG with captions in words, the curated tables (`html`: headings
//! with units, intervals as "x [lo, hi]", no empty or always-zero column, the summary in
//! column groups so that each prints whole), the numerical error bars, the failures, and
//! how the directory was made. It prints on A4 landscape with every row and column.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use stickslip_study::columns::{self as col, stat};
use stickslip_study::{Columns, Plan, ResultsDir, StudyError, Table};

use crate::PlotError;
use crate::figure::{factor, label, label_with_value};
use crate::html::{Column, SCRIPT, STYLE, escape, number, table};

/// Metrics per column group of the printed summary: each group is a table of its own
/// (the grid's columns, then a median with its interval and the p95 for each metric),
/// narrow enough for a page.
const METRICS_PER_GROUP: usize = 3;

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
            "The map over the grid: the colour its metric, the line the stick-slip boundary (probability 1/2, or the boundary finder's critical value) where there is one"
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
        s if s.starts_with(crate::figures::ON_REQUEST) => (
            format!(
                "The time series of sample {}, drawn on request (plot --sample)",
                s.trim_start_matches(crate::figures::ON_REQUEST)
            ),
            String::new(),
        ),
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
    crate::answer::write(&mut out, &results, &plan, &summary)?;
    study_words(&mut out, &plan, &runs);
    design_words(&mut out, &study_json);
    let mut varied: Vec<String> = plan.params().iter().map(|p| p.path.clone()).collect();
    varied.extend(s.boundary.as_ref().map(|b| b.axis.clone()));
    model_values(&mut out, &study_json, &varied);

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

    if results.has(Table::Calibration) {
        calibration_tables(&mut out, &results.columns(Table::Calibration)?);
    }
    let grid: Vec<String> = plan.grid().iter().map(|(p, _)| p.path.clone()).collect();
    if plan.calibration.is_none() {
        summary_tables(&mut out, &grid, &summary);
    }
    if results.has(Table::Sensitivity) {
        let t = results.columns(Table::Sensitivity)?;
        let mut columns = grid_columns(&t, &grid);
        columns.extend(Column::plain(&t, col::METRIC, "metric".to_string()).map(Column::kept));
        columns.extend(Column::plain(&t, col::PARAMETER, "parameter".to_string()).map(Column::kept));
        columns.extend(Column::with_interval(&t, "S1", "S1_lo", "S1_hi", "first order S1 [95%]".to_string()));
        columns.extend(Column::with_interval(&t, "ST", "ST_lo", "ST_hi", "total ST [95%]".to_string()));
        columns.extend(Column::plain(&t, col::NOTE, "note".to_string()));
        out.push_str(
            "<h2>Sensitivity</h2>\n<p>Sobol' indices, first order (S1) and total (ST), with their 95% bootstrap \
             intervals; <code>sensitivity.parquet</code> has the estimates from a quarter and a half of the base \
             rows too.</p>\n",
        );
        table(&mut out, "sensitivity", columns);
    }
    if results.has(Table::BoundarySummary) {
        boundary_table(&mut out, &plan, &grid, &results.columns(Table::BoundarySummary)?);
    }
    if results.has(Table::Convergence) {
        error_bars(&mut out, &results, &plan)?;
    }
    failures(&mut out, &plan, &runs);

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

/// The grid's columns of table `t`, kept whatever their values.
fn grid_columns(t: &Columns, grid: &[String]) -> Vec<Column> {
    grid.iter().filter_map(|g| Column::plain_per(t, g, label(g), factor(g)).map(Column::axis)).collect()
}

/// The study in words: its runs, their length, step and elements, the grid and the
/// distributions.
fn study_words(out: &mut String, plan: &Plan, runs: &Columns) {
    let s = &plan.study;
    let sim = &s.simulation;
    if let Some(c) = &plan.calibration {
        calibration_words(out, c, s);
    } else {
        // A boundary study's runs are its lines' scans, probes and bisections.
        let counted = match plan.boundary_counts() {
            Some(b) => format!(
                "{} runs on {} lines ({} grid point(s) &times; {} replicate(s), each a scan of {} points, its probes \
                 and bisections)",
                runs.rows,
                b.lines,
                b.lines / b.replicates,
                b.replicates,
                b.scan_points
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
         on {} elements; the metrics cover {}. <code>docs/model.md</code> in the repository states every \
         equation.</p>\n<ul>\n",
            sim.max_duration_s(),
            sim.dt_s,
            sim.elements,
            escape(&sim.window_text())
        );
    }
    for (param, values) in plan.grid() {
        let shown: Vec<String> = values.iter().take(8).map(|v| number(*v / factor(&param.path))).collect();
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
}

/// The design (its method, size and seed) and the study's identity: its hash and the
/// engine that made it.
fn design_words(out: &mut String, study_json: &serde_json::Value) {
    let study = &study_json["study"];
    let text = |v: &serde_json::Value| match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Null => "-".to_string(),
        v => v.to_string(),
    };
    let mut design = Vec::new();
    if study["random"].is_object() {
        let r = &study["random"];
        let method = if r["import"].is_object() {
            "imported".to_string()
        } else {
            text(&r["method"]).replace('_', " ")
        };
        design.push(format!(
            "random design: {method}, {} sample(s) per grid point, seed {}",
            text(&r["samples"]),
            text(&r["seed"])
        ));
    }
    if study["sensitivity"].is_object() {
        let r = &study["sensitivity"];
        design.push(format!(
            "sensitivity: Saltelli's design on Sobol' points, N = {}, seed {}",
            text(&r["samples"]),
            text(&r["seed"])
        ));
    }
    if study["boundary"].is_object() {
        let b = &study["boundary"];
        design.push(format!(
            "boundary: {} from {} to {}, a scan of {} points, bisection to {}",
            text(&b["axis"]),
            text(&b["from"]),
            text(&b["to"]),
            text(&b["scan"]),
            text(&b["tolerance"])
        ));
    }
    if study["calibration"].is_object() {
        design.push(format!("calibration seed {}", text(&study["calibration"]["seed"])));
    }
    let identity = &study_json["identity"];
    let build = study_json["provenance"]["build"].as_str().map_or(String::new(), |b| format!(" (build {b})"));
    let _ = writeln!(
        out,
        "<p>{}{}Study hash <code>{}</code>, made by stickslip {}{}.</p>",
        escape(&design.join("; ")),
        if design.is_empty() { "" } else { ". " },
        escape(&text(&identity["hash"])),
        escape(&text(&study_json["engine_version"])),
        escape(&build)
    );
}

/// The model's values, as study.json resolves them (every default filled in): the
/// string's sections, the bit and its law, the WOB, the table and top drive, the
/// damping, the wall and the integrator. What a part does not use (the RGD law's
/// values under another law) is left out, and a field the study varies (`varied`: the
/// grid's, the random design's, the boundary axis) says so instead of its base value.
fn model_values(out: &mut String, study_json: &serde_json::Value, varied: &[String]) {
    let Some(model) = study_json["study"]["model"].as_object() else { return };
    out.push_str("<h3>The model</h3>\n<dl class=\"model\">\n");
    let rgd = model.get("bit").and_then(|b| b["law"].as_str()) == Some("rgd");
    for (part, value) in model {
        let mut items = Vec::new();
        match value {
            serde_json::Value::Array(sections) => {
                for (i, section) in sections.iter().enumerate() {
                    let mut leaves = Vec::new();
                    flatten(section, "", &format!("{part}.{i}"), varied, &mut leaves);
                    items.push(format!(
                        "{} {}: {}",
                        label(part).trim_end_matches('s'),
                        i + 1,
                        leaves.join(", ")
                    ));
                }
            }
            v => {
                let mut leaves = Vec::new();
                for (key, v) in v.as_object().into_iter().flatten() {
                    if key == "rgd" && !rgd {
                        continue;
                    }
                    flatten(v, key, part, varied, &mut leaves);
                }
                items.push(leaves.join(", "));
            }
        }
        let _ = writeln!(
            out,
            "<div><dt>{}</dt><dd>{}</dd></div>",
            escape(&label(part)),
            escape(&items.join("; "))
        );
    }
    out.push_str("</dl>\n");
}

/// `value`'s leaves as "name = value unit", nulls left out; `key` is the leaf's path
/// within its part `part` of the model, and a leaf whose path the study varies reads
/// "varied".
fn flatten(value: &serde_json::Value, key: &str, part: &str, varied: &[String], out: &mut Vec<String>) {
    let full = if key.is_empty() { part.to_string() } else { format!("{part}.{key}") };
    if !matches!(value, serde_json::Value::Object(_))
        && varied.iter().any(|v| *v == full || v.strip_prefix("model.") == Some(full.as_str()))
    {
        out.push(format!("{} varied (the grid or the distributions above)", label(key)));
        return;
    }
    match value {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                let path = if key.is_empty() { k.clone() } else { format!("{key}.{k}") };
                flatten(v, &path, part, varied, out);
            }
        }
        serde_json::Value::Null => {}
        serde_json::Value::Number(n) => out.push(label_with_value(key, n.as_f64().unwrap_or(f64::NAN))),
        serde_json::Value::Bool(b) => out.push(format!("{} {}", label(key), if *b { "on" } else { "off" })),
        serde_json::Value::String(s) => out.push(format!("{} = {s}", label(key))),
        serde_json::Value::Array(a) => {
            out.push(format!("{} = {}", label(key), serde_json::Value::Array(a.clone())))
        }
    }
}

/// The summary, one row per grid point, in column groups that each print whole: the
/// probability first, then a few metrics at a time.
fn summary_tables(out: &mut String, grid: &[String], summary: &Columns) {
    out.push_str(
        "<h2>Summary</h2>\n<p>One row per grid point (click a heading to sort), in groups of columns. Intervals \
         are 95%: Wilson's for the probability, order statistics for the median. A column with no value, or zero \
         at every grid point, is left out; <code>summary.parquet</code> has every statistic.</p>\n",
    );
    let mut columns = grid_columns(summary, grid);
    columns.extend(Column::plain(summary, col::SAMPLES, "samples".to_string()).map(Column::kept));
    columns.extend(Column::plain(summary, col::FAILED_SAMPLES, "failed".to_string()));
    columns.extend(Column::with_interval(
        summary,
        col::PROBABILITY,
        col::PROBABILITY_LO,
        col::PROBABILITY_HI,
        "stick-slip probability [95%]".to_string(),
    ));
    table(out, "summary", columns);
    for (g, metrics) in col::SUMMARISED.chunks(METRICS_PER_GROUP).enumerate() {
        let mut columns = grid_columns(summary, grid);
        for m in metrics {
            let name = label(m);
            columns.extend(Column::with_interval_per(
                summary,
                &stat(m, "p50"),
                &stat(m, "p50_lo"),
                &stat(m, "p50_hi"),
                format!("{name}: median [95%]"),
                factor(m),
            ));
            columns.extend(Column::plain_per(summary, &stat(m, "p95"), format!("{name}: p95"), factor(m)));
            columns.extend(Column::plain(
                summary,
                &stickslip_study::convergence::error_column(m),
                format!("{name}: discretisation error"),
            ));
        }
        table(out, &format!("summary-{}", g + 1), columns);
    }
}

/// The boundary: the critical value per grid point of the study's own grid.
fn boundary_table(out: &mut String, plan: &Plan, grid: &[String], t: &Columns) {
    let own = &grid[..plan.own_grid().len()];
    let axis = plan.study.boundary.as_ref().map_or(String::new(), |b| label(&b.axis));
    let critical = plan.on_boundary_axis(col::CRITICAL);
    let c = |s: &str| stat(&critical, s);
    let f = plan.study.boundary.as_ref().map_or(1.0, |b| factor(&b.axis));
    let mut columns = grid_columns(t, own);
    columns.extend(Column::plain(t, col::REPLICATES, "replicates".to_string()).map(Column::kept));
    columns.extend(Column::plain(t, &c("n"), "with a critical value".to_string()).map(Column::kept));
    columns.extend(Column::with_interval_per(
        t,
        &c("p50"),
        &c("p50_lo"),
        &c("p50_hi"),
        format!("critical {axis}: median [95%]"),
        f,
    ));
    columns.extend(Column::plain_per(t, &c("p05"), "p05".to_string(), f));
    columns.extend(Column::plain_per(t, &c("p95"), "p95".to_string(), f));
    columns.extend(Column::plain_per(t, &c("mean"), "mean".to_string(), f));
    columns.extend(Column::plain(t, col::MULTIPLE_TRANSITIONS, "more than one transition".to_string()));
    columns.extend(Column::plain(t, col::ALWAYS_STICK_SLIP, "always stick-slip".to_string()));
    columns.extend(Column::plain(t, col::NEVER_STICK_SLIP, "never stick-slip".to_string()));
    columns.extend(Column::plain(t, col::STICK_SLIP_ABOVE, "stick-slip above".to_string()));
    columns.extend(Column::plain(t, col::UNCONVERGED, "unconverged brackets".to_string()));
    columns.extend(Column::plain(t, col::SUSPECTED_WINDOWS, "suspected windows".to_string()));
    let _ = write!(
        out,
        "<h2>The boundary</h2>\n<p>The critical {} above which stick-slip stops, found by a scan and bisection: \
         its statistics over the replicates that have one, the median's 95% interval from order statistics, and \
         the replicates without one. <code>boundary.parquet</code> has every transition.</p>\n",
        escape(&axis)
    );
    table(out, "boundary", columns);
    // Where a window of the other regime may hide unseen: said, not only counted.
    let suspected: Vec<&str> =
        t.strings(col::SUSPECTED).unwrap_or(&[]).iter().flatten().map(String::as_str).collect();
    if !suspected.is_empty() {
        out.push_str(
            "<p>Suspected windows (stretches of a line where a window of the other regime narrower than the \
             probes may hide, so that the critical value above may be too low):</p>\n<ul>\n",
        );
        for text in suspected {
            let _ = writeln!(out, "<li>{}</li>", escape(text));
        }
        out.push_str("</ul>\n");
    }
}

/// A calibration's models and parameters, then its generations.
fn calibration_tables(out: &mut String, t: &Columns) {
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
        let rows: Vec<usize> = (0..t.rows).filter(|&r| kind[r].as_deref() == Some(which)).collect();
        let sub = t.subset(&rows);
        let columns: Vec<Column> = header
            .iter()
            .filter_map(|c| Column::plain(&sub, c, c.replace('_', " ")).map(Column::kept))
            .collect();
        let _ = writeln!(out, "<p>{words}</p>");
        table(out, which, columns);
    }
}

/// The numerical error bars: what convergence.parquet holds and its warnings.
fn error_bars(out: &mut String, results: &ResultsDir, plan: &Plan) -> Result<(), PlotError> {
    let warnings = stickslip_study::discretisation_warnings(results, plan)?;
    let _ = write!(
        out,
        "<h2>Numerical error bars</h2>\n<p><code>convergence.parquet</code> holds replicates rerun at refinements \
         of the discretisation; the summary's discretisation errors give the largest estimated relative error of \
         the study's own runs per grid point{}.</p>\n",
        plan.study.convergence.as_ref().map_or(String::new(), |c| format!(
            " ({} replicate(s) per grid point, {} refinement(s){})",
            c.samples,
            c.levels,
            if c.dt { " of mesh and time step" } else { " of the mesh" }
        ))
    );
    if warnings.is_empty() {
        out.push_str(
            "<p>No discretisation error exceeds its sampling interval, and no regime changes under refinement.</p>\n",
        );
    } else {
        out.push_str("<ul class=\"warnings\">\n");
        for w in &warnings {
            let _ = writeln!(out, "<li>warning: {}</li>", escape(w));
        }
        out.push_str("</ul>\n");
    }
    Ok(())
}

/// The failed runs and their reasons (the first 200).
fn failures(out: &mut String, plan: &Plan, runs: &Columns) {
    let status = runs.strings(col::STATUS).unwrap_or(&[]);
    let failed: Vec<usize> = (0..runs.rows).filter(|&r| status[r].as_deref() == Some(col::FAILED)).collect();
    let what = if plan.is_boundary() || plan.calibration.is_some() { "runs" } else { "samples" };
    let _ = write!(out, "<h2>Failures</h2>\n<p>{} of {} {what} failed.</p>\n", failed.len(), runs.rows);
    if !failed.is_empty() {
        let first: Vec<usize> = failed.iter().copied().take(200).collect();
        let sub = runs.subset(&first);
        let columns: Vec<Column> = [col::SAMPLE, col::ERROR]
            .iter()
            .filter_map(|c| Column::plain(&sub, c, c.to_string()).map(Column::kept))
            .collect();
        table(out, "failures", columns);
        if failed.len() > 200 {
            let _ = writeln!(out, "<p>The first 200 are shown; runs.parquet has all {}.</p>", failed.len());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 26, defect 7: the report's captions were the figures' file names.
    #[test]
    fn figures_have_captions_in_words() {
        assert!(caption("map").starts_with("The map over the grid"));
        assert_eq!(caption("map-severity_p95"), "The map of severity p95 over the grid.");
        assert!(caption("map-bit-law-rgd").ends_with("where there is one, bit law rgd."));
        assert!(caption("lines-bit-law-stribeck").ends_with(", bit law stribeck."));
        assert_eq!(caption("timeseries-17"), "The time series of sample 17.");
        assert!(caption("posterior-predictive").contains("predictive check"));
    }
}
