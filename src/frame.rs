//! A snapshot of the simulation in particle-id order: what a live run hands to its
//! observers and what a recording gives back, so every analysis works on both alike.

/// Per-particle data that does not change during a run, indexed by particle id.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Particles {
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Material index into the scene's materials.
    pub material: Vec<u16>,
    /// Mass [kg].
    pub mass: Vec<f64>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.radius.len()
    }

    pub fn is_empty(&self) -> bool {
        self.radius.is_empty()
    }
}

/// One interacting pair: in contact, or within the adhesion cutoff.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub a: u32,
    pub b: u32,
    /// Surface gap [m]; negative is an overlap.
    pub gap: f64,
    /// Spring-dashpot force [N], repulsion positive; zero outside contact.
    pub normal_force: f64,
    /// Applied adhesive force [N], attraction positive.
    pub adhesion: f64,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    pub step: u64,
    /// Simulated time [s].
    pub time: f64,
    /// Centres [m], by particle id.
    pub position: Vec<[f64; 3]>,
    /// Velocities [m/s].
    pub velocity: Vec<[f64; 3]>,
    /// Forces of the last evaluation [N]; with positions and velocities they make the
    /// frame a complete restart point for velocity Verlet.
    pub force: Vec<[f64; 3]>,
    pub contacts: Vec<Contact>,
}

impl Frame {
    pub fn kinetic_energy(&self, particles: &Particles) -> f64 {
        self.velocity
            .iter()
            .zip(&particles.mass)
            .map(|(v, m)| 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
            .sum()
    }

    pub fn max_speed(&self) -> f64 {
        self.velocity.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0, f64::max)
    }
}
