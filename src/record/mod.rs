//! Observers of a run: the MCAP archive (the record of truth) and the live Rerun stream.
//! They see the simulation only through [`Observer`]: frames, with their statistics, and events.

pub mod mcap_writer;
pub mod point_cloud;
pub mod reader;
pub mod rerun_stream;
pub mod schema;

use crate::analysis::packing::{Level, profile};
use crate::analysis::report::default_range;
use crate::analysis::structure::analyse;
use crate::frame::{Frame, Particles};
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

/// What an observer is told once, before the first frame.
#[derive(Debug, Clone)]
pub struct RunHeader {
    pub scene_name: String,
    /// File name of the scene, and its text.
    pub scene_file: String,
    pub scene_source: String,
    /// Other files the scene needs to be re-run (a start CSV), by name.
    pub attachments: Vec<(String, Vec<u8>)>,
    /// Resolved parameters: every material, pair property, rule, dt, seed, version, commit.
    pub metadata: BTreeMap<String, String>,
    pub particles: Particles,
    pub material_names: Vec<String>,
    /// Box size [m].
    pub box_size: [f64; 3],
}

impl RunHeader {
    /// The header of a run of `scene` with `particles`: the scene attached, no other
    /// attachment, no metadata yet.
    pub fn new(scene: &crate::scene::Scene, particles: Particles) -> RunHeader {
        RunHeader {
            scene_name: scene.name.clone(),
            scene_file: scene.path.file_name().map_or("scene.toml".into(), |n| n.to_string_lossy().into_owned()),
            scene_source: scene.source.clone(),
            attachments: Vec::new(),
            metadata: BTreeMap::new(),
            particles,
            material_names: scene.materials.iter().map(|m| m.name.clone()).collect(),
            box_size: scene.box_size,
        }
    }
}

/// Statistics of one frame, computed once and shared by every observer.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameStats {
    pub kinetic_energy: f64,
    pub max_speed: f64,
    pub contacts: usize,
    pub mean_coordination: f64,
    pub levels: Vec<Level>,
}

/// What a frame's statistics are computed from besides the frame, fixed for a run.
#[derive(Debug, Clone)]
pub struct StatsBasis {
    pub particles: Particles,
    pub materials: usize,
    /// Box size [m].
    pub box_size: [f64; 3],
    /// Height levels of the packing profile.
    pub levels: usize,
}

impl FrameStats {
    /// The statistics of `frame`: energy, contacts and the packing profile over `basis.levels`
    /// levels from the floor to the top of the highest particle.
    pub fn of(frame: &Frame, basis: &StatsBasis) -> FrameStats {
        let particles = &basis.particles;
        let s = analyse(frame, particles);
        let (z0, z1) = default_range(frame, particles);
        let area = basis.box_size[0] * basis.box_size[1];
        FrameStats {
            kinetic_energy: frame.kinetic_energy(particles),
            max_speed: frame.max_speed(),
            contacts: s.contacts,
            mean_coordination: s.mean_coordination,
            levels: if z1 > z0 {
                profile(frame, particles, basis.materials, area, z0, z1, basis.levels)
            } else {
                Vec::new()
            },
        }
    }
}

/// A frame's statistics, computed when an observer first asks for them, on that observer's
/// thread, then shared with the others: the analysis of a frame (packing profile, contacts,
/// clusters) runs beside the stepping instead of in it.
#[derive(Debug, Clone)]
pub struct SharedStats {
    frame: Arc<Frame>,
    basis: Arc<StatsBasis>,
    value: Arc<OnceLock<FrameStats>>,
}

impl SharedStats {
    pub fn new(frame: Arc<Frame>, basis: Arc<StatsBasis>) -> SharedStats {
        SharedStats { frame, basis, value: Arc::new(OnceLock::new()) }
    }

    /// The statistics, computed on the first call (a concurrent first call waits for it).
    pub fn get(&self) -> &FrameStats {
        self.value.get_or_init(|| FrameStats::of(&self.frame, &self.basis))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    Started,
    Warning,
    Settled,
    Finished,
    Aborted,
}

impl EventKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            EventKind::Started => "started",
            EventKind::Warning => "warning",
            EventKind::Settled => "settled",
            EventKind::Finished => "finished",
            EventKind::Aborted => "aborted",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct RunEvent {
    pub step: u64,
    /// Simulated time [s].
    pub time: f64,
    pub kind: EventKind,
    pub message: String,
}

pub trait Observer: Send {
    fn frame(&mut self, frame: &Arc<Frame>, stats: &SharedStats) -> anyhow::Result<()>;
    fn event(&mut self, event: &RunEvent) -> anyhow::Result<()>;
    /// Flushes and closes; the observer is done afterwards.
    fn finish(&mut self) -> anyhow::Result<()>;
}
