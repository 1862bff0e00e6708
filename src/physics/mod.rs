//! The paper's physics as pure functions and small law types (SI units throughout).
//!
//! Every conservative law is a function of the surface-to-surface gap `d` [m]
//! (`d < 0` is an overlap) and implements [`GapLaw`]: an energy and the force `-dU/dd`.
//! Equation numbers are those of Wiese et al., "Simulating interparticular forces in
//! cementitious media using the discrete particle method", read with `PHYSICS.md`.

pub mod adhesion;
pub mod constants;
pub mod contact;
pub mod double_layer;
pub mod drag;
pub mod friction;
pub mod material;
pub mod pair;
pub mod retardation;
pub mod stability;
pub mod van_der_waals;

/// A conservative normal interaction between two surfaces, as a function of their gap.
pub trait GapLaw {
    /// Interaction energy U(d) [J], zero at infinite separation.
    fn energy(&self, gap: f64) -> f64;
    /// Normal force -dU/dd [N]: positive pushes the surfaces apart, negative pulls them together.
    fn force(&self, gap: f64) -> f64;
}

#[cfg(test)]
pub(crate) mod testing {
    use super::GapLaw;

    /// Checks `force == -dU/dd` by a central difference at each gap, to a relative tolerance
    /// of the force scale at that gap.
    pub fn assert_force_is_minus_energy_gradient(law: &impl GapLaw, gaps: &[f64], what: &str) {
        for &d in gaps {
            let h = (d.abs() * 1e-4).max(1e-14);
            let numeric = -(law.energy(d + h) - law.energy(d - h)) / (2.0 * h);
            let analytic = law.force(d);
            let scale = analytic.abs().max(1e-30);
            assert!(
                (numeric - analytic).abs() <= 1e-5 * scale,
                "{what}: at d = {d:e} m, -dU/dd = {numeric:e} N but force = {analytic:e} N"
            );
        }
    }

    /// Gaps from 0.05 nm to 100 nm, log-spaced.
    pub fn gaps_nm_0_05_to_100() -> Vec<f64> {
        let n = 60;
        (0..=n).map(|i| 0.05e-9 * (100.0f64 / 0.05).powf(i as f64 / n as f64)).collect()
    }
}
