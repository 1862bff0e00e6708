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
        // The automatic step is capped at the close-packed cluster's bound: no scene at it is
        // warned of a cluster. The scene at the stability limit gives Eq 28's step, past that
        // bound, and is warned of both. The close-packed block starts at its adhesive
        // equilibrium overlap, R/4, which is said.
        let expected: &[&str] = match name.as_str() {
            "inserted-overlap" => &["start overlapping"],
            "rebound-at-stability-limit" => &["rebounds with e = ", "close-packed cluster"],
            "close-packed-fines" => &["start overlapping"],
            _ => &[],
        };
        assert_eq!(warnings.len(), expected.len(), "{name}: warnings {warnings:?}");
        for text in expected {
            assert!(warnings.iter().any(|w| w.contains(text)), "{name}: no warning with {text:?} in {warnings:?}");
        }
    }
}

/// 300 quartz particles (Table 1 material 3, radii uniform 2-7.5 um) settling at every default.
/// Quartz has no double-layer well to set the step: at Eq 28's (2.07e-7 s), just under the
/// damped contact's limit and four times the close-packed cluster bound, the bed ran away at
/// 0.09 s of simulated time ("runaway kinetic energy"). The automatic step is that bound now,
/// and the metadata says so.
#[test]
fn three_hundred_quartz_particles_settle_at_every_default() {
    let scene = r#"
seed = 1
[box]
size_um = [60.0, 60.0, 150.0]
[[particles]]
material = "quartz"
count = 300
radius = { distribution = "uniform", min_um = 2.0, max_um = 7.5 }
[time]
duration_s = 0.12
"#;
    let path = common::write_scene("quartz", scene, None);
    let out = path.with_file_name("run.mcap");
    let run = common::cemdem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--json"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(!stderr.contains("close-packed cluster"), "the automatic step is not past the bound: {stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(summary["end"], "finished", "{summary}");
    assert!(summary["contacts"].as_u64().unwrap() > 300, "a bed has formed: {summary}");
    let info = common::cemdem(&["info", out.to_str().unwrap(), "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let rule = info["metadata"]["dt_rule"].as_str().unwrap();
    assert!(rule.starts_with("the close-packed cluster bound"), "{rule}");
}
