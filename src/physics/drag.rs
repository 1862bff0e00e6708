//! Stokes drag (Eq 13).

use std::f64::consts::PI;

/// Stokes drag coefficient 6 pi eta_F R [kg/s] of a sphere of radius `radius` [m] in a fluid
/// of viscosity `viscosity` [Pa s] (Eq 13, full radius): F_v = -6 pi eta R v.
pub fn stokes_coefficient(viscosity: f64, radius: f64) -> f64 {
    6.0 * PI * viscosity * radius
}

/// Stokes relaxation time m / (6 pi eta R) = 2 rho R^2 / (9 eta) [s]: the time for a
/// particle's velocity to relax to the fluid's (PHYSICS.md, overdamped regime).
pub fn relaxation_time(density: f64, radius: f64, viscosity: f64) -> f64 {
    2.0 * density * radius * radius / (9.0 * viscosity)
}

/// Terminal settling speed under gravity `g` [m/s^2] with buoyancy from `fluid_density`:
/// 2 (rho - rho_f) g R^2 / (9 eta) [m/s].
pub fn settling_speed(density: f64, fluid_density: f64, radius: f64, viscosity: f64, g: f64) -> f64 {
    2.0 * (density - fluid_density) * g * radius * radius / (9.0 * viscosity)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn relaxation_time_matches_physics_md() {
        // 2 rho R^2 / (9 eta) = 4.6e-7 s for R = 0.8 um clinker in water.
        assert_relative_eq!(relaxation_time(3267.0, 0.8e-6, 1e-3), 4.646e-7, max_relative = 1e-3);
        let m = 4.0 / 3.0 * PI * 0.8e-6f64.powi(3) * 3267.0;
        assert_relative_eq!(
            m / stokes_coefficient(1e-3, 0.8e-6),
            relaxation_time(3267.0, 0.8e-6, 1e-3),
            max_relative = 1e-12
        );
    }
}
