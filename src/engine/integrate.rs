//! Velocity Verlet (kick-drift, forces, kick), as MercuryDPM and LAMMPS' nve/sphere, with one
//! change by default: velocity-dependent forces (contact damping, drag) see the end-of-step
//! velocity predicted from the last force, v(t + dt/2) + f(t)/m dt/2, instead of the half-step
//! velocity itself (the lambda = 1/2 predictor of Groot and Warren, 1997). With the half-step
//! velocity the damping lags by dt/2, which at e = 0.01 and dt = t_c / 400 makes the
//! restitution 9 % low; with the prediction it is within 1 % (tests/contact_dynamics.rs).
//!
//! The price of the prediction is stability: a mode that flips sign every step grows once a
//! damping coefficient gamma has gamma dt / m above 1, against 2 for the half step. In a dense
//! cluster the contacts' dashpots add: the highest mode of a close-packed cluster of equal
//! spheres has four times the stiffness and damping per mass of one pair, and at the paper's
//! e = 0.01 it is stable only to 0.27 of the pair's own limit with the prediction; with the
//! half step to 0.30 of its own, larger one, 1.89 times the predicted bound
//! (`physics::stability::cluster_stable_step`). `time.damping_velocity` chooses.

use super::domain::Domain;
use super::state::{Kinematics, State};
use crate::physics::adhesion::Adhesion;
use crate::physics::van_der_waals::SpherePlane;
use glam::{DVec3, DVec4};
use rayon::prelude::*;
use std::ops::Range;

/// Particles per chunk of the integration passes: one task's share on several threads, and
/// long enough that a chunk's loop runs without bounds checks at full speed.
const CHUNK: usize = 4096;

/// First half kick and drift (v += f/m dt/2, x += v dt), the predicted end-of-step velocity,
/// and, in the same pass, the forces that need no neighbour (body, drag, walls) into `force`,
/// where the pair forces are then added. With `close_previous`, the previous step's closing
/// half kick ([`kick`]) comes first, from the same force. `prediction` is 1 for the predicted
/// velocity, 0 for the half-step one (`DampingVelocity::prediction`). Each pass returns the two
/// largest squared displacements [m^2] of its particles from `reference`, the positions of the
/// last neighbour-list build, largest first (infinite when there is no such build); passes over
/// parts of the particles combine by [`two_largest`].
#[derive(Debug, Clone, Copy)]
pub struct KickDrift<'a> {
    pub domain: &'a Domain,
    /// [s]
    pub dt: f64,
    /// [m]
    pub reference: &'a [DVec3],
    pub close_previous: bool,
    pub prediction: f64,
}

/// What the pass reads of the particles and does not write.
struct Fixed<'s> {
    inv_mass: &'s [f64],
    body_force: &'s [f64],
    drag: &'s [f64],
    wall_stiffness: &'s [f64],
    wall_damping: &'s [f64],
    /// Empty where the walls do not attract.
    wall_adhesion: &'s [Adhesion<SpherePlane>],
}

/// The arrays a pass writes, over its particles: velocities, kinematics, forces.
type Written<'a> = (&'a mut [DVec3], &'a mut [Kinematics], &'a mut [DVec4]);

impl<'s> Fixed<'s> {
    /// The arrays the pass writes (velocities, kinematics, forces), and the rest.
    fn split(state: &'s mut State) -> (Written<'s>, Fixed<'s>) {
        let State {
            velocity,
            kinematics,
            force,
            inv_mass,
            body_force,
            drag,
            wall_stiffness,
            wall_damping,
            wall_adhesion,
            ..
        } = state;
        (
            (velocity, kinematics, force),
            Fixed { inv_mass, body_force, drag, wall_stiffness, wall_damping, wall_adhesion },
        )
    }
}

impl KickDrift<'_> {
    /// The pass over every particle, in chunks on the thread pool.
    pub fn all(&self, state: &mut State) -> (f64, f64) {
        let ((velocity, kinematics, force), fixed) = Fixed::split(state);
        velocity
            .par_chunks_mut(CHUNK)
            .zip(kinematics.par_chunks_mut(CHUNK))
            .zip(force.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((v, kin), f))| self.pass_of((v, kin, f), &fixed, c * CHUNK))
            .reduce(|| (0.0, 0.0), two_largest)
    }

    /// The pass over `particles`, on this thread.
    pub fn range(&self, state: &mut State, particles: Range<usize>) -> (f64, f64) {
        let ((velocity, kinematics, force), fixed) = Fixed::split(state);
        let p = particles;
        self.pass_of((&mut velocity[p.clone()], &mut kinematics[p.clone()], &mut force[p.clone()]), &fixed, p.start)
    }

    /// [`KickDrift::pass`] with the walls' attraction where they attract: the loop of a scene
    /// whose walls do not holds no test of it.
    fn pass_of(&self, written: Written, fixed: &Fixed, start: usize) -> (f64, f64) {
        if fixed.wall_adhesion.is_empty() {
            self.pass::<false>(written, fixed, start)
        } else {
            self.pass::<true>(written, fixed, start)
        }
    }

    /// The pass over the particles from `start` whose velocities, kinematics and forces are
    /// `v`, `kin` and `f`.
    fn pass<const ATTRACTING_WALLS: bool>(&self, (v, kin, f): Written, fixed: &Fixed, start: usize) -> (f64, f64) {
        let (domain, dt, prediction) = (self.domain, self.dt, self.prediction);
        let range = start..start + v.len();
        let (kin, f) = (&mut kin[..v.len()], &mut f[..v.len()]);
        let (im, body, drag) =
            (&fixed.inv_mass[range.clone()], &fixed.body_force[range.clone()], &fixed.drag[range.clone()]);
        let (wk, wg) = (&fixed.wall_stiffness[range.clone()], &fixed.wall_damping[range.clone()]);
        let pull = if ATTRACTING_WALLS { &fixed.wall_adhesion[range.clone()] } else { &[] };
        let reference = (self.reference.len() >= range.end).then(|| &self.reference[range]);
        let mut moved = (0.0, 0.0);
        for i in 0..v.len() {
            let half_kick = f[i].truncate() * (0.5 * dt * im[i]);
            if self.close_previous {
                v[i] += half_kick;
            }
            v[i] += half_kick;
            // Times 1 or 0: the default's bits either way, and no branch.
            let vp = v[i] + half_kick * prediction;
            let x = domain.wrap(kin[i].position() + v[i] * dt);
            // The radius from the record the drift has just read, not from its own array.
            let r = kin[i].position[3];
            kin[i].set(x, vp);
            f[i] = own_force(domain, x, vp, body[i], drag[i], r, &wk[i], &wg[i]).extend(0.0);
            if ATTRACTING_WALLS {
                f[i] += attraction(domain, x, r, &pull[i]).extend(0.0);
            }
            let d2 = reference.map_or(f64::INFINITY, |reference| x.distance_squared(reference[i]));
            // A branch that is almost never taken, instead of a chain of maxima from one
            // particle to the next.
            if d2 > moved.1 {
                moved = if d2 > moved.0 { (d2, moved.0) } else { (moved.0, d2) };
            }
        }
        moved
    }
}

/// The two largest of two pairs, each ordered largest first: associative and commutative, so
/// the result does not depend on how the threads split the particles.
pub fn two_largest(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0.max(b.0), a.0.min(b.0).max(a.1.max(b.1)))
}

/// Body, drag and wall forces on one particle [N]; the wall stiffness `k` and damping `g` are
/// read only if it touches a wall.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn own_force(domain: &Domain, x: DVec3, v: DVec3, body: f64, drag: f64, r: f64, k: &f64, g: &f64) -> DVec3 {
    let free = DVec3::new(0.0, 0.0, body) - drag * v;
    // Most particles touch no wall: one branch, taken alike by most neighbours in memory,
    // instead of the wall force's five selects for every particle. Adding its zero would
    // change no bit.
    if domain.touches_wall(x, r) { free + domain.wall_force(x, v, r, *k, *g) } else { free }
}

/// The attraction of walls that attract (`walls.material`) on a particle [N], zero beyond
/// their reach: the radius and the cutoff.
#[inline(always)]
fn attraction(domain: &Domain, x: DVec3, r: f64, law: &Adhesion<SpherePlane>) -> DVec3 {
    if domain.touches_wall(x, r + law.cutoff) { domain.wall_pull(x, r, law) } else { DVec3::ZERO }
}

/// Sets `force` to the body, drag and wall forces at the present state (the start of a run).
pub fn own_forces(state: &mut State, domain: &Domain) {
    for i in 0..state.len() {
        state.force[i] = own_force(
            domain,
            state.position(i),
            state.kinematics[i].predicted_velocity(),
            state.body_force[i],
            state.drag[i],
            state.radius[i],
            &state.wall_stiffness[i],
            &state.wall_damping[i],
        )
        .extend(0.0);
        if let Some(law) = state.wall_adhesion.get(i) {
            let pull = attraction(domain, state.position(i), state.radius[i], law);
            state.force[i] += pull.extend(0.0);
        }
    }
}

/// Second half kick: v += f/m dt/2.
pub fn kick(state: &mut State, dt: f64) {
    let State { velocity, force, inv_mass, .. } = state;
    velocity.par_chunks_mut(CHUNK).zip(force.par_chunks(CHUNK).zip(inv_mass.par_chunks(CHUNK))).for_each(
        |(v, (f, im))| {
            for ((v, f), im) in v.iter_mut().zip(f).zip(im) {
                *v += f.truncate() * (0.5 * dt * im);
            }
        },
    );
}

#[cfg(test)]
mod tests {
    use super::two_largest;

    #[test]
    fn two_largest_is_the_same_for_any_split_of_the_particles() {
        let d = [3.0, 9.0, 1.0, 9.0, 4.0, 0.5, 7.0];
        let one = |x: f64| (x, 0.0);
        let serial = d.iter().fold((0.0, 0.0), |acc, &x| two_largest(acc, one(x)));
        assert_eq!(serial, (9.0, 9.0));
        for split in 1..d.len() {
            let (a, b) = d.split_at(split);
            let part = |p: &[f64]| p.iter().rev().fold((0.0, 0.0), |acc, &x| two_largest(one(x), acc));
            assert_eq!(two_largest(part(a), part(b)), serial);
            assert_eq!(two_largest(part(b), part(a)), serial);
        }
    }
}
