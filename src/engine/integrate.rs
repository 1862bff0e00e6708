//! Velocity Verlet (kick-drift, forces, kick), as MercuryDPM and LAMMPS' nve/sphere.
//! Velocity-dependent forces (damping, drag) see the half-step velocity.

use super::domain::Domain;
use super::state::State;
use rayon::prelude::*;

/// First half kick and drift: v += f/m dt/2, x += v dt.
pub fn kick_drift(state: &mut State, domain: &Domain, dt: f64) {
    let State { position, velocity, force, inv_mass, .. } = state;
    position
        .par_iter_mut()
        .zip(velocity.par_iter_mut())
        .zip(force.par_iter().zip(inv_mass.par_iter()))
        .with_min_len(2048)
        .for_each(|((x, v), (f, im))| {
            *v += *f * (0.5 * dt * im);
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
