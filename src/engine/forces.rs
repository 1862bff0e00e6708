//! Force evaluation whose result does not depend on the thread count. Each particle's force
//! is its body, drag and wall forces, then its pair forces added in pair-index order. On one
//! thread that order comes from a plain scatter over the half list; on several, each pair's
//! force goes to its own slot (in parallel) and each particle gathers its slots through the
//! incidence list, which holds them in the same pair-index order, so the sums are the same
//! floating-point operations in the same order, bit for bit.

use super::domain::Domain;
use super::neighbours::NeighbourList;
use super::state::State;
use glam::DVec3;
use rayon::prelude::*;

/// Force of pair `k` on its first particle [N] (the second gets the opposite), from Eq 14:
/// the spring-dashpot repulsion k delta + gamma d(delta)/dt in contact, minus the adhesion
/// (held in contact, the shifted law between contact and cutoff), along the line of centres.
#[inline(always)]
pub fn pair_force(state: &State, list: &NeighbourList, domain: &Domain, k: usize) -> DVec3 {
    let (a, b) = (list.first[k] as usize, list.second[k] as usize);
    let p = &list.params[k];
    let d = domain.separation(state.position[a], state.position[b]);
    let r = d.length();
    let gap = r - p.radius_sum;
    // Half the pairs of a dense bed touch: a select, not a branch, keeps the loop from
    // mispredicting on every other pair. One division serves the normal and the speed.
    let inv_r = 1.0 / r;
    let approach = (state.predicted_velocity[a] - state.predicted_velocity[b]).dot(d) * inv_r;
    let contact = p.stiffness * -gap + p.damping * approach - p.adhesion_in_contact;
    let mut repulsion = if gap < 0.0 { contact } else { 0.0 };
    if gap >= 0.0 && gap < p.cutoff {
        if let Some(law) = &list.laws[k] {
            repulsion = -law.adhesion(gap);
        }
    }
    d * (-repulsion * inv_r)
}

/// Fewer pairs than this are summed on one thread whatever the pool size.
const PARALLEL_MIN_PAIRS: usize = 16_384;

/// Adds every pair force to `state.force` (which holds each particle's own forces, from
/// `integrate::kick_drift`), using `pair_slots` as scratch.
pub fn add_pair_forces(state: &mut State, list: &NeighbourList, domain: &Domain, pair_slots: &mut Vec<DVec3>) {
    // Both paths give the same bits; the parallel one pays off only with work to share.
    if rayon::current_num_threads() == 1 || list.len() < PARALLEL_MIN_PAIRS {
        let mut force = std::mem::take(&mut state.force);
        // The first particle's sum stays in a register across its run of pairs, instead of
        // a store and reload per pair; the additions are the same, in the same order.
        for a in 0..force.len() {
            let mut sum = force[a];
            for k in list.first_start[a] as usize..list.first_start[a + 1] as usize {
                let s = pair_force(state, list, domain, k);
                sum += s;
                force[list.second[k] as usize] -= s;
            }
            force[a] = sum;
        }
        state.force = force;
        return;
    }
    pair_slots.resize(list.len(), DVec3::ZERO);
    {
        let st: &State = state;
        pair_slots.par_iter_mut().enumerate().with_min_len(2048).for_each(|(k, slot)| {
            *slot = pair_force(st, list, domain, k);
        });
    }
    let slots: &[DVec3] = pair_slots;
    state.force.par_iter_mut().enumerate().with_min_len(2048).for_each(|(i, f)| {
        let mut total = *f;
        for &e in &list.incident[list.start[i] as usize..list.start[i + 1] as usize] {
            let s = slots[(e >> 1) as usize];
            if e & 1 == 0 { total += s } else { total -= s }
        }
        *f = total;
    });
}
