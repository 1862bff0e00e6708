//! Checks that stop a run going wrong, with the step, the particles and the likely cause.

use super::Simulation;
use crate::scene::schema::WatchdogSpec;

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

/// Checks the state now. Returns the largest overlap over R_min, or the first alarm in
/// particle order.
pub fn check(sim: &Simulation, spec: &WatchdogSpec) -> Result<f64, Alarm> {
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
    let (ratio, a, b) = largest_overlap(sim);
    if ratio > spec.max_overlap_over_rmin {
        return Err(Alarm::Overlap { step: sim.step, a, b, ratio, limit: spec.max_overlap_over_rmin });
    }
    Ok(ratio)
}

/// Largest overlap divided by the smaller radius of its pair, and the pair's ids.
pub fn largest_overlap(sim: &Simulation) -> (f64, u32, u32) {
    let (st, list) = (&sim.state, &sim.neighbours);
    let mut worst = (0.0, 0, 0);
    for k in 0..list.len() {
        let (a, b) = (list.first[k] as usize, list.second[k] as usize);
        let gap = sim.domain.separation(st.position(a), st.position(b)).length() - st.radius[a] - st.radius[b];
        let ratio = -gap / st.radius[a].min(st.radius[b]);
        if ratio > worst.0 {
            worst = (ratio, st.id[a], st.id[b]);
        }
    }
    worst
}
