//! Checks that stop a run going wrong, with the step, the particles and the likely cause.
//!
//! The overlaps are watched at every step: each force pass has them at hand and keeps their
//! largest ratio to the pair's smaller radius ([`OverlapWatch`]), at the cost of a multiply
//! and a maximum per four pairs in the vector kernel. A collision lasts ten steps at Eq 28's
//! step (c = 10), and a check every hundred steps missed the peak of most of them.

use super::Simulation;
use super::domain::Domain;
use super::neighbours::NeighbourList;
use super::state::Kinematics;
use crate::scene::schema::WatchdogSpec;
use std::ops::Range;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Alarm {
    #[error(
        "step {step}: particle {id} has a non-finite position or velocity; likely cause: a time step too large for the stiffest contact (see time.safety_factor)"
    )]
    NonFinite { step: u64, id: u32 },
    #[error(
        "step {step}: particles {a} and {b} overlap by {ratio:.3} of the smaller radius (limit {limit}); likely cause: a time step too large (for a contact, or for a dense cluster of damped contacts: see the run's start), an impact too fast for the contact stiffness, or particles inserted overlapping"
    )]
    Overlap { step: u64, a: u32, b: u32, ratio: f64, limit: f64 },
    #[error(
        "step {step}: particle {id} moves at {speed:e} m/s (limit {limit:e} m/s): runaway kinetic energy; likely cause: a time step too large for a contact, or for a dense cluster of damped contacts, whose dashpots add (the run's start warns of that; time.damping_velocity = \"half_step\" doubles what the step can take)"
    )]
    Speed { step: u64, id: u32, speed: f64, limit: f64 },
}

/// The first overlap past the limit: the step whose positions had it, and the pair by ids.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breach {
    pub step: u64,
    pub a: u32,
    pub b: u32,
    pub ratio: f64,
}

/// What the force passes saw of the overlaps: the largest overlap over the pair's smaller
/// radius since the simulation began, and the first breach of `limit`.
#[derive(Debug, Clone, PartialEq)]
pub struct OverlapWatch {
    /// The ratio past which a pass finds the pair and keeps it as the breach; infinite (no
    /// breach) until a run sets its watchdog's.
    pub limit: f64,
    peak: f64,
    breach: Option<Breach>,
}

impl Default for OverlapWatch {
    fn default() -> Self {
        OverlapWatch { limit: f64::INFINITY, peak: 0.0, breach: None }
    }
}

impl OverlapWatch {
    /// The largest overlap over R_min any force pass saw, to 6e-8 relative: it is the overlap
    /// times the pair's 1 / R_min rounded to f32 (in f64 the array cost the bench bed a tenth
    /// of its speed; BENCHMARKS.md, "Exact extremes"). A breach is found exactly.
    pub fn peak(&self) -> f64 {
        self.peak
    }

    pub fn breach(&self) -> Option<Breach> {
        self.breach
    }

    /// Takes the largest ratio `peak` of a force pass over `pairs` at `step`, before any of
    /// their particles moved on: past the limit, and first, the pass's worst pair is found
    /// and kept if its exact ratio is past the limit too.
    pub fn see(
        &mut self,
        peak: f64,
        step: u64,
        (kin, ids, list, domain): (&[Kinematics], &[u32], &NeighbourList, &Domain),
        pairs: Range<usize>,
    ) {
        self.peak = self.peak.max(peak);
        if peak > self.limit && self.breach.is_none() {
            let (ratio, a, b) = worst_pair(kin, ids, list, domain, pairs);
            if ratio > self.limit {
                self.breach = Some(Breach { step, a, b, ratio });
            }
        }
    }
}

/// Checks the state now, and the breach the force passes kept since the start. Returns the
/// largest overlap over R_min of every step so far, or the first alarm: the breach, else in
/// particle order. A simulation stepped without a limit for its watch (tests, tools) has its
/// overlaps checked now against the scene's.
pub fn check(sim: &Simulation, spec: &WatchdogSpec) -> Result<f64, Alarm> {
    let watch = &sim.overlaps;
    if let Some(Breach { step, a, b, ratio }) = watch.breach() {
        return Err(Alarm::Overlap { step, a, b, ratio, limit: watch.limit });
    }
    let st = &sim.state;
    for i in 0..st.len() {
        let (p, v) = (st.position(i), st.velocity[i]);
        if !(p.is_finite() && v.is_finite()) {
            return Err(Alarm::NonFinite { step: sim.step, id: st.id[i] });
        }
        let speed = v.length();
        if speed > spec.max_speed_m_per_s {
            return Err(Alarm::Speed { step: sim.step, id: st.id[i], speed, limit: spec.max_speed_m_per_s });
        }
    }
    if watch.limit.is_infinite() {
        let (ratio, a, b) = largest_overlap(sim);
        let limit = spec.max_overlap_over_rmin;
        if ratio > limit {
            return Err(Alarm::Overlap { step: sim.step, a, b, ratio, limit });
        }
    }
    Ok(watch.peak())
}

/// Largest overlap divided by the smaller radius of its pair now, and the pair's ids.
pub fn largest_overlap(sim: &Simulation) -> (f64, u32, u32) {
    let (st, list) = (&sim.state, &sim.neighbours);
    worst_pair(&st.kinematics, &st.id, list, &sim.domain, 0..list.len())
}

/// The largest overlap over the smaller radius among `pairs`, and its pair's ids, lower first;
/// (0, 0, 0) where none touch.
fn worst_pair(
    kin: &[Kinematics],
    ids: &[u32],
    list: &NeighbourList,
    domain: &Domain,
    pairs: Range<usize>,
) -> (f64, u32, u32) {
    let mut worst = (0.0, None);
    for k in pairs {
        let (a, b) = (&kin[list.first[k] as usize], &kin[list.second[k] as usize]);
        let gap = domain.separation(a.position(), b.position()).length() - a.radius() - b.radius();
        let ratio = -gap / a.radius().min(b.radius());
        if ratio > worst.0 {
            worst = (ratio, Some(k));
        }
    }
    let Some(k) = worst.1 else { return (0.0, 0, 0) };
    let (a, b) = (ids[list.first[k] as usize], ids[list.second[k] as usize]);
    (worst.0, a.min(b), a.max(b))
}
