//! The committed reproduction of the paper (recordings/paper/, README "Reproducing the paper"):
//! replaying the committed final states must give the committed packing and structure, and the
//! README must quote them, so that neither can drift from the code silently.

use std::path::Path;
use std::process::Command;

fn replay(recordings: &[&Path], z_min_um: f64, z_max_um: f64, levels: usize) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_cemdem"))
        .arg("replay")
        .args(recordings)
        .args(["--zmin", &z_min_um.to_string(), "--zmax", &z_max_um.to_string(), "--levels", &levels.to_string()])
        .arg("--json")
        .output()
        .expect("cemdem runs");
    assert!(out.status.success(), "replay failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("replay prints JSON")
}

fn levels(run: &serde_json::Value) -> Vec<f64> {
    run["levels"].as_array().unwrap().iter().map(|l| l["packing_density"].as_f64().unwrap()).collect()
}

/// The committed pairs: the frictionless one in recordings/paper/ (paper.mcap and
/// paper-no-adhesion.mcap) and each of its folders NAME written by `bench/paper-pair.sh NAME`
/// (paper-NAME.mcap and paper-NAME-no-adhesion.mcap), each beside its packing.json.
fn committed_pairs() -> Vec<(std::path::PathBuf, [String; 2])> {
    let top = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings/paper");
    let pair = |stem: &str| [format!("{stem}.mcap"), format!("{stem}-no-adhesion.mcap")];
    let mut pairs = vec![(top.clone(), pair("paper"))];
    let mut folders: Vec<_> = std::fs::read_dir(&top)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.join("packing.json").is_file())
        .collect();
    folders.sort();
    for folder in folders {
        let name = folder.file_name().unwrap().to_str().unwrap().to_owned();
        pairs.push((folder, pair(&format!("paper-{name}"))));
    }
    pairs
}

#[test]
fn committed_paper_recordings_replay_to_the_committed_numbers() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    for (dir, files) in committed_pairs() {
        check_pair(&dir, &files, &readme);
    }
}

fn check_pair(dir: &Path, files: &[String; 2], readme: &str) {
    let committed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("packing.json")).unwrap()).unwrap();
    let runs = committed.as_array().expect("packing.json holds both runs");
    assert_eq!(runs.len(), 2, "{}", dir.display());
    let first = &runs[0]["levels"];
    let n = first.as_array().unwrap().len();
    let z0 = first[0]["z_min_m"].as_f64().unwrap() * 1e6;
    let z1 = first[n - 1]["z_max_m"].as_f64().unwrap() * 1e6;
    let paths: Vec<_> = files.iter().map(|f| dir.join(f)).collect();
    let fresh = replay(&[&paths[0], &paths[1]], z0, z1, n);
    for (old, new) in runs.iter().zip(fresh.as_array().unwrap()) {
        assert!((old["sim_time_s"].as_f64().unwrap() - 4.0).abs() < 1e-6, "the paper's 4 s were run");
        for (a, b) in levels(old).iter().zip(levels(new)) {
            assert!((a - b).abs() <= 1e-12, "{}: packing {a} committed, {b} replayed", dir.display());
        }
        for key in ["particles", "clusters", "step"] {
            assert_eq!(old[key], new[key], "{}: {key}", dir.display());
        }
        let (za, zb) = (old["mean_coordination"].as_f64().unwrap(), new["mean_coordination"].as_f64().unwrap());
        assert!((za - zb).abs() <= 1e-12, "{}: coordination {za} committed, {zb} replayed", dir.display());
    }
    // The README quotes the ratio over the lowest three levels and each run's profile.
    let (with, without) = (levels(&runs[0]), levels(&runs[1]));
    let ratio = with[..3].iter().sum::<f64>() / without[..3].iter().sum::<f64>();
    let quoted = format!("{ratio:.3}");
    assert!(readme.contains(&quoted), "README does not quote {}'s lowest-three ratio {quoted}", dir.display());
    for phi in with.iter().chain(&without) {
        let quoted = format!("{phi:.3}");
        assert!(readme.contains(&quoted), "README does not quote {}'s level packing {quoted}", dir.display());
    }
}
