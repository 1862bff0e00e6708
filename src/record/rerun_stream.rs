//! The live Rerun stream: particles as one `Points3D` entity (radii, one class per
//! material), contacts as one `LineStrips3D` coloured by adhesion force, the box, and time
//! series as `Scalars`, on the timelines `step` and `sim_time`.
//!
//! Logging runs on its own thread behind a queue of two frames; a frame that finds the queue
//! full is dropped, so a slow or absent viewer never stalls the simulation.

use super::{FrameStats, Observer, RunEvent, RunHeader};
use crate::frame::{Frame, Particles};
use anyhow::{Context, Result};
use crossbeam_channel::{Sender, TrySendError, bounded};
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Where the stream goes.
#[derive(Debug, Clone)]
pub enum Sink {
    /// Spawn a local viewer (`rerun` on PATH).
    Spawn,
    /// Stream to a running viewer at this URL.
    Connect(String),
    /// Host a gRPC server on `bind:port` that viewers join.
    Serve { bind: String, port: u16 },
    /// Save an `.rrd` file.
    Rrd(std::path::PathBuf),
}

pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Material colours, by class id.
const PALETTE: [[u8; 3]; 6] =
    [[128, 128, 128], [230, 200, 120], [120, 170, 230], [200, 90, 90], [120, 200, 120], [180, 120, 200]];

pub fn open(sink: &Sink) -> Result<RecordingStream> {
    let builder = RecordingStreamBuilder::new("cemdem");
    let rec = match sink {
        Sink::Spawn => builder.spawn().context("--spawn: cannot start a Rerun viewer (is `rerun` on PATH?)")?,
        Sink::Connect(url) => builder.connect_grpc_opts(url.clone()).with_context(|| format!("--connect {url}"))?,
        Sink::Serve { bind, port } => builder
            .serve_grpc_opts(
                bind,
                *port,
                rerun::ServerOptions { memory_limit: rerun::MemoryLimit::from_bytes(512 << 20), ..Default::default() },
            )
            .with_context(|| format!("--serve: cannot serve on {bind}:{port}"))?,
        Sink::Rrd(path) => builder.save(path).with_context(|| format!("--rrd {}", path.display()))?,
    };
    rec.set_log_time_enabled(false);
    Ok(rec)
}

enum Msg {
    Frame(Arc<Frame>, FrameStats),
    Event(RunEvent),
}

pub struct RerunStream {
    tx: Option<Sender<Msg>>,
    handle: Option<JoinHandle<Result<()>>>,
    pub dropped: u64,
}

impl RerunStream {
    pub fn start(rec: RecordingStream, header: &RunHeader) -> Result<RerunStream> {
        log_static(&rec, &header.particles, &header.material_names, header.box_size)?;
        let particles = header.particles.clone();
        let (tx, rx) = bounded::<Msg>(2);
        let handle = std::thread::Builder::new().name("rerun-stream".into()).spawn(move || {
            for msg in rx {
                match msg {
                    Msg::Frame(f, s) => log_frame(&rec, &f, &s, &particles)?,
                    Msg::Event(e) => {
                        rec.set_time_sequence("step", e.step as i64);
                        rec.set_duration_secs("sim_time", e.time);
                        rec.log("events", &rerun::TextLog::new(format!("{}: {}", e.kind.as_str(), e.message)))?;
                    }
                }
            }
            let _ = rec.flush_with_timeout(Duration::from_secs(2));
            Ok(())
        })?;
        Ok(RerunStream { tx: Some(tx), handle: Some(handle), dropped: 0 })
    }

    fn offer(&mut self, msg: Msg) {
        if let Some(tx) = &self.tx {
            match tx.try_send(msg) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => self.dropped += 1,
                Err(TrySendError::Disconnected(_)) => self.tx = None,
            }
        }
    }
}

impl Observer for RerunStream {
    fn frame(&mut self, frame: &Arc<Frame>, stats: &FrameStats) -> Result<()> {
        self.offer(Msg::Frame(frame.clone(), stats.clone()));
        Ok(())
    }

    fn event(&mut self, event: &RunEvent) -> Result<()> {
        self.offer(Msg::Event(event.clone()));
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.tx.take();
        match self.handle.take() {
            Some(h) => h.join().map_err(|_| anyhow::anyhow!("the Rerun thread panicked"))?,
            None => Ok(()),
        }
    }
}

impl Drop for RerunStream {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

/// Logs what does not change: material classes, the box, particle radii and classes.
pub fn log_static(
    rec: &RecordingStream,
    particles: &Particles,
    material_names: &[String],
    box_size: [f64; 3],
) -> Result<()> {
    let classes: Vec<(u16, String, rerun::Rgba32)> = material_names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let [r, g, b] = PALETTE[i % PALETTE.len()];
            (i as u16, n.clone(), rerun::Rgba32::from_rgb(r, g, b))
        })
        .collect();
    rec.log_static("/", &rerun::AnnotationContext::new(classes.iter().map(|(i, n, c)| (*i, n.as_str(), *c))))?;
    let s = box_size.map(|x| x as f32);
    rec.log_static("box", &rerun::Boxes3D::from_mins_and_sizes([[0.0, 0.0, 0.0]], [s]))?;
    rec.log_static(
        "particles",
        &rerun::Points3D::update_fields()
            .with_radii(particles.radius.iter().map(|&r| r as f32))
            .with_class_ids(particles.material.iter().copied()),
    )?;
    Ok(())
}

/// Blue (weak) to red (strong) by adhesion relative to the frame's strongest.
fn colour(adhesion: f64, max: f64) -> rerun::Color {
    let t = if max > 0.0 { (adhesion.abs() / max).clamp(0.0, 1.0) } else { 0.0 };
    rerun::Color::from_rgb((40.0 + 215.0 * t) as u8, 80, (255.0 - 215.0 * t) as u8)
}

/// Logs one frame on the `step` and `sim_time` timelines.
pub fn log_frame(rec: &RecordingStream, frame: &Frame, stats: &FrameStats, particles: &Particles) -> Result<()> {
    rec.set_time_sequence("step", frame.step as i64);
    rec.set_duration_secs("sim_time", frame.time);
    let positions: Vec<[f32; 3]> = frame.position.iter().map(|p| p.map(|x| x as f32)).collect();
    rec.log("particles", &rerun::Points3D::update_fields().with_positions(positions.iter().copied()))?;
    let max = frame.contacts.iter().map(|c| c.adhesion.abs()).fold(0.0, f64::max);
    let strips = frame.contacts.iter().map(|c| [positions[c.a as usize], positions[c.b as usize]]);
    rec.log(
        "contacts",
        &rerun::LineStrips3D::new(strips)
            .with_colors(frame.contacts.iter().map(|c| colour(c.adhesion, max)))
            .with_radii(
                frame
                    .contacts
                    .iter()
                    .map(|c| (0.25 * particles.radius[c.a as usize].min(particles.radius[c.b as usize])) as f32),
            ),
    )?;
    if !frame.friction.is_empty() {
        // Sliding contacts (at their Coulomb limit) once more, thicker and in Okabe-Ito
        // yellow: distinct from the blue-to-red adhesion scale for any colour vision.
        let sliding: Vec<usize> = (0..frame.contacts.len()).filter(|&k| frame.friction[k].sliding).collect();
        let c = &frame.contacts;
        rec.log(
            "sliding_contacts",
            &rerun::LineStrips3D::new(
                sliding.iter().map(|&k| [positions[c[k].a as usize], positions[c[k].b as usize]]),
            )
            .with_colors([rerun::Color::from_rgb(240, 228, 66)])
            .with_radii(
                sliding
                    .iter()
                    .map(|&k| (0.4 * particles.radius[c[k].a as usize].min(particles.radius[c[k].b as usize])) as f32),
            ),
        )?;
    }
    rec.log("stats/kinetic_energy_j", &rerun::Scalars::new([stats.kinetic_energy]))?;
    rec.log("stats/max_speed_m_per_s", &rerun::Scalars::new([stats.max_speed]))?;
    rec.log("stats/contacts", &rerun::Scalars::new([stats.contacts as f64]))?;
    rec.log("stats/mean_coordination", &rerun::Scalars::new([stats.mean_coordination]))?;
    for (k, l) in stats.levels.iter().enumerate() {
        rec.log(format!("packing/level_{}", k + 1), &rerun::Scalars::new([l.packing_density]))?;
    }
    Ok(())
}
