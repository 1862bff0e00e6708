//! The run loop: steps the simulation, hands frames to observers at their cadences, runs the
//! watchdogs and the settling test, and always ends with a final frame and an end event.

use crate::analysis::packing::{Footprint, Slabs, profile};
use crate::analysis::report::default_range;
use crate::analysis::structure::analyse;
use crate::engine::Simulation;
use crate::engine::watchdog::{self, Alarm};
use crate::frame::{Frame, Particles};
use crate::record::{EventKind, FrameStats, Observer, RunEvent};
use crate::scene::Scene;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Steps between the watchdog's checks and the settling test. The overlaps are watched at every
/// step (`watchdog::OverlapWatch`); a breach is reported at the next check.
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
}

impl Cadence {
    pub fn of(scene: &Scene, dt: f64) -> Cadence {
        Cadence { frame_every: ((scene.spec.output.frame_interval_s / dt).round() as u64).max(1) }
    }
}

/// When to glimpse for live observers: on the wall clock, between runs of steps sized so that
/// the clock is read about four times per interval, which never changes what is computed
/// (the steps give the same bits however they are grouped).
struct Glimpses {
    interval: Duration,
    /// Steps between looks at the clock.
    run: u64,
    last: Instant,
}

impl Glimpses {
    fn of(live: &[Box<dyn Observer>]) -> Option<Glimpses> {
        let interval = live.iter().filter_map(|o| o.glimpse_interval()).min()?;
        Some(Glimpses { interval, run: 1, last: Instant::now() })
    }

    /// After `steps` steps that took `took`: whether a glimpse is due, and the next run's length.
    fn after(&mut self, steps: u64, took: Duration) -> bool {
        let per_step = took.as_secs_f64() / steps.max(1) as f64;
        self.run = ((0.25 * self.interval.as_secs_f64() / per_step.max(1e-12)) as u64).clamp(1, CHECK_EVERY);
        self.last.elapsed() >= self.interval
    }
}

pub fn frame_stats(
    frame: &Frame,
    particles: &Particles,
    materials: usize,
    footprint: Footprint,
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
            profile(frame, particles, materials, footprint, Slabs::new(z0, z1, levels))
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
    let footprint = Footprint::of_box(scene.box_size, scene.spec.domain.periodic_sides);
    let started = Instant::now();
    let first_step = sim.step;
    let recording_seconds = std::cell::Cell::new(0.0);
    let emit = |sim: &mut Simulation,
                archive: &mut [Box<dyn Observer>],
                live: &mut [Box<dyn Observer>]|
     -> anyhow::Result<Arc<Frame>> {
        let t0 = Instant::now();
        let frame = Arc::new(sim.frame());
        let stats = frame_stats(&frame, &particles, materials, footprint, levels);
        if !archive.is_empty() {
            archive.iter_mut().try_for_each(|o| o.frame(&frame, &stats))?;
            // A rebuild at every archived frame makes each frame an exact restart point.
            sim.refresh();
        }
        live.iter_mut().try_for_each(|o| o.frame(&frame, &stats))?;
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
    for warning in sim.model.step_warnings() {
        event(EventKind::Warning, warning, sim, archive, live)?;
    }
    let (initial, a, b) = watchdog::largest_overlap(sim);
    // A pair inserted past the limit is warned of below and may relax: the watch alarms when
    // an overlap passes the larger of the two.
    sim.overlaps.limit = scene.spec.watchdog.max_overlap_over_rmin.max(initial);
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
    let mut last = emit(sim, archive, live)?;
    let mut last_archived = sim.step;
    let mut quiet_since: Option<f64> = None;
    let mut contacts = last.contacts.len();
    let mut end = End::Finished;
    let mut largest = initial;
    let mut glimpses = Glimpses::of(live);
    while sim.step < end_step {
        if stop.load(Ordering::Relaxed) {
            end = End::Interrupted;
            break;
        }
        // Up to the next step anything looks at the state: the stop flag, a frame, a check.
        let mut next = end_step.min(sim.step + CHECK_EVERY - sim.step % CHECK_EVERY);
        if !archive.is_empty() {
            next = next.min(sim.step + cadence.frame_every - sim.step % cadence.frame_every);
        }
        if let Some(g) = &glimpses {
            next = next.min(sim.step + g.run);
        }
        let (from, t0) = (sim.step, Instant::now());
        sim.advance_by(next - from);
        // Frames cost an analysis each: make them only for observers that are there.
        let archive_now = !archive.is_empty() && sim.step.is_multiple_of(cadence.frame_every);
        if archive_now {
            last = emit(sim, archive, live)?;
            contacts = last.contacts.iter().filter(|c| c.gap < 0.0).count();
            last_archived = sim.step;
        }
        if let Some(g) = glimpses.as_mut()
            && g.after(sim.step - from, t0.elapsed())
        {
            if !archive_now {
                let t1 = Instant::now();
                let frame = Arc::new(sim.frame());
                live.iter_mut().try_for_each(|o| o.glimpse(&frame))?;
                recording_seconds.set(recording_seconds.get() + t1.elapsed().as_secs_f64());
            }
            g.last = Instant::now();
        }
        if sim.step.is_multiple_of(CHECK_EVERY) || archive_now {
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
        last = emit(sim, archive, live)?;
    }
    let (kind, message) = match &end {
        End::Finished => (EventKind::Finished, format!("reached step {}", sim.step)),
        End::Settled => (EventKind::Settled, "kinetic energy and speed stayed below the settle thresholds".to_string()),
        End::Interrupted => (EventKind::Aborted, "interrupted (SIGINT, SIGTERM or SIGHUP)".to_string()),
        End::Alarm(a) => (EventKind::Aborted, a.to_string()),
    };
    event(kind, message, sim, archive, live)?;
    Ok(Outcome {
        end,
        steps: sim.step - first_step,
        wall_seconds: started.elapsed().as_secs_f64(),
        final_frame: last,
        largest_overlap_over_rmin: largest.max(sim.overlaps.peak()),
        recording_seconds: recording_seconds.get(),
    })
}
