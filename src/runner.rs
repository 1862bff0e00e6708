//! The run loop: steps the simulation, hands frames to observers at their cadences, runs the
//! watchdogs and the settling test, and always ends with a final frame and an end event.

use crate::analysis::packing::profile;
use crate::analysis::report::default_range;
use crate::analysis::structure::analyse;
use crate::engine::Simulation;
use crate::engine::watchdog::{self, Alarm};
use crate::frame::{Frame, Particles};
use crate::record::{EventKind, FrameStats, Observer, RunEvent};
use crate::scene::Scene;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Steps between watchdog and settling checks.
pub const CHECK_EVERY: u64 = 100;

#[derive(Debug, Clone, PartialEq)]
pub enum End {
    Finished,
    Settled,
    Interrupted,
    Alarm(Alarm),
}

/// Live figures for a progress display.
pub struct Progress {
    pub step: u64,
    pub end_step: u64,
    pub time: f64,
    pub kinetic_energy: f64,
    pub contacts: usize,
    pub started: Instant,
    pub first_step: u64,
}

pub struct Outcome {
    pub end: End,
    pub steps: u64,
    pub wall_seconds: f64,
    pub final_frame: Arc<Frame>,
    pub largest_overlap_over_rmin: f64,
    /// Wall time spent making frames and handing them to observers [s].
    pub recording_seconds: f64,
}

pub struct Cadence {
    /// Steps between archived frames.
    pub frame_every: u64,
    /// Steps between live frames.
    pub live_every: u64,
}

impl Cadence {
    pub fn of(scene: &Scene, dt: f64) -> Cadence {
        let steps = |t: f64| ((t / dt).round() as u64).max(1);
        let frame_every = steps(scene.spec.output.frame_interval_s);
        Cadence { frame_every, live_every: scene.spec.output.live_interval_s.map_or(frame_every, steps) }
    }
}

pub fn frame_stats(
    frame: &Frame,
    particles: &Particles,
    materials: usize,
    box_size: [f64; 3],
    levels: usize,
) -> FrameStats {
    let s = analyse(frame, particles);
    let (z0, z1) = default_range(frame, particles);
    FrameStats {
        kinetic_energy: frame.kinetic_energy(particles),
        max_speed: frame.max_speed(),
        contacts: s.contacts,
        mean_coordination: s.mean_coordination,
        levels: if z1 > z0 {
            profile(frame, particles, materials, box_size[0] * box_size[1], z0, z1, levels)
        } else {
            Vec::new()
        },
    }
}

/// Runs until `end_step`, an alarm, the settling test or `stop`.
pub fn run(
    sim: &mut Simulation,
    scene: &Scene,
    end_step: u64,
    archive: &mut [Box<dyn Observer>],
    live: &mut [Box<dyn Observer>],
    stop: &AtomicBool,
    progress: &mut (dyn FnMut(&Progress) + Send),
) -> anyhow::Result<Outcome> {
    let cadence = Cadence::of(scene, sim.model.dt);
    let particles = sim.particles();
    let materials = scene.materials.len();
    let levels = scene.spec.output.levels;
    let started = Instant::now();
    let first_step = sim.step;
    let recording_seconds = std::cell::Cell::new(0.0);
    let emit = |sim: &mut Simulation,
                to_archive: bool,
                to_live: bool,
                archive: &mut [Box<dyn Observer>],
                live: &mut [Box<dyn Observer>]|
     -> anyhow::Result<Arc<Frame>> {
        let t0 = Instant::now();
        let frame = Arc::new(sim.frame());
        let stats = frame_stats(&frame, &particles, materials, scene.box_size, levels);
        if to_archive && !archive.is_empty() {
            archive.iter_mut().try_for_each(|o| o.frame(&frame, &stats))?;
            // A rebuild at every archived frame makes each frame an exact restart point.
            sim.refresh();
        }
        if to_live {
            live.iter_mut().try_for_each(|o| o.frame(&frame, &stats))?;
        }
        recording_seconds.set(recording_seconds.get() + t0.elapsed().as_secs_f64());
        Ok(frame)
    };
    let event = |kind,
                 message: String,
                 sim: &Simulation,
                 archive: &mut [Box<dyn Observer>],
                 live: &mut [Box<dyn Observer>]|
     -> anyhow::Result<()> {
        let e = RunEvent { step: sim.step, time: sim.time, kind, message };
        archive.iter_mut().chain(live.iter_mut()).try_for_each(|o| o.event(&e))
    };
    event(
        EventKind::Started,
        format!("{} particles, dt = {:e} s, from step {} to {}", particles.len(), sim.model.dt, sim.step, end_step),
        sim,
        archive,
        live,
    )?;
    for warning in sim.model.rebound_warning().into_iter().chain(sim.model.cluster_warning()) {
        event(EventKind::Warning, warning, sim, archive, live)?;
    }
    let (initial, a, b) = watchdog::largest_overlap(sim);
    // Touching to within 1 % of a radius is how a scene starts pairs in contact; more is a warning.
    if initial > 0.01 {
        event(
            EventKind::Warning,
            format!("particles {a} and {b} start overlapping by {initial:.3} of the smaller radius"),
            sim,
            archive,
            live,
        )?;
    }
    let mut last = emit(sim, true, true, archive, live)?;
    let mut last_archived = sim.step;
    let mut quiet_since: Option<f64> = None;
    let mut contacts = last.contacts.len();
    let mut end = End::Finished;
    let mut largest = initial;
    while sim.step < end_step {
        if stop.load(Ordering::Relaxed) {
            end = End::Interrupted;
            break;
        }
        // Up to the next step anything looks at the state: the stop flag, a frame, a check.
        let mut next = end_step.min(sim.step + CHECK_EVERY - sim.step % CHECK_EVERY);
        for (present, every) in [(!archive.is_empty(), cadence.frame_every), (!live.is_empty(), cadence.live_every)] {
            if present {
                next = next.min(sim.step + every - sim.step % every);
            }
        }
        sim.advance_by(next - sim.step);
        // Frames cost an analysis each: make them only for observers that are there.
        let archive_now = !archive.is_empty() && sim.step % cadence.frame_every == 0;
        let live_now = !live.is_empty() && sim.step % cadence.live_every == 0;
        if archive_now || live_now {
            last = emit(sim, archive_now, live_now, archive, live)?;
            contacts = last.contacts.iter().filter(|c| c.gap < 0.0).count();
            if archive_now {
                last_archived = sim.step;
            }
        }
        if sim.step % CHECK_EVERY == 0 || archive_now {
            match watchdog::check(sim, &scene.spec.watchdog) {
                Ok(ratio) => largest = largest.max(ratio),
                Err(alarm) => {
                    end = End::Alarm(alarm);
                    break;
                }
            }
            let kinetic_energy = sim.state.kinetic_energy();
            if let Some(settle) = &scene.spec.settle {
                let calm = kinetic_energy < settle.kinetic_energy_j && sim.state.max_speed() < settle.max_speed_m_per_s;
                quiet_since = if calm { quiet_since.or(Some(sim.time)) } else { None };
                if quiet_since.is_some_and(|t0| sim.time - t0 >= settle.hold_s) {
                    end = End::Settled;
                    break;
                }
            }
            progress(&Progress {
                step: sim.step,
                end_step,
                time: sim.time,
                kinetic_energy,
                contacts,
                started,
                first_step,
            });
        }
    }
    if last_archived != sim.step {
        last = emit(sim, true, true, archive, live)?;
    }
    let (kind, message) = match &end {
        End::Finished => (EventKind::Finished, format!("reached step {}", sim.step)),
        End::Settled => (EventKind::Settled, "kinetic energy and speed stayed below the settle thresholds".to_string()),
        End::Interrupted => (EventKind::Aborted, "interrupted (SIGINT)".to_string()),
        End::Alarm(a) => (EventKind::Aborted, a.to_string()),
    };
    event(kind, message, sim, archive, live)?;
    Ok(Outcome {
        end,
        steps: sim.step - first_step,
        wall_seconds: started.elapsed().as_secs_f64(),
        final_frame: last,
        largest_overlap_over_rmin: largest.max(watchdog::largest_overlap(sim).0),
        recording_seconds: recording_seconds.get(),
    })
}
