//! The scene and start-file loaders never panic: seeded random damage to real scenes and CSV
//! files, each load either accepted (and then a model built from it) or refused with an error.

mod common;

use cemdem::model::Model;
use cemdem::scene::Scene;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Values of every kind a key might be given by mistake.
const VALUES: [&str; 16] = [
    "-1.0",
    "0",
    "0.0",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e-300",
    "\"text\"",
    "[]",
    "[1.0, 2.0]",
    "{}",
    "true",
    "9999999999",
    "[-1.0, -2.0, -3.0]",
    "{ distribution = \"table\", radius_um = [], cumulative_fraction = [] }",
];

/// One random change of a scene's text: a value replaced, a line dropped, or bytes garbled.
fn damage(text: &str, rng: &mut Pcg64) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let k = rng.random_range(0..lines.len());
    match rng.random_range(0..3) {
        0 => {
            if let Some((key, _)) = lines[k].split_once('=') {
                lines[k] = format!("{key}= {}", VALUES[rng.random_range(0..VALUES.len())]);
            }
        }
        1 => {
            lines.remove(k);
        }
        _ => {
            let mut bytes = lines[k].clone().into_bytes();
            if !bytes.is_empty() {
                let at = rng.random_range(0..bytes.len());
                bytes[at] = b"=[]{}\",.-0e#x"[rng.random_range(0..13)];
            }
            lines[k] = String::from_utf8_lossy(&bytes).into_owned();
        }
    }
    lines.join("\n")
}

/// Loads `text` as a scene beside `dir`'s files and, if accepted, builds its model: the
/// outcome, or the panic's message.
fn load(dir: &std::path::Path, text: &str) -> Result<bool, String> {
    let path = dir.join("scene.toml");
    catch_unwind(AssertUnwindSafe(|| match Scene::parse(&path, text) {
        Ok(scene) => Model::new(&scene).is_ok(),
        Err(_) => false,
    }))
    .map_err(|e| {
        e.downcast_ref::<String>().cloned().or(e.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default()
    })
}

#[test]
fn damaged_scenes_and_start_files_are_refused_or_accepted_never_a_panic() {
    let mut rng = Pcg64::seed_from_u64(25);
    let dir = common::temp_dir("loader-fuzz");
    let scenes = ["quick.toml", "paper.toml", "hard/high-speed-impact.toml"]
        .map(|f| std::fs::read_to_string(format!("{}/configs/{f}", env!("CARGO_MANIFEST_DIR"))).unwrap());
    std::fs::copy(
        format!("{}/configs/hard/high-speed-impact.csv", env!("CARGO_MANIFEST_DIR")),
        dir.join("high-speed-impact.csv"),
    )
    .unwrap();
    let (mut accepted, mut refused) = (0, 0);
    for round in 0..600 {
        let mut text = scenes[round % scenes.len()].clone();
        for _ in 0..rng.random_range(1..4) {
            text = damage(&text, &mut rng);
        }
        match load(&dir, &text) {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(panic) => panic!("round {round}: the loader panicked ({panic}) on:\n{text}"),
        }
    }
    // Start files: random rows of numbers, words and blanks under each header.
    let header = ["x_m,y_m,z_m,radius_m,material", "x_m,y_m,z_m,radius_m,material,vx_m_per_s,vy_m_per_s,vz_m_per_s"];
    let tokens = ["1e-5", "2e-6", "0", "-1e-6", "nan", "inf", "1", "clinker", "", "1e400", "0x10", "3e-5", "2.5e-6"];
    let scene = scenes[2].clone();
    for round in 0..600 {
        let mut csv = String::from(header[round % 2]);
        for _ in 0..rng.random_range(0..6) {
            let cols = rng.random_range(1..10);
            let row: Vec<&str> = (0..cols).map(|_| tokens[rng.random_range(0..tokens.len())]).collect();
            csv += &format!("\n{}", row.join(","));
        }
        std::fs::write(dir.join("high-speed-impact.csv"), &csv).unwrap();
        match load(&dir, &scene) {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(panic) => panic!("start file round {round}: the loader panicked ({panic}) on:\n{csv}"),
        }
    }
    eprintln!("{accepted} damaged inputs accepted, {refused} refused, no panic");
    assert!(refused > 300 && accepted > 10, "{accepted} accepted, {refused} refused");
}
