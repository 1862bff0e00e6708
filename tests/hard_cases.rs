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

const FUZZ_FLUID: &str = "[fluid]\ntemperature_k = 293.15\npermittivity = 60.35\nrefractive_index = 1.34\n\
     uv_frequency_hz = 3.0e15\nviscosity_pa_s = 1.0e-3\ndensity_kg_per_m3 = 1000.0\n";

/// `scene` (with `seed`, the fluid at `ionic` mol/m^3) and `csv` in a folder of their own,
/// run at its defaults for `steps` steps (all if none): the run's JSON summary and the
/// folder, whose `run.mcap` is the recording.
fn run_fuzz_case(
    tag: &str,
    (seed, ionic): (u64, f64),
    scene: &str,
    csv: Option<&str>,
    steps: Option<u64>,
) -> (serde_json::Value, common::TempPath) {
    let dir = common::temp_dir(tag);
    let body = format!("name = \"{tag}\"\nseed = {seed}\n{FUZZ_FLUID}ionic_strength_mol_per_m3 = {ionic}\n{scene}");
    std::fs::write(dir.join("scene.toml"), body).unwrap();
    if let Some(csv) = csv {
        std::fs::write(dir.join("start.csv"), csv).unwrap();
    }
    let (path, out) = (dir.join("scene.toml"), dir.join("run.mcap"));
    let steps = steps.map(|s| s.to_string());
    let mut args = vec!["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--json"];
    if let Some(s) = &steps {
        args.extend(["--steps", s]);
    }
    let run = common::cemdem(&args);
    assert!(run.status.success(), "{tag}: {}", String::from_utf8_lossy(&run.stderr));
    (serde_json::from_slice(&run.stdout).unwrap(), dir)
}

/// The fuzz campaign's collision 527 (seed 1): two clinker-like spheres with the double layer
/// alone, repulsive all the way to contact, meet at 4.0e-3 m/s without drag. The steep wall
/// the double layer makes at contact (k = 28 N/m against the contact's 0.08) was crossed in
/// about two radians of its oscillation per step, and the pair rebounded with 1.51 times the
/// kinetic energy it came with. The automatic step now resolves the wall, and says so.
#[test]
fn a_collision_on_the_double_layer_wall_creates_no_energy() {
    let scene = r#"[[material]]
name = "m0"
density_kg_per_m3 = 3267.0
surface_potential_v = 0.049
permittivity = 3.8
refractive_index = 1.68
[[material]]
name = "m1"
density_kg_per_m3 = 3267.0
surface_potential_v = 0.04921041893467139
permittivity = 5.226318238182126
refractive_index = 1.598044492324763
[box]
size_um = [71.1, 71.1, 71.1]
[start]
csv = "start.csv"
[forces]
gravity = false
drag = false
van_der_waals = false
double_layer = true
[contact]
sliding_friction = 0.3
rolling_friction = 0.1
[time]
duration_s = 3.190513e-04
[output]
frame_interval_s = 3.190513e-04
"#;
    let (r1, r2, v) = (6.560841e-06, 8.726191e-06, 2.006345e-03);
    let csv = format!(
        "x_m,y_m,z_m,radius_m,material,vx_m_per_s,vy_m_per_s,vz_m_per_s\n\
         2.778055e-05,3.557406e-05,3.557406e-05,{r1:e},1,{v:e},0,0\n4.336758e-05,3.557406e-05,3.557406e-05,{r2:e},2,{:e},0,0\n",
        -v
    );
    let (summary, dir) = run_fuzz_case("double-layer-wall", (1, 212.70625675697596), scene, Some(&csv), None);
    assert_eq!(summary["end"], "finished", "{summary}");
    let mass = |r: f64| 3267.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let (m1, m2) = (mass(r1), mass(r2));
    let before = 0.5 * (m1 + m2) * v * v;
    let centre_of_mass = 0.5 * (m1 + m2) * ((m1 - m2) / (m1 + m2) * v).powi(2);
    let ratio = (summary["kinetic_energy_j"].as_f64().unwrap() - centre_of_mass) / (before - centre_of_mass);
    assert!(ratio < 1.01, "the pair leaves with {ratio} times its kinetic energy");
    assert!(ratio > 0.5, "the double layer alone is conservative and the pair parts: {ratio}");
    let recording = dir.join("run.mcap");
    let info = common::cemdem(&["info", recording.to_str().unwrap(), "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let rule = info["metadata"]["dt_rule"].as_str().unwrap();
    assert!(rule.contains("on the double-layer wall"), "{rule}");
}

/// The fuzz campaign's scene 504 (seed 1): 19 spheres of a clinker-like material settling
/// under van der Waals without the double layer. The stiffness came from the full law, which
/// the double layer weakens, so the applied attraction held contacts at 0.44 R_min, and an
/// impact pressed one to the watchdog's 0.5 at step 7,674. The applied attraction sets the
/// stiffness now (Eq 26's R_min / 4).
#[test]
fn a_van_der_waals_bed_without_the_double_layer_rests_at_a_quarter_radius() {
    let scene = r#"[[material]]
name = "m0"
density_kg_per_m3 = 3267.0
surface_potential_v = 0.07666571779067725
permittivity = 4.506419780312841
refractive_index = 1.416239059226373
[box]
size_um = [70.5, 70.5, 141.1]
[[particles]]
material = "m0"
count = 19
radius = { distribution = "lognormal", median_um = 5.500, sigma = 0.678, min_um = 4.716, max_um = 6.414 }
[forces]
drag = false
double_layer = false
[time]
duration_s = 1.0
"#;
    let (summary, _) = run_fuzz_case("van-der-waals-only", (813510, 26.010302164006355), scene, None, Some(20_000));
    assert_eq!(summary["end"], "finished", "{summary}");
    let overlap = summary["max_overlap_over_rmin"].as_f64().unwrap();
    assert!(overlap < 0.3, "largest overlap {overlap} R_min");
}

/// Issue 25's collision, `configs/hard/repulsive-at-contact.toml`: two clinker-like spheres
/// whose surface potential (0.2 V) makes the adhesion repulsive at contact, meeting without
/// drag from 0.3 um apart, at 5e-2 m/s each as in the issue and at the speeds that just pass
/// the barrier's top (2.25-2.75e-2 m/s each), entering at four phases of a step each. At Eq
/// 28's step the issue's pair left with 3.5 times its kinetic energy; with the wall (k = 300
/// N/m) at one radian per step, 1.046 times it, up to 1.19 over speeds and phases
/// (`bench/wall-crossing.py`). The step now takes the wall at a third of a radian, since the
/// start's speeds can cross it within a step, and the largest gain is 1.001.
#[test]
fn a_pair_repulsive_at_contact_rebounds_with_no_more_energy_than_it_came_with() {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/hard/repulsive-at-contact.toml");
    let scene = std::fs::read_to_string(config).unwrap();
    let r: f64 = 2e-6;
    for v in [2.25e-2, 2.5e-2, 2.75e-2, 5e-2] {
        for offset in [0.0, 3e-11, 6e-11, 9e-11] {
            let dir = common::temp_dir("repulsive-at-contact");
            std::fs::write(dir.join("scene.toml"), &scene).unwrap();
            let csv = format!(
                "x_m,y_m,z_m,radius_m,material,vx_m_per_s,vy_m_per_s,vz_m_per_s\n\
                 {:.10e},2e-5,2e-5,{r:e},1,{v:e},0,0\n2.115e-5,2e-5,2e-5,{r:e},1,{:e},0,0\n",
                1.685e-5 + offset,
                -v
            );
            std::fs::write(dir.join("repulsive-at-contact.csv"), csv).unwrap();
            let (path, out) = (dir.join("scene.toml"), dir.join("run.mcap"));
            let run =
                common::cemdem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--json"]);
            assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
            let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
            assert_eq!(summary["end"], "finished", "{summary}");
            let before = 2.0 * 0.5 * 3267.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * v * v;
            let ratio = summary["kinetic_energy_j"].as_f64().unwrap() / before;
            assert!(ratio < 1.01 && ratio > 0.8, "at {v} m/s each, {offset} m further: {ratio} times the energy");
            if v == 5e-2 && offset == 0.0 {
                let info = common::cemdem(&["info", out.to_str().unwrap(), "--json"]);
                let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
                let rule = info["metadata"]["dt_rule"].as_str().unwrap();
                assert!(rule.contains("on the double-layer wall") && rule.contains("0.33 radians per step"), "{rule}");
            }
        }
    }
}
