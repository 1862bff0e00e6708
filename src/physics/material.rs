//! Materials and the pore solution as plain data (SI units), and the properties of a pair
//! of materials across the solution: the Hamaker constant (Eq 3) and the Debye parameter.

use super::constants::{AVOGADRO, BOLTZMANN, ELEMENTARY_CHARGE, PLANCK, VACUUM_PERMITTIVITY};

/// One particle material (a row of Table 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    /// Density rho [kg/m^3].
    pub density: f64,
    /// Surface potential psi_0 [V].
    pub surface_potential: f64,
    /// Static relative permittivity eps_0,i [-].
    pub permittivity: f64,
    /// Refractive index in the visible n_i [-].
    pub refractive_index: f64,
}

/// The pore solution (medium 3 of Eq 3).
#[derive(Debug, Clone, PartialEq)]
pub struct Fluid {
    /// Temperature T [K].
    pub temperature: f64,
    /// Ionic strength I = 1/2 sum c_i z_i^2 [mol/m^3].
    pub ionic_strength: f64,
    /// Static relative permittivity eps_3 [-].
    pub permittivity: f64,
    /// Refractive index n_3 [-].
    pub refractive_index: f64,
    /// Characteristic UV absorption frequency nu_UV [1/s].
    pub uv_frequency: f64,
    /// Dynamic viscosity eta_F [Pa s].
    pub viscosity: f64,
    /// Density [kg/m^3]; used only when buoyancy is switched on.
    pub density: f64,
}

impl Fluid {
    /// Debye parameter kappa = sqrt(2 e^2 N_A I / (eps eps_0 k T)) [1/m] (Section 2.2).
    pub fn debye_parameter(&self) -> f64 {
        (2.0 * ELEMENTARY_CHARGE * ELEMENTARY_CHARGE * AVOGADRO * self.ionic_strength
            / (self.permittivity * VACUUM_PERMITTIVITY * BOLTZMANN * self.temperature))
            .sqrt()
    }
}

/// Lifshitz Hamaker constant A(1-3-2) of materials 1 and 2 across medium 3 [J] (Eq 3):
///
/// A = 3/4 kT (e1-e3)/(e1+e3) (e2-e3)/(e2+e3)
///   + 3 h nu_UV / (8 sqrt 2) (n1^2-n3^2)(n2^2-n3^2)
///     / ( sqrt(n1^2+n3^2) sqrt(n2^2+n3^2) (sqrt(n1^2+n3^2) + sqrt(n2^2+n3^2)) )
pub fn hamaker_constant(m1: &Material, m2: &Material, fluid: &Fluid) -> f64 {
    let e3 = fluid.permittivity;
    let static_part = 0.75
        * BOLTZMANN
        * fluid.temperature
        * ((m1.permittivity - e3) / (m1.permittivity + e3))
        * ((m2.permittivity - e3) / (m2.permittivity + e3));
    let n3sq = fluid.refractive_index.powi(2);
    let (n1sq, n2sq) = (m1.refractive_index.powi(2), m2.refractive_index.powi(2));
    let (s1, s2) = ((n1sq + n3sq).sqrt(), (n2sq + n3sq).sqrt());
    let dispersion_part =
        3.0 * PLANCK * fluid.uv_frequency / (8.0 * 2f64.sqrt()) * (n1sq - n3sq) * (n2sq - n3sq) / (s1 * s2 * (s1 + s2));
    static_part + dispersion_part
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use approx::assert_relative_eq;

    pub fn table1() -> (Vec<Material>, Fluid) {
        let m = |name: &str, density, psi, eps, n| Material {
            name: name.into(),
            density,
            surface_potential: psi,
            permittivity: eps,
            refractive_index: n,
        };
        (
            vec![
                m("clinker", 3267.0, 0.049, 3.80, 1.68),
                m("limestone", 2784.0, 0.015, 3.30, 1.60),
                m("quartz", 2600.0, 0.016, 1.55, 2.00),
            ],
            Fluid {
                temperature: 293.15,
                ionic_strength: 684.0,
                permittivity: 60.35,
                refractive_index: 1.34,
                uv_frequency: 3.0e15,
                viscosity: 1.0e-3,
                density: 1000.0,
            },
        )
    }

    #[test]
    fn hamaker_of_clinker_across_pore_solution_matches_physics_md() {
        let (m, fluid) = table1();
        assert_relative_eq!(hamaker_constant(&m[0], &m[0], &fluid), 3.036e-20, max_relative = 5e-4);
    }

    #[test]
    fn hamaker_is_symmetric() {
        let (m, fluid) = table1();
        for a in &m {
            for b in &m {
                assert_relative_eq!(
                    hamaker_constant(a, b, &fluid),
                    hamaker_constant(b, a, &fluid),
                    max_relative = 1e-15
                );
            }
        }
    }

    #[test]
    fn debye_parameter_matches_physics_md() {
        let (_, fluid) = table1();
        assert_relative_eq!(fluid.debye_parameter(), 3.127e9, max_relative = 5e-4);
    }
}
