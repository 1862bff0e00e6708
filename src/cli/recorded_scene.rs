//! A recording's scene, re-created from its attachments: what `run --resume` continues and
//! what `replay` rebuilds the scene's model from.

use anyhow::{Context, Result};
use cemdem::record::reader::Recording;
use cemdem::scene::Scene;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A directory removed when dropped.
pub struct TemporaryDir(PathBuf);

impl Drop for TemporaryDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The scene of `recording` (read from `path`), as it ran: its file and start files written
/// beside each other into a directory of their own, so that relative paths resolve, which
/// lives as long as the returned guard.
pub fn recorded_scene(recording: &Recording, path: &Path) -> Result<(Scene, TemporaryDir)> {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let (name, _) = recording.scene().with_context(|| format!("{}: holds no scene attachment", path.display()))?;
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let dir = TemporaryDir(std::env::temp_dir().join(format!("cemdem-scene-{}-{n}", std::process::id())));
    std::fs::create_dir_all(&dir.0)?;
    for (file, _, data) in &recording.attachments {
        let target = dir.0.join(file);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent)?;
        }
        std::fs::write(target, data)?;
    }
    let mut scene = Scene::load(&dir.0.join(name))?;
    // The recording ran at the step it took, whatever rule chose it: the rules may have
    // changed since (the cluster bound's cap, the double layer's wall), and a step they would
    // refuse now is the recorded run's, said as a warning.
    if scene.spec.time.dt_s.is_none()
        && let Some(dt) = recording.metadata.get("dt_s").and_then(|v| v.parse::<f64>().ok())
    {
        scene.spec.time.dt_s = Some(dt);
    }
    scene.spec.time.allow_unstable_dt = true;
    Ok((scene, dir))
}
