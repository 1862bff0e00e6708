//! Electrostatic double-layer repulsion at constant surface potential (Eq 7-9, 11).

use super::GapLaw;
use super::constants::VACUUM_PERMITTIVITY;

/// Thickness of the fixed (Stern) layer subtracted from the gap, D = d - 0.25 nm [m] (Eq 9).
pub const FIXED_LAYER_THICKNESS: f64 = 0.25e-9;

/// Double-layer interaction of two spheres in the Derjaguin approximation (Eq 8):
///
/// F_EDL = 4 pi a eps eps_0 kappa psi_1 psi_2 exp(-kappa D),  U = F_EDL / kappa,
///
/// with a = R_c1 R_c2 / (R_c1 + R_c2) from the contact radii (Eq 11), D = d - 0.25 nm (Eq 9)
/// and psi_0^2 read as psi_1 psi_2 for unlike surfaces (PHYSICS.md item 5).
/// Positive force means repulsion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleLayer {
    /// 4 pi a eps eps_0 psi_1 psi_2 [J]: the energy at D = 0.
    pub energy_scale: f64,
    /// Debye parameter kappa [1/m].
    pub kappa: f64,
}

impl DoubleLayer {
    /// The law for contact radii `r1`, `r2` [m], solution permittivity `eps` [-], Debye
    /// parameter `kappa` [1/m] and surface potentials `psi1`, `psi2` [V].
    pub fn new(r1: f64, r2: f64, eps: f64, kappa: f64, psi1: f64, psi2: f64) -> Self {
        let a = r1 * r2 / (r1 + r2);
        Self::with_radius(a, eps, kappa, psi1, psi2)
    }

    /// The law between a sphere of contact radius `r` [m] and a flat wall: Eq 8's Derjaguin
    /// radius a = R1 R2 / (R1 + R2) in the limit R2 -> infinity, a = R.
    pub fn sphere_plane(r: f64, eps: f64, kappa: f64, psi1: f64, psi2: f64) -> Self {
        Self::with_radius(r, eps, kappa, psi1, psi2)
    }

    fn with_radius(a: f64, eps: f64, kappa: f64, psi1: f64, psi2: f64) -> Self {
        DoubleLayer { energy_scale: 4.0 * std::f64::consts::PI * a * eps * VACUUM_PERMITTIVITY * psi1 * psi2, kappa }
    }
}

/// Debye lengths beyond which the law is taken as zero: exp(-60) = 8.8e-27 of its value at
/// D = 0, below 1e-20 of the van der Waals force at that gap (19 nm in pore solution) for every
/// pair of the paper's materials and radii (tested), so far below the last bit of the net force.
/// Most gaps between contact and the adhesion cutoff are beyond it, and there the force loop
/// saves one of the law's three exponentials.
pub const NEGLIGIBLE_DECAY: f64 = 60.0;

impl GapLaw for DoubleLayer {
    fn energy(&self, gap: f64) -> f64 {
        let decay = self.kappa * (gap - FIXED_LAYER_THICKNESS);
        if decay > NEGLIGIBLE_DECAY { 0.0 } else { self.energy_scale * (-decay).exp() }
    }

    fn force(&self, gap: f64) -> f64 {
        self.kappa * self.energy(gap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::testing::{assert_force_is_minus_energy_gradient, gaps_nm_0_05_to_100};
    use approx::assert_relative_eq;

    #[test]
    fn force_is_minus_energy_gradient() {
        let law = DoubleLayer::new(0.08e-6, 0.5e-6, 60.35, 3.127e9, 0.049, 0.015);
        assert_force_is_minus_energy_gradient(&law, &gaps_nm_0_05_to_100(), "double layer");
    }

    #[test]
    fn decays_by_e_over_one_debye_length() {
        let law = DoubleLayer::new(0.1e-6, 0.1e-6, 60.35, 3.127e9, 0.049, 0.049);
        let ratio = law.force(1e-9) / law.force(1e-9 + 1.0 / 3.127e9);
        assert_relative_eq!(ratio, std::f64::consts::E, max_relative = 1e-12);
    }
}
