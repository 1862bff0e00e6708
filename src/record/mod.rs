//! Observers of a run: the MCAP archive (the record of truth) and the live Rerun stream.
//! They see the simulation only through [`Observer`]: frames, with their statistics, and events.

pub mod mcap_writer;
pub mod point_cloud;
pub mod reader;
pub mod rerun_stream;
pub mod rerun_view;
pub mod schema;

use crate::analysis::packing::Level;
use crate::frame::{Frame, Particles};
use std::collections::BTreeMap;
use std::sync::Arc;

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
    /// An archived frame, with its statistics.
    fn frame(&mut self, frame: &Arc<Frame>, stats: &FrameStats) -> anyhow::Result<()>;
    /// Wall time between the glimpses this observer wants (a live view); `None`, none.
    fn glimpse_interval(&self) -> Option<std::time::Duration> {
        None
    }
    /// The state between archived frames, at about [`Observer::glimpse_interval`], without
    /// statistics. Glimpses never change what the run computes.
    fn glimpse(&mut self, _frame: &Arc<Frame>) -> anyhow::Result<()> {
        Ok(())
    }
    fn event(&mut self, event: &RunEvent) -> anyhow::Result<()>;
    /// Flushes and closes; the observer is done afterwards.
    fn finish(&mut self) -> anyhow::Result<()>;
}
