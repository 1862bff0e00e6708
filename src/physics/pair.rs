//! Interaction laws composed per pair of materials, as MercuryDPM composes a contact law
//! from a normal part and an adhesive part: the surface forces a scene switches on (Eq 3-12),
//! and the contact's stiffness and damping rules (Eq 26, 27).

use super::adhesion::SurfaceForces;
use super::contact::{SpringDashpot, damping_for_restitution, stiffness_for_quarter_radius_overlap};
use super::double_layer::DoubleLayer;
use super::material::{Fluid, Material, hamaker_constant};
use super::van_der_waals::{SpherePlane, VanDerWaals};

/// Surface forces act at the contact radius R_c = R / 10 of each particle (Eq 11).
pub const CONTACT_RADIUS_FRACTION: f64 = 0.1;

/// Which surface-force terms a scene applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SurfaceTerms {
    pub van_der_waals: bool,
    pub double_layer: bool,
}

impl SurfaceTerms {
    pub const ALL: SurfaceTerms = SurfaceTerms { van_der_waals: true, double_layer: true };
    pub const NONE: SurfaceTerms = SurfaceTerms { van_der_waals: false, double_layer: false };

    pub fn any(&self) -> bool {
        self.van_der_waals || self.double_layer
    }
}

/// Properties of a pair of materials across the pore solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialPair {
    /// Hamaker constant A(1-3-2) [J] (Eq 3).
    pub hamaker: f64,
    /// Debye parameter kappa [1/m].
    pub kappa: f64,
    /// psi_1 psi_2 [V^2] (Eq 8).
    pub potential_product: f64,
    /// Relative permittivity of the solution [-].
    pub fluid_permittivity: f64,
}

impl MaterialPair {
    pub fn new(m1: &Material, m2: &Material, fluid: &Fluid) -> Self {
        MaterialPair {
            hamaker: hamaker_constant(m1, m2, fluid),
            kappa: fluid.debye_parameter(),
            potential_product: m1.surface_potential * m2.surface_potential,
            fluid_permittivity: fluid.permittivity,
        }
    }

    /// The bare surface forces (Eq 12) between particles of radii `r1`, `r2` [m].
    pub fn surface_forces(&self, r1: f64, r2: f64, terms: SurfaceTerms) -> SurfaceForces {
        let (rc1, rc2) = (r1 * CONTACT_RADIUS_FRACTION, r2 * CONTACT_RADIUS_FRACTION);
        SurfaceForces {
            van_der_waals: terms.van_der_waals.then_some(VanDerWaals { hamaker: self.hamaker, r1: rc1, r2: rc2 }),
            double_layer: terms.double_layer.then(|| DoubleLayer {
                energy_scale: DoubleLayer::new(rc1, rc2, self.fluid_permittivity, self.kappa, 1.0, 1.0).energy_scale
                    * self.potential_product,
                kappa: self.kappa,
            }),
        }
    }

    /// The bare surface forces between a particle of radius `r` [m] and a flat wall of the
    /// pair's other material: the limit of [`MaterialPair::surface_forces`] for a second
    /// sphere of infinite radius, the particle's surface forces acting at its contact radius.
    pub fn plane_forces(&self, r: f64, terms: SurfaceTerms) -> SurfaceForces<SpherePlane> {
        let rc = r * CONTACT_RADIUS_FRACTION;
        SurfaceForces {
            van_der_waals: terms.van_der_waals.then_some(SpherePlane { hamaker: self.hamaker, r: rc }),
            double_layer: terms.double_layer.then(|| DoubleLayer {
                energy_scale: DoubleLayer::sphere_plane(rc, self.fluid_permittivity, self.kappa, 1.0, 1.0).energy_scale
                    * self.potential_product,
                kappa: self.kappa,
            }),
        }
    }
}

/// How each contact gets its stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StiffnessRule {
    /// Eq 26, k = 4 F_adh(0) / R_min, from the full law of the two materials (both terms),
    /// whichever terms the scene applies: a run without adhesion keeps the stiffness of the
    /// run with it and differs only in the force (PHYSICS.md item 10). Where F_adh(0) <= 0
    /// (double layer stronger than van der Waals at contact), van der Waals alone sets it:
    /// k = 4 F_vdW(0) / R_min, the stiffness the attraction alone would need. Where the
    /// scene applies more attraction at contact than the full law has (van der Waals without
    /// the double layer), that attraction sets it, so that no applied adhesion holds a
    /// contact deeper than Eq 25's R_min / 4: with the full law's stiffness such a scene
    /// rested at up to 0.44 R_min and its impacts passed the watchdog's 0.5 (the fuzz
    /// campaign, BENCHMARKS.md).
    QuarterRadiusOverlap,
    /// One stiffness k [N/m] for every contact.
    Constant(f64),
}

/// How each contact gets its damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DampingRule {
    /// Damping for a normal coefficient of restitution e (corrected Eq 27).
    Restitution(f64),
    /// One damping coefficient gamma [kg/s] for every contact.
    Constant(f64),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRules {
    pub stiffness: StiffnessRule,
    pub damping: DampingRule,
}

/// Why a contact could not be given a stiffness.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "Eq 26 gives no stiffness for {between}: the Hamaker constant {hamaker:e} J is not attractive; set contact.stiffness_n_per_m"
)]
pub struct NoStiffness {
    /// What touches: the two radii, or a radius and a wall.
    pub between: String,
    pub hamaker: f64,
}

impl ContactRules {
    /// The spring-dashpot between particles of radii `r1`, `r2` [m] and effective mass `m_eff`
    /// [kg], in a scene that applies the surface forces `applied`.
    pub fn contact(
        &self,
        pair: &MaterialPair,
        r1: f64,
        r2: f64,
        m_eff: f64,
        applied: SurfaceTerms,
    ) -> Result<SpringDashpot, NoStiffness> {
        let at = |terms| pair.surface_forces(r1, r2, terms).adhesion(0.0);
        self.spring(at, r1.min(r2), m_eff, applied)
            .ok_or_else(|| NoStiffness { between: format!("radii {r1:e} m and {r2:e} m"), hamaker: pair.hamaker })
    }

    /// The spring-dashpot of a particle of radius `r` [m] and mass `mass` [kg] on a wall that
    /// attracts it, the pair's other material being the wall's: Eq 26 from the sphere-plane
    /// law ([`MaterialPair::plane_forces`]) with R_min = R, so that the adhesion holds the
    /// particle at a quarter of its radius in the wall (Eq 25).
    pub fn wall_contact(
        &self,
        pair: &MaterialPair,
        r: f64,
        mass: f64,
        applied: SurfaceTerms,
    ) -> Result<SpringDashpot, NoStiffness> {
        let at = |terms| pair.plane_forces(r, terms).adhesion(0.0);
        self.spring(at, r, mass, applied)
            .ok_or_else(|| NoStiffness { between: format!("radius {r:e} m and a wall"), hamaker: pair.hamaker })
    }

    /// The spring-dashpot for the law whose force at contact with the terms switched on is
    /// `at(terms)` [N], the smaller radius `r_min` [m] and effective mass `m_eff` [kg];
    /// `None` where Eq 26 gives no stiffness.
    #[inline(always)]
    fn spring(
        &self,
        at: impl Fn(SurfaceTerms) -> f64,
        r_min: f64,
        m_eff: f64,
        applied: SurfaceTerms,
    ) -> Option<SpringDashpot> {
        let stiffness = match self.stiffness {
            StiffnessRule::Constant(k) => k,
            StiffnessRule::QuarterRadiusOverlap => {
                let full = at(SurfaceTerms::ALL);
                let own = if full > 0.0 { full } else { at(SurfaceTerms { van_der_waals: true, double_layer: false }) };
                // Each new pair of the neighbour list comes here: no law evaluated twice.
                let applied = match applied {
                    SurfaceTerms::ALL => full,
                    SurfaceTerms::NONE => 0.0,
                    terms => at(terms),
                };
                let at_contact = own.max(applied);
                if at_contact <= 0.0 {
                    return None;
                }
                stiffness_for_quarter_radius_overlap(at_contact, r_min)
            }
        };
        let damping = match self.damping {
            DampingRule::Constant(g) => g,
            DampingRule::Restitution(e) => damping_for_restitution(e, m_eff, stiffness),
        };
        Some(SpringDashpot { stiffness, damping })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::material::tests::table1;
    use approx::assert_relative_eq;

    #[test]
    fn paper_stiffness_of_the_smallest_clinker_pair_is_near_0_08_n_per_m() {
        // PHYSICS.md item 14: contact gives about 0.080 N/m for R ~ 0.8 um.
        let (m, fluid) = table1();
        let pair = MaterialPair::new(&m[0], &m[0], &fluid);
        let rules =
            ContactRules { stiffness: StiffnessRule::QuarterRadiusOverlap, damping: DampingRule::Restitution(0.01) };
        let c = rules.contact(&pair, 0.811e-6, 0.811e-6, 1e-15, SurfaceTerms::ALL).unwrap();
        assert_relative_eq!(c.stiffness, 0.080, max_relative = 0.05);
    }

    #[test]
    fn double_layer_uses_the_product_of_potentials() {
        let (m, fluid) = table1();
        let pair = MaterialPair::new(&m[0], &m[1], &fluid);
        let direct = DoubleLayer::new(0.1e-6, 0.2e-6, fluid.permittivity, fluid.debye_parameter(), 0.049, 0.015);
        let composed = pair.surface_forces(1e-6, 2e-6, SurfaceTerms::ALL).double_layer.unwrap();
        assert_relative_eq!(composed.energy_scale, direct.energy_scale, max_relative = 1e-12);
    }

    #[test]
    fn repulsive_contact_falls_back_to_van_der_waals_stiffness() {
        let (mut m, fluid) = table1();
        m[0].surface_potential = 0.5; // double layer far stronger than van der Waals at contact
        let pair = MaterialPair::new(&m[0], &m[0], &fluid);
        assert!(pair.surface_forces(1e-6, 1e-6, SurfaceTerms::ALL).adhesion(0.0) < 0.0);
        let rules =
            ContactRules { stiffness: StiffnessRule::QuarterRadiusOverlap, damping: DampingRule::Restitution(0.5) };
        let k = rules.contact(&pair, 1e-6, 1e-6, 1e-15, SurfaceTerms::ALL).unwrap().stiffness;
        let vdw =
            pair.surface_forces(1e-6, 1e-6, SurfaceTerms { van_der_waals: true, double_layer: false }).adhesion(0.0);
        assert_relative_eq!(k, 4.0 * vdw / 1e-6, max_relative = 1e-12);
    }

    /// Van der Waals without the double layer pulls harder at contact than the full law: its
    /// own attraction sets the stiffness, and the adhesive overlap is R_min / 4 (Eq 25). With
    /// both terms, or none, the full law's stiffness stays, bit for bit.
    #[test]
    fn van_der_waals_alone_is_held_at_a_quarter_radius() {
        let (m, fluid) = table1();
        let pair = MaterialPair::new(&m[0], &m[0], &fluid);
        let rules =
            ContactRules { stiffness: StiffnessRule::QuarterRadiusOverlap, damping: DampingRule::Restitution(0.01) };
        let (r1, r2) = (4.7e-6, 6.0e-6);
        let vdw_only = SurfaceTerms { van_der_waals: true, double_layer: false };
        let k = rules.contact(&pair, r1, r2, 1e-13, vdw_only).unwrap().stiffness;
        assert_relative_eq!(pair.surface_forces(r1, r2, vdw_only).adhesion(0.0) / k, r1 / 4.0, max_relative = 1e-12);
        let full = rules.contact(&pair, r1, r2, 1e-13, SurfaceTerms::ALL).unwrap().stiffness;
        assert!(k > 1.2 * full, "{k} against {full} N/m");
        for terms in [SurfaceTerms::NONE, SurfaceTerms { van_der_waals: false, double_layer: true }] {
            assert_eq!(rules.contact(&pair, r1, r2, 1e-13, terms).unwrap().stiffness.to_bits(), full.to_bits());
        }
    }
}
