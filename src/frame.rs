//! A snapshot of the simulation in particle-id order: what a live run hands to its
//! observers and what a recording gives back, so every analysis works on both alike.

pub use crate::engine::history::History;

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

/// The tangential state of one contact of [`Frame::contacts`], seen from its particle `a`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactFriction {
    pub history: History,
    /// Tangential force on `a` [N].
    pub tangential_force: [f64; 3],
    /// Rolling resistance torque on `a` [N m].
    pub rolling_torque: [f64; 3],
    /// Twisting torque on `a` about the normal from `a` to `b` [N m].
    pub twisting_torque: f64,
    /// The Coulomb limit mu_s F_c of the tangential force [N].
    pub limit: f64,
    /// Whether the tangential force is at its Coulomb limit.
    pub sliding: bool,
}

/// The history of a particle's contact with a wall (0 the floor, then x = 0, x = L, y = 0, y = L).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WallHistory {
    pub particle: u32,
    pub wall: u8,
    pub history: History,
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
    /// Angular velocities [rad/s] and torques of the last evaluation [N m], by particle id;
    /// empty in scenes without tangential mechanics.
    pub angular_velocity: Vec<[f64; 3]>,
    pub torque: Vec<[f64; 3]>,
    /// The tangential state of each contact, in the order of `contacts`; empty without
    /// tangential mechanics.
    pub friction: Vec<ContactFriction>,
    /// The wall contacts' histories, by particle id then wall.
    pub wall_histories: Vec<WallHistory>,
}

impl Frame {
    pub fn kinetic_energy(&self, particles: &Particles) -> f64 {
        self.velocity
            .iter()
            .zip(&particles.mass)
            .map(|(v, m)| 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
            .sum()
    }

    /// The spins' kinetic energy sum I |omega|^2 / 2 with I = 2/5 m R^2 [J], the masses those
    /// of [`Frame::kinetic_energy`]; `None` in scenes without tangential mechanics.
    pub fn rotational_kinetic_energy(&self, particles: &Particles) -> Option<f64> {
        if self.angular_velocity.is_empty() {
            return None;
        }
        let spins = self.angular_velocity.iter().zip(particles.mass.iter().zip(&particles.radius));
        let inertia = crate::physics::friction::sphere_inertia;
        Some(spins.map(|(w, (m, r))| 0.5 * inertia(*m, *r) * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2])).sum())
    }

    pub fn max_speed(&self) -> f64 {
        self.velocity.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0, f64::max)
    }
}
