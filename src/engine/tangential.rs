//! The step's stages for scenes with tangential mechanics: the pair forces with sliding
//! friction, rolling and twisting resistance and their torques, the spins' kicks, and the
//! walls' tangential forces, rotational drag and torques. Scenes without tangential
//! mechanics never reach this module: their step is the central-force engine's, bit for bit
//! and at its speed.
//!
//! The integration is the translational one's (`integrate`): velocity Verlet on the angular
//! velocity, omega += T / I dt/2 around the force evaluation, and the dashpots and the
//! rotational drag see the angular velocity the step will end with, predicted from the last
//! torque, exactly as the translational damping sees the predicted velocity
//! (`time.damping_velocity`: predicted or half step). The displacements grow with the
//! half-step velocities, the ones the positions move with, so that a slip and the drift of
//! the centres that makes it agree.
//!
//! Determinism is the central engine's: each particle's force and torque is its own terms,
//! then its pairs' in pair-index order, on one thread or gathered from per-pair slots.

use super::domain::Domain;
use super::history::{ContactHistory, History, PairState};
use super::neighbours::NeighbourList;
use super::state::{Kinematics, Rotation, State, WALLS};
use crate::model::Model;
use crate::physics::friction::{TangentialLaw, contact_slip, project, rolling_velocity};
use glam::DVec3;
use rayon::prelude::*;

/// Pairs per task on the parallel path.
const BLOCK: usize = 2048;

/// Particles per task of the rotation passes.
const CHUNK: usize = 4096;

/// A pair's force on its first particle [N] and the torques on its first and second [N m].
pub type PairLoad = [DVec3; 3];

/// What a pair's kernel reads of its particles, besides the kinematics records.
struct Spins<'a> {
    velocity: &'a [DVec3],
    omega: &'a [DVec3],
    predicted: &'a [DVec3],
    /// `DampingVelocity::prediction`: 0 where the predicted velocities are the half-step ones.
    prediction: f64,
}

/// The force and torques of pair `k`, its overlap over the smaller radius (negative apart),
/// and its state after the step (history and what the resistances gave). The normal force is
/// the central engine's law (`forces::pair_force`): spring-dashpot minus the adhesion in
/// contact, the shifted adhesion between contact and cutoff. In contact the resistances act at the contact point, R - delta/2 from each centre.
/// `dt_growth` is the step the displacements grow by [s] (0 when forces are evaluated without
/// a step, at the start of a run).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_load(
    kin: &[Kinematics],
    spins: &Spins,
    model: &Model,
    law: &TangentialLaw,
    list: &NeighbourList,
    domain: &Domain,
    dt_growth: f64,
    k: usize,
    pair: &mut PairState,
) -> (PairLoad, f64) {
    let (ia, ib) = (list.first[k] as usize, list.second[k] as usize);
    let (a, b) = (&kin[ia], &kin[ib]);
    let d = domain.separation(a.position(), b.position());
    let r = d.length();
    let n = d * (1.0 / r);
    let (ra, rb) = (a.radius(), b.radius());
    let gap = r - (ra + rb);
    let overlap = -gap * f64::from(list.params.inverse_smaller_radius[k]);
    if gap >= 0.0 {
        // Most listed pairs do not touch: a store of the whole state for each would cost more
        // than the rest of their evaluation.
        if pair.touching {
            *pair = PairState::default();
        }
        let p = &list.params;
        let attraction = if gap < p.cutoff[k] {
            model.adhesion_out_of_contact(a.material(), b.material(), ra, rb, p.shift[k], gap)
        } else {
            0.0
        };
        return ([attraction * n, DVec3::ZERO, DVec3::ZERO], overlap);
    }
    let (kn, gn) = list.contact_law(k);
    let approach = (a.predicted_velocity() - b.predicted_velocity()).dot(n);
    // F_c: what presses the surfaces together, the adhesion included (friction's module header).
    let repulsive = kn * -gap + gn * approach;
    let mut force = -(repulsive - f64::from(list.params.adhesion_in_contact[k])) * n;
    let (arm_a, arm_b) = (ra + 0.5 * gap, rb + 0.5 * gap);
    let mu = &law.particles;
    let r_eff = if mu.rolling > 0.0 || mu.twisting > 0.0 { ra * rb / (ra + rb) } else { 0.0 };
    let res = law.resistances(mu, kn, gn, r_eff);
    pair.touching = true;
    let h = &mut pair.history;
    let (mut torque_a, mut torque_b) = (DVec3::ZERO, DVec3::ZERO);
    let (wa, wb) = (spins.omega[ia], spins.omega[ib]);
    let (pa, pb) = (spins.predicted[ia], spins.predicted[ib]);
    // With the half-step damping velocity the dashpots see the velocities the displacements
    // grow with: one evaluation serves both.
    let predicted = spins.prediction != 0.0;
    if mu.sliding > 0.0 {
        let grown = contact_slip(spins.velocity[ia], spins.velocity[ib], wa, wb, arm_a, arm_b, n);
        let rate = if predicted {
            contact_slip(a.predicted_velocity(), b.predicted_velocity(), pa, pb, arm_a, arm_b, n)
        } else {
            grown
        };
        let out = res.sliding.force(project(h.tangential, n) + grown * dt_growth, rate, repulsive);
        h.tangential = out.displacement;
        force += out.force;
        let moment = n.cross(out.force);
        torque_a += arm_a * moment;
        torque_b += arm_b * moment;
        (pair.tangential_force, pair.sliding) = (out.force, out.sliding);
        pair.limit = mu.sliding * repulsive.abs();
    }
    if mu.rolling > 0.0 {
        let grown = rolling_velocity(wa, wb, r_eff, n);
        let rate = if predicted { rolling_velocity(pa, pb, r_eff, n) } else { grown };
        let out = res.rolling.force(project(h.rolling, n) + grown * dt_growth, rate, repulsive);
        h.rolling = out.displacement;
        let t = -r_eff * n.cross(out.force);
        torque_a += t;
        torque_b -= t;
        pair.rolling_torque = t;
    }
    if mu.twisting > 0.0 {
        let (grown, rate) = ((wa - wb).dot(n), (pa - pb).dot(n));
        let (m, theta, _) = res.twisting.torque(h.twist + grown * dt_growth, rate, repulsive);
        h.twist = theta;
        torque_a += m * n;
        torque_b -= m * n;
        pair.twisting_torque = m;
    }
    ([force, torque_a, torque_b], overlap)
}

/// Adds every pair's force and torques to `state` (which holds each particle's own, from the
/// opening passes), updating the pairs' histories; `slots` is scratch for the parallel path.
/// Returns the largest overlap over the smaller radius.
pub fn add_pair_loads(
    state: &mut State,
    model: &Model,
    list: &NeighbourList,
    domain: &Domain,
    history: &mut ContactHistory,
    slots: &mut Vec<PairLoad>,
    dt_growth: f64,
) -> f64 {
    let law = model.tangential.as_ref().expect("a scene with tangential mechanics");
    let State { kinematics, velocity, force, rotation, .. } = state;
    let rotation = rotation.as_mut().expect("a scene with tangential mechanics has spins");
    let Rotation { omega, predicted, torque, .. } = rotation;
    let spins = Spins { velocity, omega, predicted, prediction: model.damping_velocity.prediction() };
    let pairs = &mut history.pairs;
    assert_eq!(pairs.len(), list.len());
    let kin: &[Kinematics] = kinematics;
    let mut peak = 0.0f64;
    if super::forces::on_one_thread(list) {
        for (k, pair) in pairs.iter_mut().enumerate() {
            let ([f, ta, tb], overlap) = pair_load(kin, &spins, model, law, list, domain, dt_growth, k, pair);
            let (a, b) = (list.first[k] as usize, list.second[k] as usize);
            force[a] += f.extend(0.0);
            force[b] -= f.extend(0.0);
            torque[a] += ta;
            torque[b] += tb;
            peak = peak.max(overlap);
        }
        return peak;
    }
    slots.resize(list.len(), [DVec3::ZERO; 3]);
    let blocks = slots.par_chunks_mut(BLOCK).zip(pairs.par_chunks_mut(BLOCK)).enumerate();
    peak = blocks
        .map(|(c, (block, states))| {
            let mut peak = 0.0f64;
            for (j, (slot, pair)) in block.iter_mut().zip(states).enumerate() {
                let overlap;
                (*slot, overlap) = pair_load(kin, &spins, model, law, list, domain, dt_growth, c * BLOCK + j, pair);
                peak = peak.max(overlap);
            }
            peak
        })
        .reduce(|| 0.0, f64::max);
    let slots: &[PairLoad] = slots;
    force.par_iter_mut().zip(torque.par_iter_mut()).enumerate().with_min_len(2048).for_each(|(i, (f, t))| {
        let (mut total, mut turn) = (*f, *t);
        for &e in &list.incident[list.start[i] as usize..list.start[i + 1] as usize] {
            let [sf, sa, sb] = slots[(e >> 1) as usize];
            if e & 1 == 0 {
                total += sf.extend(0.0);
                turn += sa;
            } else {
                total -= sf.extend(0.0);
                turn += sb;
            }
        }
        (*f, *t) = (total, turn);
    });
    peak
}

/// The spins' opening pass, after the translational one (`integrate::KickDrift`) has moved
/// the particles and set their own forces: the half kick omega += T / I dt/2 (twice with
/// `close_previous`, the previous step's closing kick first), the predicted end-of-step
/// angular velocity, and the particles' own torques (rotational drag) and wall friction, whose
/// forces are added to the walls' normal forces. With `kick` false (the start of a run) the
/// spins do not change and the wall displacements do not grow.
pub fn open_spins(state: &mut State, model: &Model, domain: &Domain, close_previous: bool, kick: bool) {
    let law = model.tangential.as_ref().expect("a scene with tangential mechanics");
    let (dt, prediction) = (model.dt, model.damping_velocity.prediction());
    let State { kinematics, velocity, force, wall_stiffness, wall_damping, rotation, .. } = state;
    let r = rotation.as_mut().expect("a scene with tangential mechanics has spins");
    let Rotation { omega, predicted, torque, inv_inertia, drag, walls, touching_walls } = r;
    let (kin, vel, wk, wg): (&[Kinematics], &[DVec3], &[f64], &[f64]) =
        (kinematics, velocity, wall_stiffness, wall_damping);
    let (inv_inertia, drag): (&[f64], &[f64]) = (inv_inertia, drag);
    omega
        .par_chunks_mut(CHUNK)
        .zip(predicted.par_chunks_mut(CHUNK))
        .zip(torque.par_chunks_mut(CHUNK))
        .zip(walls.par_chunks_mut(CHUNK))
        .zip(force.par_chunks_mut(CHUNK))
        .zip(touching_walls.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (((((omega, predicted), torque), walls), force), touching))| {
            for j in 0..omega.len() {
                let i = c * CHUNK + j;
                let half_kick = if kick { torque[j] * (0.5 * dt * inv_inertia[i]) } else { DVec3::ZERO };
                if close_previous {
                    omega[j] += half_kick;
                }
                omega[j] += half_kick;
                let wp = omega[j] + half_kick * prediction;
                predicted[j] = wp;
                let mut t = -drag[i] * wp;
                let (x, rad) = (kin[i].position(), kin[i].radius());
                if domain.touches_wall(x, rad) {
                    let growth = if kick { dt } else { 0.0 };
                    let contact = WallContact { stiffness: wk[i], damping: wg[i], radius: rad, growth };
                    let (f, tw) =
                        contact.all(law, domain, x, vel[i], kin[i].predicted_velocity(), omega[j], wp, &mut walls[j]);
                    force[j] += f.extend(0.0);
                    t += tw;
                    touching[j] = true;
                } else if touching[j] {
                    walls[j] = [History::default(); WALLS];
                    touching[j] = false;
                }
                torque[j] = t;
            }
        });
}

/// The spins' closing half kick, omega += T / I dt/2.
pub fn kick_spins(state: &mut State, dt: f64) {
    let r = state.rotation.as_mut().expect("a scene with tangential mechanics has spins");
    r.omega.par_iter_mut().zip(&r.torque).zip(&r.inv_inertia).with_min_len(CHUNK).for_each(|((w, t), ii)| {
        *w += *t * (0.5 * dt * ii);
    });
}

/// One particle's contacts with the flat, infinitely heavy walls: the resistances of a pair
/// with an infinite radius, R_eff = R, the contact point on the wall's surface, R - delta from
/// the centre (the geometry of LAMMPS' `fix wall/gran`).
struct WallContact {
    stiffness: f64,
    damping: f64,
    radius: f64,
    growth: f64,
}

impl WallContact {
    /// The tangential forces [N] and the torques [N m] of every wall the particle at `x` touches,
    /// with half-step and predicted velocities and spins, updating `histories`; the histories of
    /// walls it does not touch are cleared.
    #[allow(clippy::too_many_arguments)]
    fn all(
        &self,
        law: &TangentialLaw,
        domain: &Domain,
        x: DVec3,
        v: DVec3,
        vp: DVec3,
        w: DVec3,
        wp: DVec3,
        histories: &mut [History; WALLS],
    ) -> (DVec3, DVec3) {
        let size = domain.size;
        let walls = [
            (x.z, DVec3::NEG_Z),
            (x.x, DVec3::NEG_X),
            (size.x - x.x, DVec3::X),
            (x.y, DVec3::NEG_Y),
            (size.y - x.y, DVec3::Y),
        ];
        let (mut force, mut torque) = (DVec3::ZERO, DVec3::ZERO);
        for (j, &(distance, n)) in walls.iter().enumerate() {
            let overlap = self.radius - distance;
            if overlap <= 0.0 || (j > 0 && domain.periodic_sides) {
                // Most of a wall particle's five walls are far: no store where nothing is held.
                if !histories[j].is_zero() {
                    histories[j] = History::default();
                }
                continue;
            }
            let (f, t) = self.one(law, n, overlap, v, vp, w, wp, &mut histories[j]);
            force += f;
            torque += t;
        }
        (force, torque)
    }

    /// The tangential force and torque of one wall, whose outward normal from the particle is `n`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn one(
        &self,
        law: &TangentialLaw,
        n: DVec3,
        overlap: f64,
        v: DVec3,
        vp: DVec3,
        w: DVec3,
        wp: DVec3,
        h: &mut History,
    ) -> (DVec3, DVec3) {
        let mu = &law.walls;
        let repulsive = self.stiffness * overlap + self.damping * vp.dot(n);
        let res = law.resistances(mu, self.stiffness, self.damping, self.radius);
        let arm = self.radius - overlap;
        let (mut force, mut torque) = (DVec3::ZERO, DVec3::ZERO);
        if mu.sliding > 0.0 {
            let grown = contact_slip(v, DVec3::ZERO, w, DVec3::ZERO, arm, 0.0, n);
            let rate = contact_slip(vp, DVec3::ZERO, wp, DVec3::ZERO, arm, 0.0, n);
            let out = res.sliding.force(project(h.tangential, n) + grown * self.growth, rate, repulsive);
            h.tangential = out.displacement;
            force = out.force;
            torque += arm * n.cross(out.force);
        }
        if mu.rolling > 0.0 {
            let grown = rolling_velocity(w, DVec3::ZERO, self.radius, n);
            let rate = rolling_velocity(wp, DVec3::ZERO, self.radius, n);
            let out = res.rolling.force(project(h.rolling, n) + grown * self.growth, rate, repulsive);
            h.rolling = out.displacement;
            torque -= self.radius * n.cross(out.force);
        }
        if mu.twisting > 0.0 {
            let (m, theta, _) = res.twisting.torque(h.twist + w.dot(n) * self.growth, wp.dot(n), repulsive);
            h.twist = theta;
            torque += m * n;
        }
        (force, torque)
    }
}
