//! The analysis of one frame as one object: what `cemdem run` prints at its end and what
//! `cemdem replay` prints for a recorded frame, from the same code.

use super::packing::{Footprint, Level, Measure, Slabs, profile_by};
use super::structure::{Structure, analyse};
use super::wall_support::{WallSupport, wall_support};
use crate::frame::{Frame, Particles};
use crate::model::Model;
use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub frame: u64,
    pub step: u64,
    pub sim_time_s: f64,
    pub particles: usize,
    /// Box footprint the slab volumes use [m^2].
    pub area_m2: f64,
    /// Translational [J].
    pub kinetic_energy_j: f64,
    /// Of the spins [J], in scenes with tangential mechanics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotational_kinetic_energy_j: Option<f64>,
    pub max_speed_m_per_s: f64,
    pub levels: Vec<Level>,
    pub mean_coordination: f64,
    pub clusters: usize,
    pub structure: Structure,
    /// What the side walls hold up by friction, where the walls have it and the scene's model
    /// was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_support: Option<WallSupport>,
}

/// The height range of the profile: from the floor to the top of the highest particle [m].
pub fn default_range(frame: &Frame, particles: &Particles) -> (f64, f64) {
    let top = frame.position.iter().zip(&particles.radius).map(|(p, r)| p[2] + r).fold(0.0, f64::max);
    (0.0, top)
}

pub struct Options {
    pub levels: usize,
    pub z_min: Option<f64>,
    pub z_max: Option<f64>,
    pub measure: Measure,
}

pub fn report(
    index: u64,
    frame: &Frame,
    particles: &Particles,
    materials: usize,
    footprint: Footprint,
    opts: &Options,
    model: Option<&Model>,
) -> Report {
    let (lo, hi) = default_range(frame, particles);
    let (z0, z1) = (opts.z_min.unwrap_or(lo), opts.z_max.unwrap_or(hi));
    let structure = analyse(frame, particles);
    Report {
        frame: index,
        step: frame.step,
        sim_time_s: frame.time,
        particles: particles.len(),
        area_m2: footprint.area,
        kinetic_energy_j: frame.kinetic_energy(particles),
        rotational_kinetic_energy_j: frame.rotational_kinetic_energy(particles),
        max_speed_m_per_s: frame.max_speed(),
        levels: if z1 > z0 {
            profile_by(opts.measure, frame, particles, materials, footprint, Slabs::new(z0, z1, opts.levels))
        } else {
            Vec::new()
        },
        mean_coordination: structure.mean_coordination,
        clusters: structure.clusters,
        structure,
        wall_support: model.and_then(|m| wall_support(frame, particles, m)),
    }
}

/// The packing profile as an aligned table, one level per line.
pub fn levels_table(levels: &[Level], indent: &str) -> String {
    levels
        .iter()
        .enumerate()
        .map(|(k, l)| {
            format!(
                "{indent}{:>2}  z {:>9.3} - {:>9.3} um  phi = {:.4}  ({} particles)\n",
                k + 1,
                l.z_min_m * 1e6,
                l.z_max_m * 1e6,
                l.packing_density,
                l.particles
            )
        })
        .collect()
}
