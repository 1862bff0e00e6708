//! The linear viscoelastic normal contact (Eq 14-28).

use super::GapLaw;
use std::f64::consts::PI;

/// Linear spring-dashpot of Eq 14: the repulsive contact force is
///
/// F_n = k delta + gamma d(delta)/dt  for delta = -d > 0, zero otherwise,
///
/// where d(delta)/dt > 0 while the particles approach (Eq 14's `- gamma v_rel` with v_rel the
/// separation speed). The adhesive part of Eq 14 is [`super::adhesion::Adhesion`]. The force is
/// not clamped at zero: like MercuryDPM, a separating contact may pull briefly, which keeps the
/// restitution of the linear model exact (PHYSICS.md item 13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringDashpot {
    /// Stiffness k_n [N/m].
    pub stiffness: f64,
    /// Damping coefficient gamma_n [kg/s].
    pub damping: f64,
}

impl SpringDashpot {
    /// Normal force [N] at `overlap` [m] and approach speed `overlap_rate` [m/s].
    pub fn normal_force(&self, overlap: f64, overlap_rate: f64) -> f64 {
        if overlap > 0.0 { self.stiffness * overlap + self.damping * overlap_rate } else { 0.0 }
    }

    /// Collision time t_c (Eq 24) for effective mass `m_eff` [kg]: the half period of the
    /// damped oscillator, pi / sqrt(k/m - (gamma / 2m)^2) [s]. Infinite when overdamped.
    pub fn collision_time(&self, m_eff: f64) -> f64 {
        let w2 = self.stiffness / m_eff - (self.damping / (2.0 * m_eff)).powi(2);
        if w2 > 0.0 { PI / w2.sqrt() } else { f64::INFINITY }
    }

    /// Natural frequency sqrt(k / m_eff) [1/s] and damping ratio gamma / (2 sqrt(k m_eff)) [-].
    pub fn frequency_and_damping_ratio(&self, m_eff: f64) -> (f64, f64) {
        ((self.stiffness / m_eff).sqrt(), self.damping / (2.0 * (self.stiffness * m_eff).sqrt()))
    }

    /// Coefficient of restitution e = exp(-gamma t_c / (2 m_eff)) [-].
    pub fn restitution(&self, m_eff: f64) -> f64 {
        (-self.damping * self.collision_time(m_eff) / (2.0 * m_eff)).exp()
    }
}

/// The elastic part k delta^2 / 2 as a gap law, for energy bookkeeping and its own tests.
impl GapLaw for SpringDashpot {
    fn energy(&self, gap: f64) -> f64 {
        if gap < 0.0 { 0.5 * self.stiffness * gap * gap } else { 0.0 }
    }

    fn force(&self, gap: f64) -> f64 {
        self.normal_force(-gap, 0.0)
    }
}

/// Damping for a coefficient of restitution `e` in (0, 1] (Eq 27, corrected, PHYSICS.md item 11):
/// gamma = -2 ln(e) sqrt(m_eff k / (pi^2 + ln(e)^2)) [kg/s].
pub fn damping_for_restitution(restitution: f64, m_eff: f64, stiffness: f64) -> f64 {
    let l = restitution.ln();
    -2.0 * l * (m_eff * stiffness / (PI * PI + l * l)).sqrt()
}

/// The minimum stiffness that keeps the adhesive equilibrium overlap at R_min / 4 (Eq 25, 26):
/// k = 4 F_adh(0) / R_min [N/m].
pub fn stiffness_for_quarter_radius_overlap(adhesion_at_contact: f64, r_min: f64) -> f64 {
    4.0 * adhesion_at_contact / r_min
}

/// Effective mass m1 m2 / (m1 + m2) [kg] (Eq 15); a wall is infinitely heavy.
pub fn effective_mass(m1: f64, m2: f64) -> f64 {
    if m2.is_infinite() { m1 } else { m1 * m2 / (m1 + m2) }
}

/// Analytic overlap of Eq 23 under a constant adhesive force, from delta(0) = 0 with approach
/// speed `v0` [m/s]: delta_eq [1 - e^(-eta t)(cos wt + eta/w sin wt)] + v0/w e^(-eta t) sin wt.
pub fn overlap_history(contact: &SpringDashpot, m_eff: f64, adhesion: f64, v0: f64, t: f64) -> f64 {
    let eta = contact.damping / (2.0 * m_eff);
    let w = (contact.stiffness / m_eff - eta * eta).sqrt();
    let delta_eq = adhesion / contact.stiffness;
    let decay = (-eta * t).exp();
    delta_eq * (1.0 - decay * ((w * t).cos() + eta / w * (w * t).sin())) + v0 / w * decay * (w * t).sin()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn mercurydpm_check_values() {
        let c = SpringDashpot { stiffness: 2e5, damping: 25.0 };
        assert_relative_eq!(c.collision_time(0.5), 0.004971179385062563, max_relative = 1e-14);
        assert_relative_eq!(c.restitution(0.5), 0.883132984295725, max_relative = 1e-14);
    }

    #[test]
    fn damping_reproduces_restitution() {
        for e in [0.01, 0.3, 0.9] {
            let (m, k) = (3.5e-15, 0.08);
            let c = SpringDashpot { stiffness: k, damping: damping_for_restitution(e, m, k) };
            assert_relative_eq!(c.restitution(m), e, max_relative = 1e-12);
        }
        let g = damping_for_restitution(0.01, 1.0, 1.0);
        assert_relative_eq!(g / 2.0, 0.82609, max_relative = 1e-5);
    }

    #[test]
    fn worked_example_of_eq_23_is_underdamped_and_starts_at_zero() {
        // The paper's example after Eq 23, with its masses as stated (PHYSICS.md item 14).
        let c = SpringDashpot { stiffness: 6.57e-6, damping: 3.11e-12 };
        let m_eff = effective_mass(2.288e-18, 2.288e-18);
        assert!(c.stiffness / m_eff > (c.damping / (2.0 * m_eff)).powi(2), "Eq 21");
        assert_eq!(overlap_history(&c, m_eff, 0.0, 1e-7, 0.0), 0.0);
        let long = 200.0 * c.collision_time(m_eff);
        let f = 1e-12;
        assert_relative_eq!(overlap_history(&c, m_eff, f, 1e-7, long), f / c.stiffness, max_relative = 1e-6);
    }

    #[test]
    fn elastic_force_is_minus_energy_gradient() {
        let c = SpringDashpot { stiffness: 0.08, damping: 0.0 };
        let gaps: Vec<f64> = (1..50).map(|i| -1e-9 * i as f64 * 4.0).collect();
        crate::physics::testing::assert_force_is_minus_energy_gradient(&c, &gaps, "spring");
    }
}
