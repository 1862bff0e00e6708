//! The fuzz campaign of `bench/fuzz-scenes.py` at the size of a CI run: random scenes across
//! the schema at every default, and random pair collisions up to 1 m/s with surface
//! potentials up to 0.3 V. No scene may abort, panic or be refused, nor any collision, and no
//! collision may end with more than 1.01 times the kinetic energy it began with (issue 25's
//! goal; before the double layer's wall entered the step, two campaign collisions left with
//! 1.51 and 1.14 times it, and issue 25's pair with 41 times it at 0.3 V). The full campaign
//! (1,000 of each per seed) is the script's default.

mod common;

#[test]
fn random_scenes_run_at_defaults_and_no_collision_gains_more_than_one_percent_of_its_energy() {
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
    assert_eq!(counts["collision ok"], 150, "{stdout}");
    let ratio = summary["largest_energy_ratio"].as_f64().unwrap();
    assert!(ratio <= 1.01, "{stdout}");
}
