//! Every scene of configs/hard/ runs clean or stops with a clear message.

mod common;

use std::process::Command;

#[test]
fn every_hard_scene_runs_clean_within_its_bounds() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/hard");
    let out = common::temp_dir("hard");
    let mut scenes: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 5);
    for scene in scenes {
        let name = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let rec = out.join(format!("{name}.mcap"));
        let run = Command::new(env!("CARGO_BIN_EXE_cemdem"))
            .args(["run", scene.to_str().unwrap(), "--out", rec.to_str().unwrap(), "--quiet", "--json"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "{name}: {stderr}");
        // A step that is stable but distorts the restitution is said at the start, on the terminal too.
        assert_eq!(stderr.contains("rebounds with e = "), name == "rebound-at-stability-limit", "{name}: {stderr}");
        let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(summary["end"], "finished", "{name}");
        let overlap = summary["max_overlap_over_rmin"].as_f64().unwrap();
        let bound = if name == "inserted-overlap" { 0.61 } else { 0.3 };
        assert!(overlap < bound, "{name}: largest overlap {overlap} R_min");
        let info = Command::new(env!("CARGO_BIN_EXE_cemdem"))
            .args(["info", rec.to_str().unwrap(), "--json"])
            .output()
            .unwrap();
        let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
        let warnings: Vec<&str> = info["events"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| e["kind"] == "warning")
            .map(|e| e["message"].as_str().unwrap())
            .collect();
        // Every scene at the step Eq 28 gives with the predicted damping velocity exceeds the
        // close-packed cluster's bound (the paper's scenes too): said at the start. The
        // close-packed block, which would flip there, takes the half step and holds; it starts
        // at its adhesive equilibrium overlap, R/4, which is said too.
        let cluster = "close-packed cluster";
        let expected: &[&str] = match name.as_str() {
            "inserted-overlap" => &["start overlapping"],
            "rebound-at-stability-limit" => &["rebounds with e = ", cluster],
            "close-packed-fines" => &["start overlapping"],
            _ => &[cluster],
        };
        assert_eq!(warnings.len(), expected.len(), "{name}: warnings {warnings:?}");
        for text in expected {
            assert!(warnings.iter().any(|w| w.contains(text)), "{name}: no warning with {text:?} in {warnings:?}");
        }
    }
}
