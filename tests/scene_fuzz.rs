//! The fuzz campaign of `bench/fuzz-scenes.py` at the size of a CI run: random scenes across
//! the schema at every default, and random pair collisions up to 1 m/s. No scene may abort,
//! panic or be refused, nor any collision. Issue 25's goal for the collisions, no gain of
//! kinetic energy beyond 1 %, is not met: a pair that crosses the double layer's wall within
//! one step gains up to a fraction of the barrier's energy (BENCHMARKS.md, "Reliability";
//! issue 25's pair, 1.046 times). The test holds the collisions to 1.15, above what the
//! campaign measured, so that the failures fixed (1.51 times, and 41 times for issue 25's
//! pair) stay fixed. The full campaign (1,000 of each per
//! seed) is the script's default.

mod common;

#[test]
fn random_scenes_run_at_defaults_and_collisions_stay_within_the_measured_energy_error() {
    let keep = common::temp_dir("scene-fuzz");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/bench/fuzz-scenes.py");
    let out = std::process::Command::new("python3")
        .args([script, "--scenes", "150", "--collisions", "150", "--seed", "6", "--keep"])
        .arg(&keep)
        .args(["--cemdem", env!("CARGO_BIN_EXE_cemdem")])
        .output()
        .expect("python3 runs (tests/setup.sh)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let counts = summary["counts"].as_object().unwrap();
    assert_eq!(counts["scene ok"], 150, "{stdout}");
    let gains = counts.get("collision energy gain").and_then(|n| n.as_u64()).unwrap_or(0);
    assert_eq!(counts["collision ok"].as_u64().unwrap() + gains, 150, "{stdout}");
    let ratio = summary["largest_energy_ratio"].as_f64().unwrap();
    assert!(ratio <= 1.15, "{stdout}");
}
