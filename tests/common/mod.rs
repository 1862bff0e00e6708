//! Scenes for tests, written to a fresh temporary folder.
#![allow(dead_code)]

use cemdem::engine::Simulation;
use cemdem::frame::Frame;
use cemdem::model::Model;
use cemdem::record::{FrameStats, Observer, RunEvent};
use cemdem::scene::Scene;
use cemdem::scene::insertion::insert;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A path in a fresh folder under the system temp dir, the folder removed with everything in it
/// when the path is dropped, unless the test is failing: then it stays, named on stderr, for a
/// look at what the run wrote.
pub struct TempPath {
    path: PathBuf,
    folder: PathBuf,
}

impl std::ops::Deref for TempPath {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for TempPath {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<std::ffi::OsStr> for TempPath {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.path.as_os_str()
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept {}", self.folder.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.folder);
        }
    }
}

/// A fresh folder under the system temp dir.
pub fn temp_dir(tag: &str) -> TempPath {
    let folder = std::env::temp_dir().join(format!(
        "cemdem-test-{}-{}-{}",
        std::process::id(),
        tag,
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&folder).unwrap();
    TempPath { path: folder.clone(), folder }
}

pub const FLUID_AND_MATERIALS: &str = r#"
[fluid]
temperature_k = 293.15
ionic_strength_mol_per_m3 = 684.0
permittivity = 60.35
refractive_index = 1.34
uv_frequency_hz = 3.0e15
viscosity_pa_s = 1.0e-3

[[material]]
name = "clinker"
density_kg_per_m3 = 3267.0
surface_potential_v = 0.049
permittivity = 3.80
refractive_index = 1.68

[[material]]
name = "limestone"
density_kg_per_m3 = 2784.0
surface_potential_v = 0.015
permittivity = 3.30
refractive_index = 1.60

[[material]]
name = "quartz"
density_kg_per_m3 = 2600.0
surface_potential_v = 0.016
permittivity = 1.55
refractive_index = 2.00
"#;

/// 55 particles of two materials in a 30 x 30 x 40 um box: a scene of a few seconds.
pub const SMALL_MIX: &str = r#"
seed = 11
[box]
size_um = [30.0, 30.0, 40.0]
[[particles]]
material = "clinker"
count = 50
radius = { distribution = "uniform", min_um = 2.0, max_um = 3.5 }
[[particles]]
material = "quartz"
count = 5
radius = { distribution = "uniform", min_um = 3.0, max_um = 4.0 }
[time]
duration_s = 0.05
[output]
frame_interval_s = 0.0005
"#;

/// An observer that keeps the archived frames a run hands it; with glimpses, it also asks for
/// a glimpse as often as there can be one (every run of steps) and counts them.
pub struct Capture {
    pub frames: Arc<Mutex<Vec<Arc<Frame>>>>,
    pub glimpses: Option<Arc<AtomicU64>>,
}

impl Capture {
    pub fn frames(frames: Arc<Mutex<Vec<Arc<Frame>>>>) -> Capture {
        Capture { frames, glimpses: None }
    }
}

impl Observer for Capture {
    fn frame(&mut self, frame: &Arc<Frame>, _: &FrameStats) -> anyhow::Result<()> {
        self.frames.lock().unwrap().push(frame.clone());
        Ok(())
    }
    fn glimpse_interval(&self) -> Option<Duration> {
        self.glimpses.as_ref().map(|_| Duration::ZERO)
    }
    fn glimpse(&mut self, _: &Arc<Frame>) -> anyhow::Result<()> {
        if let Some(g) = &self.glimpses {
            g.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    }
    fn event(&mut self, _: &RunEvent) -> anyhow::Result<()> {
        Ok(())
    }
    fn finish(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// Writes `scene.toml` (Table 1 materials plus `body`) and, if given, `start.csv`, into a
/// folder of their own that lives as long as the returned path.
pub fn write_scene(tag: &str, body: &str, csv: Option<&str>) -> TempPath {
    let dir = temp_dir(tag);
    if let Some(csv) = csv {
        std::fs::write(dir.join("start.csv"), csv).unwrap();
    }
    let mut scene = dir;
    scene.path.push("scene.toml");
    std::fs::write(&scene, format!("name = \"{tag}\"\n{body}\n{FLUID_AND_MATERIALS}")).unwrap();
    scene
}

/// CSV rows `x_m,y_m,z_m,radius_m,material` from (position [m], radius [m], 1-based material).
pub fn csv(rows: &[([f64; 3], f64, usize)]) -> String {
    let mut s = String::from("x_m,y_m,z_m,radius_m,material\n");
    for (p, r, m) in rows {
        s += &format!("{:e},{:e},{:e},{:e},{}\n", p[0], p[1], p[2], r, m);
    }
    s
}

pub fn load(path: &Path) -> (Scene, Model) {
    let scene = Scene::load(path).unwrap_or_else(|e| panic!("{e}"));
    let model = Model::new(&scene).unwrap_or_else(|e| panic!("{e}"));
    (scene, model)
}

pub fn simulation(path: &Path) -> (Scene, Simulation) {
    let (scene, model) = load(path);
    let particles = insert(&scene).unwrap();
    let sim = Simulation::new(&scene, model, &particles).unwrap();
    (scene, sim)
}

pub fn run_steps(sim: &mut Simulation, n: u64) {
    for _ in 0..n {
        sim.advance();
    }
}

/// The `cemdem` binary run with `args`.
pub fn cemdem(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_cemdem")).args(args).output().expect("cemdem runs")
}

/// `out`'s standard output, after asserting that the run succeeded.
pub fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "cemdem failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}
