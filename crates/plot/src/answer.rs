//! The top of report.html: what the study asked and its answer, before any table: the
//! critical value per grid point of a boundary study, the stick-slip probability over
//! the grid, the ranking of a sensitivity study's inputs, a calibration's posterior.

use std::collections::HashMap;
use std::fmt::Write as _;

use stickslip_study::columns::{self as col, stat};
use stickslip_study::{Columns, Plan, ResultsDir, Table};

use crate::PlotError;
use crate::figure::{factor, label};
use crate::html::{Column, escape, interval, number, table};

/// Writes the answer section.
pub fn write(
    out: &mut String,
    results: &ResultsDir,
    plan: &Plan,
    summary: &Columns,
) -> Result<(), PlotError> {
    out.push_str("<h2>The answer</h2>\n<div class=\"answer\">\n");
    if plan.calibration.is_some() {
        calibration(out, &results.columns(Table::Calibration)?);
    } else if plan.is_boundary() && results.has(Table::BoundarySummary) {
        boundary(out, plan, &results.columns(Table::BoundarySummary)?);
    } else {
        probability(out, plan, summary);
    }
    if results.has(Table::Sensitivity) {
        ranking(out, &results.columns(Table::Sensitivity)?);
    }
    out.push_str("</div>\n");
    Ok(())
}

/// A boundary study: the critical value per grid point of the study's own grid.
fn boundary(out: &mut String, plan: &Plan, t: &Columns) {
    let axis = plan.study.boundary.as_ref().map_or(String::new(), |b| label(&b.axis));
    let own = plan.own_grid();
    let _ = writeln!(
        out,
        "<p>Asked: the critical {} above which stick-slip stops{}. Answer: its median over the replicates with \
         the median's 95% interval, and the spread of the replicates (p05 to p95).</p>",
        escape(&axis),
        if own.is_empty() { String::new() } else { format!(", at each of {} grid points", t.rows) }
    );
    let mut columns: Vec<Column> = own
        .iter()
        .filter_map(|(p, _)| Column::plain_per(t, &p.path, label(&p.path), factor(&p.path)).map(Column::axis))
        .collect();
    let critical = plan.on_boundary_axis(col::CRITICAL);
    let c = |s: &str| stat(&critical, s);
    let f = plan.study.boundary.as_ref().map_or(1.0, |b| factor(&b.axis));
    columns.extend(
        Column::with_interval_per(
            t,
            &c("p50"),
            &c("p50_lo"),
            &c("p50_hi"),
            format!("critical {axis}: median [95%]"),
            f,
        )
        .map(Column::kept),
    );
    columns.extend(Column::with_interval_per(
        t,
        &c("p50"),
        &c("p05"),
        &c("p95"),
        "median [p05, p95] of the replicates".to_string(),
        f,
    ));
    columns.extend(Column::plain(t, &c("n"), "replicates with one".to_string()).map(Column::kept));
    columns.extend(Column::plain(t, col::NEVER_STICK_SLIP, "never stick-slip".to_string()));
    columns.extend(Column::plain(t, col::ALWAYS_STICK_SLIP, "always stick-slip".to_string()));
    columns.extend(Column::plain(t, col::MULTIPLE_TRANSITIONS, "more than one transition".to_string()));
    columns.extend(Column::plain(t, col::STICK_SLIP_ABOVE, "stick-slip at the top".to_string()));
    columns.extend(Column::plain(t, col::SUSPECTED_WINDOWS, "suspected windows".to_string()));
    table(out, "answer-boundary", columns);
    let suspected =
        t.numbers(col::SUSPECTED_WINDOWS).unwrap_or_default().iter().filter(|&&n| n > 0.0).count();
    if suspected > 0 {
        let _ = writeln!(
            out,
            "<p>At {suspected} grid point(s) a window of the other regime may hide where the finder did not look \
             (the boundary section lists where): the critical value there may be too low.</p>"
        );
    }
}

/// A study of samples: the stick-slip probability at each grid point, as a map where the
/// grid has two axes.
fn probability(out: &mut String, plan: &Plan, t: &Columns) {
    let p = t.numbers(col::PROBABILITY).unwrap_or_default();
    let lo = t.numbers(col::PROBABILITY_LO).unwrap_or_else(|| vec![f64::NAN; t.rows]);
    let hi = t.numbers(col::PROBABILITY_HI).unwrap_or_else(|| vec![f64::NAN; t.rows]);
    let sticking = p.iter().filter(|&&x| x >= 0.5).count();
    let uncertain = plan.replicates > 1;
    let axes: Vec<String> = plan.grid().iter().map(|(p, _)| label(&p.path)).collect();
    let _ = writeln!(
        out,
        "<p>Asked: where the string sticks and slips{}{}. Answer: stick-slip {} at {sticking} of {} grid point(s){}.</p>",
        if axes.is_empty() { String::new() } else { format!(" over {}", escape(&axes.join(" and "))) },
        if uncertain {
            format!(", over {} draws of the uncertain inputs at each", plan.replicates)
        } else {
            String::new()
        },
        if uncertain { "is more likely than not" } else { "occurs" },
        t.rows,
        if uncertain { "; each cell is the probability with its 95% (Wilson) interval" } else { "" },
    );
    let text = |r: usize| {
        if uncertain {
            interval(p[r], lo[r], hi[r])
        } else if p[r].is_nan() {
            "-".to_string()
        } else if p[r] >= 0.5 {
            "stick-slip".to_string()
        } else {
            "rotating".to_string()
        }
    };
    if plan.grid().len() == 2 {
        // The map: the first axis down, the second across.
        let (rows, across) = (&plan.grid()[0], &plan.grid()[1]);
        let (a, b) =
            (t.numbers(&rows.0.path).unwrap_or_default(), t.numbers(&across.0.path).unwrap_or_default());
        let at: HashMap<(u64, u64), usize> =
            (0..t.rows).map(|r| ((a[r].to_bits(), b[r].to_bits()), r)).collect();
        let mut columns = vec![Column {
            heading: label(&rows.0.path),
            cells: rows.1.iter().map(|v| (number(*v / factor(&rows.0.path)), Some(*v))).collect(),
            always: true,
            axis: true,
        }];
        for w in &across.1 {
            let cells = rows
                .1
                .iter()
                .map(|v| match at.get(&(v.to_bits(), w.to_bits())) {
                    Some(&r) => (text(r), Some(p[r])),
                    None => ("-".to_string(), None),
                })
                .collect();
            columns.push(Column {
                heading: crate::figure::label_with_value(&across.0.path, *w),
                cells,
                always: true,
                axis: false,
            });
        }
        table(out, "answer-map", columns);
    } else if !plan.grid().is_empty() {
        let mut columns: Vec<Column> = plan
            .grid()
            .iter()
            .filter_map(|(g, _)| {
                Column::plain_per(t, &g.path, label(&g.path), factor(&g.path)).map(Column::axis)
            })
            .collect();
        columns.push(Column {
            heading: if uncertain {
                "stick-slip probability [95%]".to_string()
            } else {
                "regime".to_string()
            },
            cells: (0..t.rows).map(|r| (text(r), Some(p[r]))).collect(),
            always: true,
            axis: false,
        });
        table(out, "answer-grid", columns);
    }
}

/// A sensitivity study: each metric's inputs ranked by their total index, averaged over
/// the grid points where it is defined.
fn ranking(out: &mut String, t: &Columns) {
    let (metric, parameter) =
        (t.strings(col::METRIC).unwrap_or(&[]), t.strings(col::PARAMETER).unwrap_or(&[]));
    let (st, s1) = (t.numbers("ST").unwrap_or_default(), t.numbers("S1").unwrap_or_default());
    let mut metrics: Vec<String> = Vec::new();
    let mut totals: HashMap<(String, String), Vec<(f64, f64)>> = HashMap::new();
    let mut order: Vec<(String, String)> = Vec::new();
    for r in 0..t.rows {
        let (Some(m), Some(p)) = (metric[r].clone(), parameter[r].clone()) else { continue };
        if !metrics.contains(&m) {
            metrics.push(m.clone());
        }
        let key = (m, p);
        if !totals.contains_key(&key) {
            order.push(key.clone());
        }
        let values = totals.entry(key).or_default();
        if st[r].is_finite() && s1[r].is_finite() {
            values.push((st[r], s1[r]));
        }
    }
    for m in &metrics {
        let mut ranked: Vec<(&String, f64, f64, f64, f64, usize)> = order
            .iter()
            .filter(|(mm, _)| mm == m)
            .filter_map(|key| {
                let v = &totals[key];
                if v.is_empty() {
                    return None;
                }
                let n = v.len() as f64;
                let mean_st = v.iter().map(|x| x.0).sum::<f64>() / n;
                let mean_s1 = v.iter().map(|x| x.1).sum::<f64>() / n;
                let (min, max) =
                    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x.0), b.max(x.0)));
                Some((&key.1, mean_st, mean_s1, min, max, v.len()))
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        if ranked.is_empty() {
            let _ = writeln!(
                out,
                "<p>Which input drives <b>{}</b>: no index at any grid point; the metric does not vary over the \
                 design there (sensitivity.parquet's <code>note</code> says why at each).</p>",
                escape(&label(m))
            );
            continue;
        }
        let _ = writeln!(
            out,
            "<p>Which input drives <b>{}</b>: ranked by the total Sobol' index ST, the mean over the grid points \
             where it is defined (its least and greatest there in brackets), with the first-order S1:</p>\n<ol>",
            escape(&label(m))
        );
        for (p, st, s1, min, max, n) in ranked {
            let _ = writeln!(
                out,
                "<li>{}: ST {} [{}, {}], S1 {} ({n} grid point(s))</li>",
                escape(&label(p)),
                number(st),
                number(min),
                number(max),
                number(s1)
            );
        }
        out.push_str("</ol>\n");
    }
}

/// A calibration: the last generation's model probabilities and each parameter's
/// posterior median with its 90% interval, against its prior's.
fn calibration(out: &mut String, t: &Columns) {
    let kind = t.strings(col::KIND).unwrap_or(&[]);
    let generation = t.numbers(col::GENERATION).unwrap_or_default();
    let rows = |which: &'static str| (0..t.rows).filter(move |&r| kind[r].as_deref() == Some(which));
    let last = rows("model").map(|r| generation[r]).fold(f64::NEG_INFINITY, f64::max);
    out.push_str(
        "<p>Asked: the bit-rock law and the parameters that reproduce the log. Answer: the last generation's \
         posterior.</p>\n",
    );
    let models: Vec<usize> = rows("model").filter(|&r| generation[r] == last).collect();
    let sub = t.subset(&models);
    let columns: Vec<Column> = [
        Column::plain(&sub, col::MODEL, "model".to_string()).map(Column::kept),
        Column::plain(&sub, "prior_probability", "prior probability".to_string()).map(Column::kept),
        Column::plain(&sub, "probability", "posterior probability".to_string()).map(Column::kept),
    ]
    .into_iter()
    .flatten()
    .collect();
    table(out, "answer-models", columns);
    let params: Vec<usize> = rows("parameter").collect();
    let sub = t.subset(&params);
    let columns: Vec<Column> = [
        Column::plain(&sub, col::MODEL, "model".to_string()).map(Column::kept),
        Column::plain(&sub, col::PARAMETER, "parameter".to_string()).map(Column::kept),
        Column::with_interval(&sub, "p50", "p05", "p95", "posterior median [p05, p95]".to_string())
            .map(Column::kept),
        Column::with_interval(
            &sub,
            "prior_mean",
            "prior_p05",
            "prior_p95",
            "prior mean [p05, p95]".to_string(),
        ),
    ]
    .into_iter()
    .flatten()
    .collect();
    table(out, "answer-parameters", columns);
}
