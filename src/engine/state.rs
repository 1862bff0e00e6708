//! Particle state as a structure of arrays, in the memory order the neighbour search chose.

use super::history::History;
use crate::model::Model;
use crate::physics::adhesion::Adhesion;
use crate::physics::friction::rotational_drag_coefficient;
use crate::physics::van_der_waals::SpherePlane;
use crate::scene::insertion::Seeded;
use glam::{DVec3, DVec4};

/// Bytes held by a vector.
fn b<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

/// The walls a particle can touch, in the order of [`Rotation::walls`]: the floor, then the
/// sides at x = 0, x = L, y = 0, y = L.
pub const WALLS: usize = 5;

/// The rotational state of the particles of a scene with tangential mechanics; scenes without
/// them hold none, and their particles do not turn.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Rotation {
    /// Angular velocity [rad/s].
    pub omega: Vec<DVec3>,
    /// The angular velocity the step will end with, predicted from the last torque as the
    /// translational one is (`Kinematics::predicted_velocity`) [rad/s]: the dashpots of the
    /// tangential mechanics and the rotational drag see it.
    pub predicted: Vec<DVec3>,
    /// Torque of the last evaluation [N m].
    pub torque: Vec<DVec3>,
    /// 1 / moment of inertia, 1 / (2/5 m R^2) with the inertial mass [1/(kg m^2)].
    pub inv_inertia: Vec<f64>,
    /// Rotational Stokes drag coefficient 8 pi eta R^3 [N m s]; zero without it.
    pub drag: Vec<f64>,
    /// The histories of each particle's contacts with the walls ([`WALLS`]).
    pub walls: Vec<[History; WALLS]>,
    /// The walls whose histories the particle may hold, a bit per wall (bit w for
    /// `walls[_][w]`): set where it touches one, cleared with the history, so that only those
    /// are cleared when it leaves.
    pub held_walls: Vec<u8>,
}

impl Rotation {
    fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            *v = order.iter().map(|&o| v[o as usize]).collect();
        }
        apply(&mut self.omega, order);
        apply(&mut self.predicted, order);
        apply(&mut self.torque, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.drag, order);
        apply(&mut self.walls, order);
        apply(&mut self.held_walls, order);
    }

    fn bytes(&self) -> usize {
        b(&self.omega)
            + b(&self.predicted)
            + b(&self.torque)
            + b(&self.inv_inertia)
            + b(&self.drag)
            + b(&self.walls)
            + b(&self.held_walls)
    }

    /// Rotational kinetic energy sum I omega^2 / 2 [J].
    pub fn kinetic_energy(&self) -> f64 {
        self.omega.iter().zip(&self.inv_inertia).map(|(w, ii)| 0.5 * w.length_squared() / ii).sum()
    }
}

/// A particle's position and predicted velocity, each padded to four lanes, so that the pair
/// kernel loads each with one aligned vector load and the pair's two particles cost two cache
/// lines.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
pub struct Kinematics {
    /// Centre [m], then the radius [m].
    pub position: [f64; 4],
    /// The velocity the step will end with, predicted from the last force (v + f/m dt/2 after
    /// the first kick) [m/s]; damping and drag use it (see `integrate`). Then the material
    /// index (exact as an f64): the adhesion law between contact and cutoff takes both
    /// materials from the two records the pair kernel has just loaded.
    pub predicted_velocity: [f64; 4],
}

impl Kinematics {
    pub fn new(position: DVec3, radius: f64, material: u16, predicted_velocity: DVec3) -> Self {
        let p = position;
        let v = predicted_velocity;
        Kinematics { position: [p.x, p.y, p.z, radius], predicted_velocity: [v.x, v.y, v.z, f64::from(material)] }
    }

    /// Radius [m].
    #[inline(always)]
    pub fn radius(&self) -> f64 {
        self.position[3]
    }

    /// Material index.
    #[inline(always)]
    pub fn material(&self) -> usize {
        let m = self.predicted_velocity[3];
        debug_assert!(m == m.trunc() && (0.0..65536.0).contains(&m));
        // SAFETY: the lane holds a u16 converted exactly ([`Kinematics::new`]). The saturating
        // `as` conversion took 16 instructions a call (cachegrind), twice per evaluation of the
        // adhesion law between contact and cutoff.
        unsafe { m.to_int_unchecked::<u32>() as usize }
    }

    /// Element by element: a whole record built on the stack and copied would be read back
    /// in wider pieces than it was written, which the store buffer cannot forward.
    #[inline(always)]
    pub fn set(&mut self, position: DVec3, predicted_velocity: DVec3) {
        (self.position[0], self.position[1], self.position[2]) = (position.x, position.y, position.z);
        let v = &mut self.predicted_velocity;
        (v[0], v[1], v[2]) = (predicted_velocity.x, predicted_velocity.y, predicted_velocity.z);
    }

    /// Centre [m].
    #[inline(always)]
    pub fn position(&self) -> DVec3 {
        DVec3::new(self.position[0], self.position[1], self.position[2])
    }

    #[inline(always)]
    pub fn predicted_velocity(&self) -> DVec3 {
        DVec3::new(self.predicted_velocity[0], self.predicted_velocity[1], self.predicted_velocity[2])
    }
}

#[derive(Debug, Clone, Default)]
pub struct State {
    /// Stable particle id (the insertion order); the arrays themselves are reordered.
    pub id: Vec<u32>,
    /// Velocity [m/s].
    pub velocity: Vec<DVec3>,
    /// Position and predicted velocity, in one cache line: what the pair forces read of each
    /// particle. The position is held only here ([`State::position`]).
    pub kinematics: Vec<Kinematics>,
    /// Total force of the last evaluation [N], then 0: padded so that the pair kernel adds a
    /// pair's force to a particle with one vector addition.
    pub force: Vec<DVec4>,
    /// Radius [m].
    pub radius: Vec<f64>,
    pub material: Vec<u16>,
    /// 1 / inertial mass (true mass times `time.mass_scale`) [1/kg].
    pub inv_mass: Vec<f64>,
    /// Stokes drag coefficient 6 pi eta R [kg/s], zero with drag off.
    pub drag: Vec<f64>,
    /// Weight less buoyancy along z [N] (negative: downwards).
    pub body_force: Vec<f64>,
    /// Wall contact stiffness [N/m] and damping [kg/s].
    pub wall_stiffness: Vec<f64>,
    pub wall_damping: Vec<f64>,
    /// Each particle's adhesion to the walls, in scenes whose walls attract (`walls.material`);
    /// empty in the others.
    pub wall_adhesion: Vec<Adhesion<SpherePlane>>,
    /// Spins, torques and wall histories, in scenes with tangential mechanics.
    pub rotation: Option<Rotation>,
}

impl State {
    /// Particles at rest at their seeded positions.
    pub fn new(model: &Model, particles: &[Seeded]) -> Result<State, crate::physics::pair::NoStiffness> {
        let mut s = State::default();
        for (id, p) in particles.iter().enumerate() {
            let wall = model.wall_contact(p.material, p.radius)?;
            s.id.push(id as u32);
            s.velocity.push(DVec3::from_array(p.velocity));
            s.kinematics.push(Kinematics::new(
                DVec3::from_array(p.position),
                p.radius,
                p.material as u16,
                DVec3::from_array(p.velocity),
            ));
            s.force.push(DVec4::ZERO);
            s.radius.push(p.radius);
            s.material.push(p.material as u16);
            s.inv_mass.push(1.0 / model.inertial_mass(p.material, p.radius));
            s.drag.push(if model.drag {
                crate::physics::drag::stokes_coefficient(model.fluid.viscosity, p.radius)
            } else {
                0.0
            });
            s.body_force.push(model.body_force(p.material, p.radius));
            s.wall_stiffness.push(wall.stiffness);
            s.wall_damping.push(wall.damping);
            s.wall_adhesion.extend(model.wall_adhesion(p.material, p.radius));
            if let Some(law) = &model.tangential {
                let r = s.rotation.get_or_insert_with(Rotation::default);
                r.omega.push(DVec3::ZERO);
                r.predicted.push(DVec3::ZERO);
                r.torque.push(DVec3::ZERO);
                r.inv_inertia.push(1.0 / model.inertia(p.material, p.radius));
                r.drag.push(if law.rotational_drag {
                    rotational_drag_coefficient(model.fluid.viscosity, p.radius)
                } else {
                    0.0
                });
                r.walls.push([History::default(); WALLS]);
                r.held_walls.push(0);
            }
        }
        Ok(s)
    }

    /// Centre of particle `i` [m].
    #[inline(always)]
    pub fn position(&self, i: usize) -> DVec3 {
        self.kinematics[i].position()
    }

    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Reorders every array by `order` (new index -> old index).
    pub fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            *v = order.iter().map(|&o| v[o as usize]).collect();
        }
        apply(&mut self.id, order);
        apply(&mut self.velocity, order);
        apply(&mut self.kinematics, order);
        apply(&mut self.force, order);
        apply(&mut self.radius, order);
        apply(&mut self.material, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.drag, order);
        apply(&mut self.body_force, order);
        apply(&mut self.wall_stiffness, order);
        apply(&mut self.wall_damping, order);
        if !self.wall_adhesion.is_empty() {
            apply(&mut self.wall_adhesion, order);
        }
        if let Some(r) = &mut self.rotation {
            r.permute(order);
        }
    }

    /// Bytes held by the arrays.
    pub fn bytes(&self) -> usize {
        b(&self.id)
            + b(&self.velocity)
            + b(&self.kinematics)
            + b(&self.force)
            + b(&self.radius)
            + b(&self.material)
            + b(&self.inv_mass)
            + b(&self.drag)
            + b(&self.body_force)
            + b(&self.wall_stiffness)
            + b(&self.wall_damping)
            + b(&self.wall_adhesion)
            + self.rotation.as_ref().map_or(0, Rotation::bytes)
    }

    /// Kinetic energy sum m v^2 / 2 [J].
    pub fn kinetic_energy(&self) -> f64 {
        self.velocity.iter().zip(&self.inv_mass).map(|(v, im)| 0.5 * v.length_squared() / im).sum()
    }

    /// Largest speed [m/s].
    pub fn max_speed(&self) -> f64 {
        self.velocity.iter().map(|v| v.length_squared()).fold(0.0, f64::max).sqrt()
    }
}
