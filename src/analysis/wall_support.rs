//! How much of a bed's weight the side walls hold up by friction: the Janssen effect of a
//! narrow box (H. A. Janssen, Z. Ver. Dtsch. Ing. 39, 1045, 1895; Sperl, Granular Matter 8,
//! 59, 2006). A frictional bed presses sideways on the walls, the walls' friction carries
//! part of its weight, and below a depth of about the box's width over 4 mu_w K (K the ratio
//! of horizontal to vertical stress, about 0.5) they carry all that is added. A box a few
//! widths deep with frictional walls then loads its lower levels less than a wide bed or the
//! bulk would, which matters where the load is what folds an adhesive network.
//!
//! The force is read from the recorded wall histories: a contact's tangential force on the
//! particle is F_t = -k_t xi - gamma_t w (src/physics/friction.rs), and at rest, w = 0, it is
//! the spring's -k_t xi, with xi the recorded history (reset onto the Coulomb limit where the
//! contact slides) and k_t the walls' `tangential_stiffness_ratio` times the wall contact's
//! normal stiffness. In a bed still settling the dashpot's part is left out; the report is
//! the spring's.

use crate::frame::{Frame, Particles};
use crate::model::Model;
use serde::Serialize;

/// The side walls' share of the weight of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WallSupport {
    /// The weight of all particles less buoyancy [N].
    pub weight_n: f64,
    /// The upward force of the side walls' tangential springs on the particles [N]: the
    /// weight they hold up.
    pub side_walls_n: f64,
    /// The side-wall contacts with a history.
    pub side_contacts: usize,
    /// Whether the walls attract the particles (`walls.material`): the floor's adhesion then
    /// pulls the bed down, the walls' friction can push it up by more than its weight, and the
    /// share is no longer of the weight alone.
    pub walls_attract: bool,
}

impl WallSupport {
    /// The side walls' part of the weight [ratio].
    pub fn share(&self) -> f64 {
        self.side_walls_n / self.weight_n
    }

    /// One line for the text reports.
    pub fn line(&self, indent: &str) -> String {
        let note =
            if self.walls_attract { "; the walls attract, and the floor's adhesion pulls against it" } else { "" };
        format!(
            "{indent}side walls hold {:.1} % of the weight by friction ({:.4e} of {:.4e} N, {} contacts{note})",
            100.0 * self.share(),
            self.side_walls_n,
            self.weight_n,
            self.side_contacts
        )
    }
}

/// The side walls' support in `frame`, in a scene with sliding friction at the walls; `None`
/// otherwise.
pub fn wall_support(frame: &Frame, particles: &Particles, model: &Model) -> Option<WallSupport> {
    let law = model.tangential.as_ref().filter(|law| law.walls.sliding > 0.0)?;
    let body = |i: usize| model.body_force(particles.material[i] as usize, particles.radius[i]);
    let weight_n = -(0..particles.len()).map(body).sum::<f64>();
    let (mut side_walls_n, mut side_contacts) = (0.0, 0);
    for w in frame.wall_histories.iter().filter(|w| w.wall != 0) {
        let i = w.particle as usize;
        let (m, r) = (particles.material[i] as usize, particles.radius[i]);
        let kn = model.wall_contact(m, r).ok()?.stiffness;
        side_walls_n -= law.tangential_stiffness_ratio * kn * w.history.tangential.z;
        side_contacts += 1;
    }
    let walls_attract = model.wall_material.is_some() && model.terms.any();
    Some(WallSupport { weight_n, side_walls_n, side_contacts, walls_attract })
}
