//! Force evaluation in two passes so that the result does not depend on the thread count:
//! each pair's force is computed once into its own slot (in parallel), then each particle
//! sums its slots in the fixed order of the neighbour list, with body, drag and wall forces.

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
    let r2 = d.length_squared();
    let reach = p.radius_sum + p.cutoff;
    if r2 >= reach * reach {
        return DVec3::ZERO;
    }
    let r = r2.sqrt();
    let normal = d / r;
    let gap = r - p.radius_sum;
    let repulsion = if gap < 0.0 {
        let approach = (state.predicted_velocity[a] - state.predicted_velocity[b]).dot(normal);
        p.stiffness * -gap + p.damping * approach - p.adhesion_in_contact
    } else {
        match &list.laws[k] {
            Some(law) => -law.adhesion(gap),
            None => 0.0,
        }
    };
    -repulsion * normal
}

/// Evaluates every force into `state.force`, using `pair_slots` as scratch.
pub fn evaluate(state: &mut State, list: &NeighbourList, domain: &Domain, pair_slots: &mut Vec<DVec3>) {
    pair_slots.resize(list.len(), DVec3::ZERO);
    {
        let st: &State = state;
        pair_slots.par_iter_mut().enumerate().with_min_len(2048).for_each(|(k, slot)| {
            *slot = pair_force(st, list, domain, k);
        });
    }
    let slots: &[DVec3] = pair_slots;
    let State {
        position,
        predicted_velocity: velocity,
        force,
        radius,
        drag,
        body_force,
        wall_stiffness,
        wall_damping,
        ..
    } = state;
    force.par_iter_mut().enumerate().with_min_len(2048).for_each(|(i, f)| {
        let mut total = DVec3::new(0.0, 0.0, body_force[i]) - drag[i] * velocity[i];
        total += domain.wall_force(position[i], velocity[i], radius[i], wall_stiffness[i], wall_damping[i]);
        for &e in &list.incident[list.start[i] as usize..list.start[i + 1] as usize] {
            let s = slots[(e >> 1) as usize];
            if e & 1 == 0 { total += s } else { total -= s }
        }
        *f = total;
    });
}
