//! Figures: `run` draws them, `plot` redraws them; each is a valid PNG or SVG of its size.

use std::path::Path;

use super::util::*;

/// Width and height of a PNG from its IHDR chunk, after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// Checks an SVG's root element and its declared size.
fn assert_svg(path: &Path, (w, h): (u32, u32)) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head = &text[..text.len().min(400)];
    assert!(head.contains("<svg"), "{} is not an SVG", path.display());
    assert!(head.contains(&format!("width=\"{w}\"")) && head.contains(&format!("height=\"{h}\"")), "{head}");
    assert!(text.trim_end().ends_with("</svg>"));
    assert!(text.contains("<text"), "{} has no text", path.display());
}

#[test]
fn the_smoke_study_draws_every_figure_at_its_size() {
    let dir = scratch("figures");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--quiet"]));
    let figures = dir.join("figures");
    for (name, size) in [
        ("map", (1100, 720)),
        ("lines", (1100, 3 * 330 + 60)),
        ("timeseries-0", (1400, 1100)),
        ("timeseries-17", (1400, 1100)),
        ("overlay", (1100, 44 + 5 * 250)),
    ] {
        assert_eq!(png_size(&figures.join(format!("{name}.png"))), size, "{name}.png");
        assert_svg(&figures.join(format!("{name}.svg")), size);
    }
    let mut names: Vec<String> = std::fs::read_dir(&figures)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    // Ten figures' files, the manifest of what stickslip drew and the drawings' lock.
    assert_eq!(names.len(), 12, "{names:?}");
    assert_eq!(names[..2], [".stickslip-figures", ".stickslip-figures.lock"]);
    // Drawn under temporary names and renamed: none is left behind.
    assert!(names.iter().all(|n| !n.contains("stickslip-tmp")), "{names:?}");
    // The overlay names each sample by its parameters and draws the bit angle (Fig. 3).
    let overlay = std::fs::read_to_string(figures.join("overlay.svg")).unwrap();
    for text in [
        "2 time series overlaid, t = 8-18 s",
        "bit angle (rad)",
        "table speed = 40 rpm, WOB amplitude = 0 kN",
    ] {
        assert!(overlay.contains(text), "overlay.svg lacks `{text}`");
    }

    // `plot --metric` adds that metric's map (issue 26: it recoloured the map itself);
    // an unknown metric is invalid input.
    let out = stickslip(&["plot", dir.to_str().unwrap(), "--metric", "severity"]);
    assert_ok(&out);
    let svg = std::fs::read_to_string(figures.join("map-severity_mean.svg")).unwrap();
    assert!(svg.contains("severity mean"), "the map is not coloured by severity_mean");
    let (code, _, stderr) = status(&stickslip(&["plot", dir.to_str().unwrap(), "--metric", "nope"]));
    assert_eq!(code, 2);
    assert!(stderr.contains("--metric: `nope` is not a column of summary.parquet (allowed: "), "{stderr}");
}

/// The text of every `<text>` element of an SVG.
fn svg_texts(path: &Path) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    svg.split("<text")
        .skip(1)
        .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.trim().to_string()))
        .collect()
}

/// Issue 12: what a reader of each figure sees, checked where a test can: titles in
/// words (never the study's slug), axes that end at the data, legends that say what
/// is drawn, the terms defined.
#[test]
fn every_figure_reads_as_a_figure_for_a_report() {
    let dir = scratch("report-figures");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--quiet"]));
    let figures = dir.join("figures");
    let number = |t: &str| t.replace('\u{2212}', "-").parse::<f64>().ok();
    for name in ["map", "lines", "timeseries-0", "timeseries-17", "overlay"] {
        let texts = svg_texts(&figures.join(format!("{name}.svg")));
        assert!(texts.iter().all(|t| !t.contains("ci-smoke")), "{name}: a title shows the slug: {texts:?}");
    }

    // The map: every tick label inside the data (table speed 40-120 rpm, WOB 0-15 kN,
    // probability 0-1), its title in words, its boundary labelled as interpolated; the
    // WOB axis in kN as the legends write it (issue 26: "7 500 N" on a legend, "14000"
    // on an axis).
    let map = svg_texts(&figures.join("map.svg"));
    let ticks: Vec<f64> = map.iter().filter_map(|t| number(t)).collect();
    assert!(ticks.contains(&0.0) && ticks.contains(&14.0), "{ticks:?}");
    assert!(ticks.iter().all(|&v| (0.0..=120.0).contains(&v)), "a tick outside the data: {ticks:?}");
    assert!(map.iter().any(|t| t == "WOB amplitude (kN)"), "{map:?}");
    assert!(
        map.iter()
            .any(|t| t
                .ends_with("Seconds on two cores: table speed against WOB amplitude, friction uncertain")),
        "{map:?}"
    );
    assert!(map.iter().any(|t| t == "probability 1/2, interpolated between cells"), "{map:?}");

    // The lines: one legend entry per WOB level (not the study's name), severity defined.
    let lines = svg_texts(&figures.join("lines.svg"));
    for entry in ["WOB amplitude = 0 kN", "WOB amplitude = 15 kN", "severity, (max - min bit speed) / 2 Ω"] {
        assert!(lines.iter().any(|t| t == entry), "lines.svg lacks `{entry}`: {lines:?}");
    }

    // A time series: the zoom, the metrics window, the stuck marks and the table speed
    // in the legend; the y axis of the bit speed inside the window's data.
    let series = svg_texts(&figures.join("timeseries-0.svg"));
    for entry in ["zoom: the last 2 s", "metrics window", "table speed 40 rpm", "bit speed (rpm)"] {
        assert!(series.iter().any(|t| t == entry), "timeseries-0.svg lacks `{entry}`: {series:?}");
    }

    // A boundary study draws the finder's critical value over the scan's map.
    let study = study_file(
        &dir,
        "finder.json",
        r#"{"name": "finder-map", "simulation": {"duration_s": 12, "skip_s": 4, "elements": 5},
            "grid": {"wob.amplitude_n": [0, 7500, 15000]},
            "boundary": {"axis": "table.speed_rpm", "from": 30, "to": 90, "scan": 4, "tolerance": 2},
            "random": {"samples": 3, "seed": 1, "parameters": {"bit.friction": {"dist": "uniform", "min": 0.45, "max": 0.55}}}}"#,
    );
    let finder = dir.join("finder");
    assert_ok(&stickslip(&["run", study.to_str().unwrap(), "--out", finder.to_str().unwrap(), "--quiet"]));
    let map = svg_texts(&finder.join("figures").join("map.svg"));
    assert!(map.iter().any(|t| t == "critical value, median (boundary finder)"), "{map:?}");
    assert!(map.iter().any(|t| t.ends_with(": Finder map")), "{map:?}");
    let ticks: Vec<f64> = map.iter().filter_map(|t| number(t)).collect();
    assert!(ticks.iter().all(|&v| (0.0..=15000.0).contains(&v)), "a tick outside the data: {ticks:?}");
}

#[test]
fn no_plot_draws_nothing_and_a_pure_monte_carlo_study_gets_histograms() {
    let dir = scratch("mc-figures");
    let study = study_file(
        &dir,
        "mc.json",
        r#"{ "name": "mc", "simulation": { "duration_s": 8, "skip_s": 2, "elements": 4 },
             "random": { "samples": 12, "seed": 1, "parameters": {
               "table.speed_rpm": { "dist": "uniform", "min": 30, "max": 120 } } } }"#,
    );
    let quiet = dir.join("quiet");
    assert_ok(&stickslip(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        quiet.to_str().unwrap(),
        "--quiet",
        "--no-plot",
    ]));
    assert!(!quiet.join("figures").exists());
    assert_ok(&stickslip(&["plot", quiet.to_str().unwrap()]));
    assert_eq!(png_size(&quiet.join("figures/histograms.png")), (1000, 2 * 380 + 60));
    assert_svg(&quiet.join("figures/histograms.svg"), (1000, 2 * 380 + 60));
    assert!(!quiet.join("figures/map.png").exists());
}

/// `run` writes report.html beside the figures: one self-contained page (no network, no
/// other file) with the study, the figures inlined as SVG, the sortable summary, the
/// failures and the provenance.
#[test]
fn run_writes_a_self_contained_report() {
    let dir = scratch("report");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--quiet"]));
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    for text in [
        "<h1>ci-smoke</h1>",
        "18 samples: 6 grid point(s)",
        "<table class=\"sortable\" id=\"summary\">",
        "stick-slip probability [95%]",
        "0 of 18 samples failed.",
        "How this was made",
        "made by: stickslip ",
    ] {
        assert!(html.contains(text), "report.html lacks `{text}`");
    }
    // Issue 26: the answer first, before any table; the design, the identity and the
    // model's values; curated tables (headings with units, intervals as "x [lo, hi]",
    // no column that is empty or always zero).
    let at = |text: &str| html.find(text).unwrap_or_else(|| panic!("report.html lacks `{text}`"));
    assert!(at("<h2>The answer</h2>") < at("<h2>The study</h2>"));
    assert!(at("<h2>The answer</h2>") < at("<table"));
    assert!(at("<table class=\"sortable\" id=\"answer-map\">") < at("<h2>Summary</h2>"));
    for text in [
        "stick-slip is more likely than not at 1 of 6 grid point(s)",
        "1 [0.4385, 1]",
        "random design: latin hypercube, 3 sample(s) per grid point, seed 11",
        "Study hash <code>",
        "static torque = 5.4 kN m",
        "WOB amplitude = 15 kN",
        "peak surface torque (kN m): median [95%]",
    ] {
        assert!(html.contains(text), "report.html lacks `{text}`");
    }
    // ROP, MSE and the drive's saturation have no value here: no column for them.
    for text in ["ROP", "MSE", "saturation", "stick_slip_probability_lo"] {
        assert!(!html.contains(&format!("<th title=\"sort\">{text}")), "report.html shows `{text}`");
    }
    // Every SVG figure is inlined: map, lines, overlay and the two time series.
    assert_eq!(html.matches("<svg").count(), 5);
    // Nothing to fetch: no external script, style, image or link.
    for attr in ["src=", "href=", "<link", "@import", "url("] {
        assert!(!html.contains(attr), "report.html refers to something outside itself: `{attr}`");
    }
    let without_svg_namespace =
        html.replace("http://www.w3.org/2000/svg", "").replace("http://www.w3.org/1999/xlink", "");
    assert!(!without_svg_namespace.contains("http://") && !without_svg_namespace.contains("https://"));
    // `report` rewrites it; --no-plot writes none.
    std::fs::remove_file(dir.join("report.html")).unwrap();
    assert_ok(&stickslip(&["report", dir.to_str().unwrap()]));
    assert!(dir.join("report.html").exists());
}

/// The report opens in a real browser (Debian's chromium, headless) with no console
/// error, and its screenshot is saved to target/e2e/report.png. Needs chromium: `.ci/run`
/// installs it and runs this test (`cargo test --release -- --ignored`).
#[test]
#[ignore = "needs chromium (apt-get install chromium); .ci/run runs it"]
fn the_report_renders_in_a_headless_browser_without_console_errors() {
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| std::process::Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()))
        .expect("chromium is installed (apt-get install chromium)");
    let dir = scratch("browser");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--quiet"]));
    let url = format!("file://{}", dir.join("report.html").display());
    let browser = |extra: &[&str]| {
        let mut args =
            vec!["--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr", "--v=1"];
        args.extend(extra);
        args.push(&url);
        std::process::Command::new(chromium).args(&args).output().unwrap()
    };
    let dom = browser(&["--dump-dom"]);
    let log = String::from_utf8_lossy(&dom.stderr);
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console messages: {console:?}");
    let page = String::from_utf8_lossy(&dom.stdout);
    assert!(page.contains("id=\"summary\"") && page.contains("<svg"), "the page did not render");
    let shot = root().join("target/e2e/report.png");
    let out = browser(&[
        "--hide-scrollbars",
        "--window-size=1280,2400",
        &format!("--screenshot={}", shot.display()),
    ]);
    assert!(out.status.success());
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// The text of each table of `html`: for each table its id and, per row, its cells'
/// text (the report's own markup, read back as the browser would print it).
fn report_tables(html: &str) -> Vec<(String, Vec<Vec<String>>)> {
    let unescape = |t: &str| {
        t.replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&#39;", "'")
            .replace("&quot;", "\"")
            .replace("&amp;", "&")
    };
    html.split("<table class=\"sortable\" id=\"")
        .skip(1)
        .map(|t| {
            let id = t.split('"').next().unwrap().to_string();
            let body = &t[..t.find("</table>").unwrap()];
            let rows = body
                .split("<tr>")
                .skip(2)
                .map(|row| {
                    row.split("<td")
                        .skip(1)
                        .map(|c| unescape(&c[c.find('>').unwrap() + 1..c.find("</td>").unwrap()]))
                        .collect()
                })
                .collect();
            (id, rows)
        })
        .collect()
}

/// Issue 26: the report printed to PDF (Chromium's print, read back by pdftotext) held
/// about 18 of 91 summary rows and a boundary table cut at the page's edge. Every row of
/// every table, and every column group, is on paper now; and the answer comes first.
#[test]
#[ignore = "needs chromium and pdftotext (apt-get install chromium poppler-utils); .ci/run runs it"]
fn the_printed_report_holds_every_row_and_every_column_group() {
    let dir = scratch("print");
    // 93 grid points at speeds that appear nowhere else on the page (30.5 to 150.5 rpm),
    // each as the report prints it, to four significant digits.
    let values: Vec<f64> = (0..31).map(|i| 30.5 + 4.0 * f64::from(i)).collect();
    let speeds: Vec<String> =
        values.iter().map(|v| if *v < 100.0 { format!("{v:.2}") } else { format!("{v:.1}") }).collect();
    let study = study_file(
        &dir,
        "print.json",
        &format!(
            r#"{{"name": "print", "simulation": {{"duration_s": 4, "dt_s": 0.001, "skip_s": 2, "elements": 8}},
               "grid": {{"table.speed_rpm": [{}], "wob.amplitude_n": [0, 7500, 15000]}},
               "random": {{"samples": 2, "seed": 3, "parameters": {{"bit.friction": {{"dist": "uniform", "min": 0.4, "max": 0.6}}}}}}}}"#,
            values.iter().map(f64::to_string).collect::<Vec<_>>().join(", ")
        ),
    );
    let boundary = study_file(
        &dir,
        "boundary.json",
        r#"{"name": "print-boundary", "simulation": {"duration_s": 6, "dt_s": 0.001, "skip_s": 2, "elements": 8},
            "grid": {"wob.amplitude_n": [0, 7500, 15000]},
            "boundary": {"axis": "table.speed_rpm", "from": 30, "to": 150, "scan": 5, "tolerance": 4}}"#,
    );
    for (study, name) in [(&study, "print"), (&boundary, "print-boundary")] {
        let out = dir.join(name);
        assert_ok(&stickslip(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
        let pdf = dir.join(format!("{name}.pdf"));
        let printed = std::process::Command::new("chromium")
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--no-first-run",
                "--no-pdf-header-footer",
                &format!("--print-to-pdf={}", pdf.display()),
                &format!("file://{}", out.join("report.html").display()),
            ])
            .output()
            .expect("chromium is installed (apt-get install chromium)");
        assert!(printed.status.success() && pdf.exists(), "{}", String::from_utf8_lossy(&printed.stderr));
        let text = std::process::Command::new("pdftotext")
            .args(["-layout", pdf.to_str().unwrap(), "-"])
            .output()
            .expect("pdftotext is installed (apt-get install poppler-utils)");
        let text = String::from_utf8_lossy(&text.stdout).into_owned();
        let html = std::fs::read_to_string(out.join("report.html")).unwrap();
        let answer = text.find("The answer").expect("the answer is printed");
        assert!(answer < text.find("The study").unwrap() && answer < text.find("Summary").unwrap());
        let tables = report_tables(&html);
        let groups = tables.iter().filter(|(id, _)| id.starts_with("summary")).count();
        assert!(groups >= 2, "the summary is in column groups: {groups}");
        // Every row, of every table: its last cell (the right edge) is on paper.
        for (id, rows) in &tables {
            for (r, row) in rows.iter().enumerate() {
                let last = row.last().unwrap();
                assert!(text.contains(last.as_str()), "{name}: table {id}, row {r}: `{last}` is not printed");
            }
        }
        if name == "print" {
            assert_eq!(tables.iter().find(|(id, _)| id == "summary").unwrap().1.len(), 93);
            // Each speed: three rows in each summary group, one row of the answer's map.
            for s in &speeds {
                let printed = text.matches(s.as_str()).count();
                assert!(printed > 3 * groups, "{s} printed {printed} times, for {groups} groups");
            }
        } else {
            let boundary = tables.iter().find(|(id, _)| id == "boundary").expect("a boundary table");
            assert_eq!(boundary.1.len(), 3);
            assert!(tables.iter().any(|(id, _)| id == "answer-boundary"));
        }
    }
}

/// Issue 13: a file of the user's in figures/ is never overwritten, even with the name
/// of a figure (one they put there, or one of ours they changed), and the report does
/// not publish it; the other figures are drawn.
#[test]
fn a_users_own_figure_is_never_overwritten_nor_published() {
    let dir = scratch("own-figures");
    let figures = dir.join("figures");
    std::fs::create_dir_all(&figures).unwrap();
    std::fs::write(figures.join("map.png"), b"my own map").unwrap();
    std::fs::write(figures.join("notes.svg"), b"<svg>my notes</svg>").unwrap();
    let out = stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap()]);
    assert_ok(&out);
    let stderr = status(&out).2;
    assert!(stderr.contains("map.png is not a figure stickslip drew"), "{stderr}");
    assert_eq!(std::fs::read(figures.join("map.png")).unwrap(), b"my own map");
    assert!(figures.join("lines.png").exists() && !figures.join("map.svg").exists());

    // One of ours, changed by the user, is theirs now.
    std::fs::write(figures.join("lines.svg"), b"<svg>my lines</svg>").unwrap();
    assert_ok(&stickslip(&["plot", dir.to_str().unwrap()]));
    assert_eq!(std::fs::read(figures.join("lines.svg")).unwrap(), b"<svg>my lines</svg>");
    assert_ok(&stickslip(&["report", dir.to_str().unwrap()]));
    let report = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        !report.contains("my notes") && !report.contains("my lines"),
        "the report publishes the user's files"
    );
    assert!(report.contains("(overlay.svg)</span></figcaption>"), "the report lacks our figures");
    // Issue 26, defect 7: captions in words, the file beside them.
    assert!(report.contains("<figcaption>The kept time series overlaid"), "the captions are file names");
}

/// Issue 28, defect 5: two drawings at once (a `plot` beside another, or beside a run's
/// own drawing) shared a temporary name and one failed ("No such file or directory").
/// A drawing takes the figures' lock and draws under names of its own: both finish,
/// and the next one finds every figure its own.
#[test]
fn two_drawings_at_once_both_finish() {
    let dir = scratch("two-plots");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--quiet"]));
    for _ in 0..3 {
        let spawn = || {
            command(&["plot", dir.to_str().unwrap()]).stderr(std::process::Stdio::piped()).spawn().unwrap()
        };
        let (a, b) = (spawn(), spawn());
        for child in [a, b] {
            let out = child.wait_with_output().unwrap();
            let (code, _, stderr) = status(&out);
            assert_eq!(code, 0, "{stderr}");
            assert!(!stderr.contains("not a figure stickslip drew"), "{stderr}");
        }
    }
    let out = stickslip(&["plot", dir.to_str().unwrap()]);
    assert_ok(&out);
    assert!(!status(&out).2.contains("not a figure"), "{}", status(&out).2);
}

/// Issue 28, defect 6: a user's report.html in the output directory was overwritten, as
/// were files of theirs that had the names of our temporary files. Neither is now.
#[test]
fn a_users_report_and_files_with_our_old_temporary_names_are_kept() {
    let dir = scratch("own-report");
    let figures = dir.join("figures");
    std::fs::create_dir_all(&figures).unwrap();
    let theirs = [
        (dir.join("report.html"), "<html>my report</html>"),
        (figures.join("map.tmp.png"), "my picture"),
        (figures.join(".stickslip-figures.part.tmp"), "my notes"),
        (dir.join("study.json.tmp"), "my draft"),
    ];
    for (path, text) in &theirs {
        std::fs::write(path, text).unwrap();
    }
    let out = stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap()]);
    assert_ok(&out);
    let stderr = status(&out).2;
    assert!(stderr.contains("report.html is not a report stickslip wrote"), "{stderr}");
    for (path, text) in &theirs {
        assert_eq!(std::fs::read_to_string(path).unwrap(), *text, "{} was overwritten", path.display());
    }
    assert!(figures.join("map.png").exists(), "the figures were not drawn");
    // Removed, the user's report gives way to ours, which a later report replaces.
    std::fs::remove_file(dir.join("report.html")).unwrap();
    assert_ok(&stickslip(&["report", dir.to_str().unwrap()]));
    assert_ok(&stickslip(&["report", dir.to_str().unwrap()]));
    assert!(std::fs::read_to_string(dir.join("report.html")).unwrap().contains("stickslip report"));
}

/// Issue 26, defect 5: `plot DIR --metric severity_p95` drew its map over map.png; it
/// adds map-severity_p95.png beside the study's own map now.
#[test]
fn a_metric_asked_for_adds_its_map_beside_the_studys() {
    let dir = scratch("plot-metric");
    let study = study_file(
        &dir,
        "s.json",
        r#"{"name": "s", "simulation": {"duration_s": 4, "skip_s": 2, "elements": 4},
            "grid": {"table.speed_rpm": [40, 120], "wob.amplitude_n": [0, 15000]}}"#,
    );
    let out = dir.join("out");
    assert_ok(&stickslip(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    let map = std::fs::read(out.join("figures/map.png")).unwrap();
    assert_ok(&stickslip(&["plot", out.to_str().unwrap(), "--metric", "severity_p95"]));
    assert!(std::fs::read(out.join("figures/map.png")).unwrap() == map, "the study's map is left as it was");
    assert!(out.join("figures/map-severity_p95.png").exists());
    assert!(out.join("figures/map-severity_p95.svg").exists());
}

/// Issue 26: `plot DIR --sample I` draws one sample's series (a kept one, or the sample
/// run again), which stays when `plot` redraws the study; `simulate --out FILE.png`
/// draws the figure of the sample it runs; a moving (PI) drive adds its panels.
#[test]
fn one_samples_series_is_drawn_on_request() {
    let dir = scratch("plot-sample");
    assert_ok(&stickslip(&["run", "studies/ci-smoke.json", "--out", dir.to_str().unwrap(), "--quiet"]));
    let figures = dir.join("figures");
    for sample in ["17", "5"] {
        let out = stickslip(&["plot", dir.to_str().unwrap(), "--sample", sample]);
        assert_ok(&out);
        assert!(status(&out).2.contains(&format!("sample-{sample}.png")), "{}", status(&out).2);
        let png = std::fs::read(figures.join(format!("sample-{sample}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
    // Sample 5 kept no series: its rerun is its run, the regime in the title its row's.
    let runs = read(&dir.join("runs.parquet"));
    let regime = strings(&runs, "regime")[5].clone().unwrap().replace('_', "-");
    let svg = std::fs::read_to_string(figures.join("sample-5.svg")).unwrap();
    assert!(svg.contains(&format!("sample 5 ({regime})")), "the figure's title lacks the regime `{regime}`");
    // `plot` redraws the study's own figures and leaves those drawn on request.
    assert_ok(&stickslip(&["plot", dir.to_str().unwrap()]));
    assert!(figures.join("sample-5.png").exists() && figures.join("timeseries-17.png").exists());
    assert_ok(&stickslip(&["report", dir.to_str().unwrap()]));
    let report = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(report.contains("The time series of sample 5, drawn on request"), "the report lacks sample 5");
    // A sample that is not there is refused with exit 2.
    let (code, _, stderr) = status(&stickslip(&["plot", dir.to_str().unwrap(), "--sample", "18"]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--sample: sample 18 is not a row of runs.parquet"), "{stderr}");

    // simulate --out FILE.png: the figure alone, no table; a PI drive draws its panels.
    let png = dir.join("pi.png");
    let svg = dir.join("pi.svg");
    for file in [&png, &svg] {
        let out = stickslip(&[
            "simulate",
            "--set",
            "top_drive.mode=pi",
            "--set",
            "simulation.duration_s=12",
            "--set",
            "simulation.skip_s=4",
            "--out",
            file.to_str().unwrap(),
        ]);
        assert_ok(&out);
        let metrics: serde_json::Value = serde_json::from_str(&status(&out).1).unwrap();
        assert_eq!(metrics["status"], "ok");
    }
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.contains("drive speed (rpm)") && svg.contains("drive torque (kN m)"), "no drive panels");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("stickslip-tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
