//! Velocity Verlet (kick-drift, forces, kick), as MercuryDPM and LAMMPS' nve/sphere, with one
//! change: velocity-dependent forces (contact damping, drag) see the end-of-step velocity
//! predicted from the last force, v(t + dt/2) + f(t)/m dt/2, instead of the half-step velocity
//! itself (the lambda = 1/2 predictor of Groot and Warren, 1997). With the half-step velocity the
//! damping lags by dt/2, which at e = 0.01 and dt = t_c / 400 makes the restitution 9 % low;
//! with the prediction it is within 1 % (tests/contact_dynamics.rs).

use super::domain::Domain;
use super::state::State;
use rayon::prelude::*;

/// First half kick and drift: v += f/m dt/2, x += v dt; and the predicted end-of-step velocity.
pub fn kick_drift(state: &mut State, domain: &Domain, dt: f64) {
    let State { position, velocity, predicted_velocity, force, inv_mass, .. } = state;
    position
        .par_iter_mut()
        .zip(velocity.par_iter_mut())
        .zip(predicted_velocity.par_iter_mut())
        .zip(force.par_iter().zip(inv_mass.par_iter()))
        .with_min_len(2048)
        .for_each(|(((x, v), vp), (f, im))| {
            let half_kick = *f * (0.5 * dt * im);
            *v += half_kick;
            *vp = *v + half_kick;
            *x = domain.wrap(*x + *v * dt);
        });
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
