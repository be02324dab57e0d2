//! The RGD law and the PI top drive through the binary: a grid that varies them by name,
//! its tables read back, its figures per facet; and bad names refused.

use super::util::*;

const STUDY: &str = r#"{
  "name": "drilling",
  "model": {
    "top_drive": { "mode": "pi" },
    "bit": { "stribeck_speed_rad_s": 3 },
    "wob": { "amplitude_n": 0 }
  },
  "simulation": { "duration_s": 12, "skip_s": 6, "elements": 10 },
  "grid": {
    "top_drive.tuning": ["stiff", "soft_torque"],
    "bit.law": ["stribeck", "rgd"],
    "table.speed_rpm": [60, 120]
  },
  "output": { "timeseries": { "samples": [3, 7], "every": 20 } }
}"#;

#[test]
fn a_grid_over_bit_laws_and_drive_tunings_writes_their_names_and_drills() {
    let dir = scratch("drilling");
    let study = study_file(&dir, "drilling.json", STUDY);
    let out = dir.join("out");
    run_ok(&study, &out, &[]);

    let runs = read(&out.join("runs.parquet"));
    assert_eq!(runs.height(), 8);
    // The names, in grid order (the first axis slowest).
    let tuning: Vec<String> = strings(&runs, "top_drive.tuning").into_iter().map(Option::unwrap).collect();
    let law: Vec<String> = strings(&runs, "bit.law").into_iter().map(Option::unwrap).collect();
    assert_eq!(
        tuning,
        ["stiff", "stiff", "stiff", "stiff", "soft_torque", "soft_torque", "soft_torque", "soft_torque"]
    );
    assert_eq!(law, ["stribeck", "stribeck", "rgd", "rgd", "stribeck", "stribeck", "rgd", "rgd"]);
    assert!(strings(&runs, "status").iter().all(|s| s.as_deref() == Some("ok")));
    // The RGD runs drill (about 9-20 m/h at 30 kN) and have an MSE; the Stribeck runs,
    // on a fixed rock face, do not.
    let rop = floats(&runs, "rop_m_per_h");
    let mse = floats(&runs, "mse_bit_pa");
    for (i, l) in law.iter().enumerate() {
        if l == "rgd" {
            assert!(
                (5.0..40.0).contains(&rop[i]) && (5e7..2e8).contains(&mse[i]),
                "{i}: {} {}",
                rop[i],
                mse[i]
            );
        } else {
            assert!(rop[i] == 0.0 && mse[i].is_nan(), "{i}: {} {}", rop[i], mse[i]);
        }
    }
    // The PI drive turns at its set-point on average.
    let speed = floats(&runs, "table.speed_rpm");
    for (mean, set) in floats(&runs, "mean_drive_speed_rpm").iter().zip(&speed) {
        assert!((mean - set).abs() < 0.05 * set, "{mean} vs {set}");
    }

    let summary = read(&out.join("summary.parquet"));
    assert_eq!(strings(&summary, "bit.law")[2].as_deref(), Some("rgd"));
    assert_eq!(floats(&summary, "bit.law_index"), [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0]);
    // A map and lines per bit law, with the tuning as their second axis.
    assert_ok(&stickslip(&["plot", out.to_str().unwrap()]));
    for stem in ["map-bit-law-stribeck", "map-bit-law-rgd", "lines-bit-law-stribeck", "lines-bit-law-rgd"] {
        assert!(out.join("figures").join(format!("{stem}.svg")).exists(), "{stem}");
    }
    assert!(!out.join("figures/map.svg").exists());
    let svg = std::fs::read_to_string(out.join("figures/lines-bit-law-rgd.svg")).unwrap();
    assert!(svg.contains("top drive tuning soft torque") && svg.contains("bit law RGD"), "legend and title");
    let ts = read(&out.join("timeseries/sample-3.parquet"));
    assert!(floats(&ts, "hole_depth_m").last().unwrap() > &0.01);
    assert!(floats(&ts, "cutting_force_n").iter().any(|w| *w > 0.0));
}

#[test]
fn a_name_the_field_does_not_take_is_refused_with_the_ones_it_does() {
    let dir = scratch("drilling-bad");
    let study = study_file(&dir, "bad.json", &STUDY.replace("\"rgd\"]", "\"rdg\"]"));
    let (code, _, stderr) = status(&stickslip(&["validate", study.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("grid.bit.law") && stderr.contains("`rdg` is not a value of `bit.law`"),
        "{stderr}"
    );
    assert!(stderr.contains("rgd"), "the allowed names: {stderr}");
    // A choice cannot be drawn at random.
    let random = STUDY.replace(
        "\"output\"",
        "\"random\": { \"samples\": 2, \"seed\": 1, \"parameters\": { \"top_drive.mode\": { \"dist\": \"uniform\", \"min\": 0, \"max\": 1 } } }, \"output\"",
    );
    let study = study_file(&dir, "random.json", &random);
    let (code, _, stderr) = status(&stickslip(&["validate", study.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("only a grid can vary it"), "{stderr}");
    // The Hertz contact's rock face does not advance.
    let feed = STUDY.replace(
        "\"wob\": { \"amplitude_n\": 0 }",
        "\"wob\": { \"amplitude_n\": 0 }, \"axial\": { \"top\": \"feed\" }",
    );
    let study = study_file(&dir, "feed.json", &feed);
    let (code, _, stderr) = status(&stickslip(&["validate", study.to_str().unwrap()]));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("axial.top") && stderr.contains("needs bit.law"), "{stderr}");
}
