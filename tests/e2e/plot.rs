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
        ("timeseries-0", (1100, 1100)),
        ("timeseries-17", (1100, 1100)),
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
    assert_eq!(names.len(), 10, "{names:?}");
    // The overlay names each sample by its parameters and draws the bit angle (Fig. 3).
    let overlay = std::fs::read_to_string(figures.join("overlay.svg")).unwrap();
    for text in
        ["2 time series overlaid, t = 8-18 s", "bit angle (rad)", "table speed = 40 rpm, WOB amplitude = 0 N"]
    {
        assert!(overlay.contains(text), "overlay.svg lacks `{text}`");
    }

    // `plot --metric` recolours the map; an unknown metric is invalid input.
    let out = stickslip(&["plot", dir.to_str().unwrap(), "--metric", "severity"]);
    assert_ok(&out);
    let svg = std::fs::read_to_string(figures.join("map.svg")).unwrap();
    assert!(svg.contains("severity mean"), "the map is not coloured by severity_mean");
    let (code, _, stderr) = status(&stickslip(&["plot", dir.to_str().unwrap(), "--metric", "nope"]));
    assert_eq!(code, 2);
    assert!(stderr.contains("--metric: `nope` is not a column of summary.parquet (allowed: "), "{stderr}");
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
