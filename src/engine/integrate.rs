//! Velocity Verlet (kick-drift, forces, kick), as MercuryDPM and LAMMPS' nve/sphere, with one
//! change: velocity-dependent forces (contact damping, drag) see the end-of-step velocity
//! predicted from the last force, v(t + dt/2) + f(t)/m dt/2, instead of the half-step velocity
//! itself (the lambda = 1/2 predictor of Groot and Warren, 1997). With the half-step velocity the
//! damping lags by dt/2, which at e = 0.01 and dt = t_c / 400 makes the restitution 9 % low;
//! with the prediction it is within 1 % (tests/contact_dynamics.rs).

use super::domain::Domain;
use super::state::State;
use glam::DVec3;
use rayon::prelude::*;

/// First half kick and drift (v += f/m dt/2, x += v dt), the predicted end-of-step velocity,
/// and, in the same pass, the forces that need no neighbour (body, drag, walls) into `force`,
/// where the pair forces are then added. Returns the two largest squared displacements [m^2]
/// from `reference`, the positions of the last neighbour-list build, largest first.
pub fn kick_drift(state: &mut State, domain: &Domain, dt: f64, reference: &[DVec3]) -> (f64, f64) {
    let State {
        position,
        velocity,
        predicted_velocity,
        force,
        inv_mass,
        body_force,
        drag,
        radius,
        wall_stiffness,
        wall_damping,
        ..
    } = state;
    position
        .par_iter_mut()
        .zip(velocity.par_iter_mut())
        .zip(predicted_velocity.par_iter_mut())
        .zip(force.par_iter_mut())
        .enumerate()
        .with_min_len(2048)
        .map(|(i, (((x, v), vp), f))| {
            let half_kick = *f * (0.5 * dt * inv_mass[i]);
            *v += half_kick;
            *vp = *v + half_kick;
            *x = domain.wrap(*x + *v * dt);
            *f = own_force(domain, *x, *vp, body_force[i], drag[i], radius[i], wall_stiffness[i], wall_damping[i]);
            (reference.get(i).map_or(f64::INFINITY, |r| x.distance_squared(*r)), 0.0)
        })
        .reduce(|| (0.0, 0.0), two_largest)
}

/// The two largest of two pairs, each ordered largest first: associative and commutative, so
/// the result does not depend on how the threads split the particles.
fn two_largest(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0.max(b.0), a.0.min(b.0).max(a.1.max(b.1)))
}

/// Body, drag and wall forces on one particle [N].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn own_force(domain: &Domain, x: DVec3, v: DVec3, body: f64, drag: f64, r: f64, k: f64, g: f64) -> DVec3 {
    DVec3::new(0.0, 0.0, body) - drag * v + domain.wall_force(x, v, r, k, g)
}

/// Sets `force` to the body, drag and wall forces at the present state (the start of a run).
pub fn own_forces(state: &mut State, domain: &Domain) {
    for i in 0..state.len() {
        state.force[i] = own_force(
            domain,
            state.position[i],
            state.predicted_velocity[i],
            state.body_force[i],
            state.drag[i],
            state.radius[i],
            state.wall_stiffness[i],
            state.wall_damping[i],
        );
    }
}

/// Second half kick: v += f/m dt/2.
pub fn kick(state: &mut State, dt: f64) {
    let State { velocity, force, inv_mass, .. } = state;
    velocity.par_iter_mut().zip(force.par_iter().zip(inv_mass.par_iter())).with_min_len(2048).for_each(
        |(v, (f, im))| {
            *v += *f * (0.5 * dt * im);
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
