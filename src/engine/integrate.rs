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
//! ([`cluster_stable_step`]). `time.damping_velocity` chooses.

use super::domain::Domain;
use super::state::{Kinematics, State};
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
}

impl<'s> Fixed<'s> {
    /// The arrays the pass writes (velocities, kinematics, forces), and the rest.
    fn split(state: &'s mut State) -> (&'s mut [DVec3], &'s mut [Kinematics], &'s mut [DVec4], Fixed<'s>) {
        let State { velocity, kinematics, force, inv_mass, body_force, drag, wall_stiffness, wall_damping, .. } = state;
        (velocity, kinematics, force, Fixed { inv_mass, body_force, drag, wall_stiffness, wall_damping })
    }
}

impl KickDrift<'_> {
    /// The pass over every particle, in chunks on the thread pool.
    pub fn all(&self, state: &mut State) -> (f64, f64) {
        let (velocity, kinematics, force, fixed) = Fixed::split(state);
        velocity
            .par_chunks_mut(CHUNK)
            .zip(kinematics.par_chunks_mut(CHUNK))
            .zip(force.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((v, kin), f))| self.pass(v, kin, f, &fixed, c * CHUNK))
            .reduce(|| (0.0, 0.0), two_largest)
    }

    /// The pass over `particles`, on this thread.
    pub fn range(&self, state: &mut State, particles: Range<usize>) -> (f64, f64) {
        let (velocity, kinematics, force, fixed) = Fixed::split(state);
        let p = particles;
        self.pass(&mut velocity[p.clone()], &mut kinematics[p.clone()], &mut force[p.clone()], &fixed, p.start)
    }

    /// The pass over the particles from `start` whose velocities, kinematics and forces are
    /// `v`, `kin` and `f`.
    fn pass(
        &self,
        v: &mut [DVec3],
        kin: &mut [Kinematics],
        f: &mut [DVec4],
        fixed: &Fixed,
        start: usize,
    ) -> (f64, f64) {
        let (domain, dt, prediction) = (self.domain, self.dt, self.prediction);
        let range = start..start + v.len();
        let (kin, f) = (&mut kin[..v.len()], &mut f[..v.len()]);
        let (im, body, drag) =
            (&fixed.inv_mass[range.clone()], &fixed.body_force[range.clone()], &fixed.drag[range.clone()]);
        let (wk, wg) = (&fixed.wall_stiffness[range.clone()], &fixed.wall_damping[range.clone()]);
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

/// The largest stable time step [s] of this integrator for a spring-dashpot of natural
/// frequency `omega0` = sqrt(k/m) [1/s] and damping ratio `zeta` = gamma / (2 sqrt(k m)), the
/// damping seeing the half-step velocity plus `prediction` (1 or 0) times the last half kick.
///
/// One step maps (x, v dt, f dt^2/m) linearly; with w = omega0 dt, g = 2 zeta w and
/// q = (1 + prediction) / 2 its matrix is
/// [[1, 1, 1/2], [-w^2/2, 1 - (w^2 + g)/2, 1/2 - w^2/4 - q g/2], [-w^2, -w^2 - g, -w^2/2 - q g]].
/// The step is stable while every root of its characteristic cubic lies inside the unit
/// circle (the Jury conditions); the bound on w is found by bisection. Undamped it is w = 2, as
/// for any velocity Verlet; the damping shrinks it, at e = 0.01 (zeta = 0.826) to w = 0.558
/// with the prediction, that is dt = t_c / 9.99 (Eq 28's dt = t_c / c is stable there only for
/// c >= 10), and to w = 0.942 with the half step.
pub fn max_stable_step(omega0: f64, zeta: f64, prediction: f64) -> f64 {
    let q = 0.5 * (1.0 + prediction);
    let stable = |w: f64| {
        let (k, g) = (w * w, 2.0 * zeta * w);
        let m = [
            [1.0, 1.0, 0.5],
            [-k / 2.0, 1.0 - (k + g) / 2.0, 0.5 - k / 4.0 - q * g / 2.0],
            [-k, -k - g, -k / 2.0 - q * g],
        ];
        let minor = |i: usize, j: usize| m[i][i] * m[j][j] - m[i][j] * m[j][i];
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        // z^3 + a2 z^2 + a1 z + a0; the last condition holds with equality on the undamped
        // oscillator's unit circle, which counts as stable.
        let (a2, a1, a0) = (-(m[0][0] + m[1][1] + m[2][2]), minor(0, 1) + minor(0, 2) + minor(1, 2), -det);
        1.0 + a2 + a1 + a0 > 0.0
            && 1.0 - a2 + a1 - a0 > 0.0
            && a0.abs() < 1.0
            && (a0 * a0 - 1.0).abs() >= (a0 * a2 - a1).abs() - 1e-12
    };
    let (mut lo, mut hi) = (0.0, 2.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) { lo = mid } else { hi = mid }
    }
    lo / omega0
}

/// How many times one pair's stiffness and damping per mass the highest mode of a
/// close-packed cluster of equal spheres carries: 4 for the infinite face-centred cubic
/// lattice with central contacts (its dynamical matrix peaks at 8 k / m against the pair's
/// 2 k / m; 3.74 for a block of 256 spheres). Contacts of one stiffness and one restitution
/// make the damping proportional to the stiffness, so that mode is a pair's with omega0 and
/// zeta both twice as large.
pub const CLOSE_PACKED_MODE_FACTOR: f64 = 4.0;

/// [`max_stable_step`] for the highest mode of a close-packed cluster of such contacts
/// ([`CLOSE_PACKED_MODE_FACTOR`]) [s].
pub fn cluster_stable_step(omega0: f64, zeta: f64, prediction: f64) -> f64 {
    let f = CLOSE_PACKED_MODE_FACTOR.sqrt();
    max_stable_step(f * omega0, f * zeta, prediction)
}

/// The restitution this integrator gives a free spring-dashpot collision (no adhesion, no
/// drag) of natural frequency omega0 and damping ratio `zeta`, at `w` = omega0 dt, the damping
/// seeing the velocity of [`max_stable_step`]'s `prediction`: the
/// rebound speed over the approach speed. `phase` in (0, 1] places the start of the last step
/// before contact: the gap there is `phase` times the distance the approach covers in a step.
/// A contact still closed after 100,000 steps counts as stuck, rebound 0 (the half step at
/// e = 0.01 and c = 10).
///
/// Stability is not accuracy. Near the stability limit one root of the step's map tends to
/// -1, a mode that flips sign every step and barely decays, and the overdamped contact
/// rebounds: at e = 0.01 (zeta = 0.826) and dt = t_c / 10, just inside the limit, the rebound
/// is 0.40 of the approach speed on average over entrance phases (up to 0.48) instead of 0.01;
/// at t_c / 12 it is 0.016, at t_c / 20 0.0103 and at t_c / 50 0.0101.
pub fn restitution_at_step(w: f64, zeta: f64, phase: f64, prediction: f64) -> f64 {
    // Units: omega0 = 1, approach speed 1, x the gap (negative in overlap).
    let (mut x, mut v, mut f) = (phase * w, -1.0f64, 0.0f64);
    let mut touched = false;
    for _ in 0..100_000 {
        let half_kick = 0.5 * w * f;
        v += half_kick;
        let predicted = v + half_kick * prediction;
        x += v * w;
        f = if x < 0.0 { -x - 2.0 * zeta * predicted } else { 0.0 };
        v += 0.5 * w * f;
        if x < 0.0 {
            touched = true;
        } else if touched {
            return v;
        }
    }
    // Still in contact: the overdamped contact creeps out at no speed worth the name.
    0.0
}

/// [`restitution_at_step`] averaged over 32 evenly spaced entrance phases: what a bed of such
/// contacts sees on average.
pub fn mean_restitution_at_step(w: f64, zeta: f64, prediction: f64) -> f64 {
    const PHASES: usize = 32;
    (0..PHASES).map(|j| restitution_at_step(w, zeta, (j as f64 + 0.5) / PHASES as f64, prediction)).sum::<f64>()
        / PHASES as f64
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
    use super::{
        CLOSE_PACKED_MODE_FACTOR, cluster_stable_step, max_stable_step, mean_restitution_at_step, two_largest,
    };

    const PREDICTED: f64 = 1.0;
    const HALF_STEP: f64 = 0.0;

    /// The scheme itself on one damped oscillator (m = k = 1): the amplitude after many steps.
    fn amplitude_after(dt: f64, zeta: f64, steps: usize, prediction: f64) -> f64 {
        let (mut x, mut v, gamma) = (1.0f64, 0.0f64, 2.0 * zeta);
        let mut f = -x;
        for _ in 0..steps {
            let half_kick = 0.5 * dt * f;
            v += half_kick;
            let predicted = v + half_kick * prediction;
            x += v * dt;
            f = -x - gamma * predicted;
            v += 0.5 * dt * f;
            if x.abs() > 1e6 {
                break;
            }
        }
        x.abs().max(v.abs())
    }

    #[test]
    fn the_stability_bound_separates_decay_from_growth_of_the_scheme() {
        for prediction in [PREDICTED, HALF_STEP] {
            assert!((max_stable_step(1.0, 0.0, prediction) - 2.0).abs() < 1e-12, "undamped velocity Verlet: w = 2");
            for e in [0.01f64, 0.1, 0.5, 0.9] {
                let zeta = damping_ratio(e);
                let bound = max_stable_step(1.0, zeta, prediction);
                let decays = amplitude_after(0.98 * bound, zeta, 20_000, prediction);
                assert!(decays < 1.0, "e = {e}, prediction {prediction}: decays below the bound");
                let grows = amplitude_after(1.05 * bound, zeta, 50_000, prediction);
                assert!(grows > 1e3, "e = {e}, prediction {prediction}: grows above it");
            }
        }
        let zeta = damping_ratio(0.01);
        let c_min = collision_time(zeta) / max_stable_step(1.0, zeta, PREDICTED);
        assert!((9.9..10.0).contains(&c_min), "e = 0.01 needs c >= {c_min}");
        let half_step = max_stable_step(1.0, zeta, HALF_STEP);
        assert!((0.94..0.945).contains(&half_step), "the half step takes w = {half_step}");
    }

    /// The highest mode of a close-packed cluster is a pair's with omega0 and zeta twice as
    /// large: at e = 0.01 it bounds the step to 0.27 of one pair's limit with the prediction,
    /// to 0.30 of it (1.89 times the predicted bound) with the half step. tests/engine.rs checks
    /// it on a block of spheres in the engine.
    #[test]
    fn a_close_packed_cluster_takes_about_a_quarter_of_the_pairs_step_with_the_prediction() {
        assert_eq!(CLOSE_PACKED_MODE_FACTOR, 4.0);
        let zeta = damping_ratio(0.01);
        let ratio = |p: f64| cluster_stable_step(1.0, zeta, p) / max_stable_step(1.0, zeta, p);
        assert!((0.26..0.27).contains(&ratio(PREDICTED)), "{}", ratio(PREDICTED));
        assert!((0.29..0.30).contains(&ratio(HALF_STEP)), "{}", ratio(HALF_STEP));
        let gain = cluster_stable_step(1.0, zeta, HALF_STEP) / cluster_stable_step(1.0, zeta, PREDICTED);
        assert!((1.88..1.89).contains(&gain), "{gain}");
    }

    /// The damping ratio of restitution `e` (Eq 27).
    fn damping_ratio(e: f64) -> f64 {
        -e.ln() / (std::f64::consts::PI.powi(2) + e.ln().powi(2)).sqrt()
    }

    /// The collision time of the unit oscillator (omega0 = 1) of damping ratio `zeta` (Eq 24).
    fn collision_time(zeta: f64) -> f64 {
        std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()
    }

    #[test]
    fn the_scheme_restitution_tends_to_e_and_departs_from_it_near_the_stability_limit() {
        for e in [0.01f64, 0.5, 0.9] {
            let zeta = damping_ratio(e);
            let tc = collision_time(zeta);
            let at = |c: f64| mean_restitution_at_step(tc / c, zeta, PREDICTED);
            assert!((at(2000.0) - e).abs() < 0.002 * e.max(0.1), "e = {e}: {} at c = 2000", at(2000.0));
            // First order in dt at worst: the error shrinks with c.
            assert!((at(100.0) - e).abs() < (at(30.0) - e).abs(), "e = {e}");
        }
        let zeta = damping_ratio(0.01);
        let tc = collision_time(zeta);
        let near_limit = mean_restitution_at_step(tc / 10.0, zeta, PREDICTED);
        assert!(near_limit > 0.3, "e = 0.01 at c = 10 rebounds at {near_limit}");
        let at_20 = mean_restitution_at_step(tc / 20.0, zeta, PREDICTED);
        assert!((0.0100..0.0106).contains(&at_20), "e = 0.01 at c = 20: {at_20}");
        // The half step's lag damps more: 8 % low at c = 400; at c = 20 the contact all but
        // sticks, at c = 10 it does not leave within 100,000 steps.
        let half = |c: f64| mean_restitution_at_step(tc / c, zeta, HALF_STEP);
        assert_eq!(half(10.0), 0.0);
        assert!((half(2000.0) - 0.01).abs() < 0.0005, "{}", half(2000.0));
        assert!((0.009..0.0095).contains(&half(400.0)), "{}", half(400.0));
        assert!(half(20.0) < 0.001, "{}", half(20.0));
    }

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
