//! Retarded van der Waals attraction between two spheres (Eq 2, 5, 6, 10, 11).

use super::GapLaw;
use super::retardation::{retardation, retardation_with_derivative};

/// Offset of the van der Waals distance from the surface gap, h_v = d + 0.1 nm [m] (Eq 10).
pub const VDW_DISTANCE_OFFSET: f64 = 0.1e-9;

/// Van der Waals interaction of two spheres of contact radii `r1`, `r2` [m] (Eq 11:
/// R_c = R / 10, applied by the caller) with Hamaker constant `hamaker` [J].
///
/// U(d) = -A f_R(h_v) H(h_v) (Eq 2), with h_v = d + 0.1 nm (Eq 10) and Hamaker's exact
/// geometric term (Eq 5), s = h^2 + 2 (R1 + R2) h:
///
/// H(h) = 1/6 [ 2 R1 R2 / s + 2 R1 R2 / (s + 4 R1 R2) + ln( s / (s + 4 R1 R2) ) ]
///
/// The force (Eq 6) is -dU/dd = A (f_R dH/dh + H df_R/dh), negative (attractive); the
/// paper's F_vdW is its magnitude (PHYSICS.md item 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VanDerWaals {
    pub hamaker: f64,
    pub r1: f64,
    pub r2: f64,
}

impl VanDerWaals {
    /// Geometric term H(h) of Eq 5 [-] and its derivative dH/dh [1/m].
    pub fn geometric(&self, h: f64) -> (f64, f64) {
        let (r1, r2) = (self.r1, self.r2);
        let p = 2.0 * r1 * r2;
        let s = h * h + 2.0 * (r1 + r2) * h;
        let t = s + 2.0 * p;
        let ds = 2.0 * h + 2.0 * (r1 + r2);
        // Two divisions instead of seven: the force loop evaluates this between contact and
        // cutoff for every pair there, every step.
        let (inv_s, inv_t) = (1.0 / s, 1.0 / t);
        // ln(s/t) from the ratio: half the cost of ln_1p(-2p/t), and as accurate over the
        // gaps the force loop sees (tested).
        let log_term = (s * inv_t).ln();
        let value = (p * inv_s + p * inv_t + log_term) / 6.0;
        let derivative = ds * (inv_s - inv_t - p * (inv_s * inv_s + inv_t * inv_t)) / 6.0;
        (value, derivative)
    }

    /// F_vdW of Eq 6 as a magnitude [N]: positive for attraction.
    pub fn attraction(&self, gap: f64) -> f64 {
        -self.force(gap)
    }
}

impl GapLaw for VanDerWaals {
    fn energy(&self, gap: f64) -> f64 {
        retarded_energy(self.hamaker, gap, |h| self.geometric(h))
    }

    fn force(&self, gap: f64) -> f64 {
        retarded_force(self.hamaker, gap, |h| self.geometric(h))
    }
}

/// U(d) = -A f_R(h_v) H(h_v) (Eq 2) at h_v = d + 0.1 nm (Eq 10), for the geometric term
/// `geometric(h)` = (H, dH/dh) of Eq 5 or its sphere-plane limit [J].
#[inline(always)]
fn retarded_energy(hamaker: f64, gap: f64, geometric: impl Fn(f64) -> (f64, f64)) -> f64 {
    let h = gap + VDW_DISTANCE_OFFSET;
    -hamaker * retardation(h) * geometric(h).0
}

/// The force -dU/dd = A (f_R dH/dh + H df_R/dh) of [`retarded_energy`] [N].
#[inline(always)]
fn retarded_force(hamaker: f64, gap: f64, geometric: impl Fn(f64) -> (f64, f64)) -> f64 {
    let h = gap + VDW_DISTANCE_OFFSET;
    let (value, derivative) = geometric(h);
    let (f_r, df_r) = retardation_with_derivative(h);
    hamaker * (f_r * derivative + value * df_r)
}

/// Van der Waals interaction of a sphere of contact radius `r` [m] with a flat wall (a
/// plane) across the solution, Hamaker constant `hamaker` [J]: Eq 5's limit R2 -> infinity
/// (H. C. Hamaker, Physica 4, 1058, 1937, the sphere-plate case), with the retardation and
/// the offset of Eq 2 and 10 as for two spheres:
///
/// H(h) = 1/6 [ R / h + R / (h + 2 R) + ln( h / (h + 2 R) ) ]
///
/// U(d) = -A f_R(h_v) H(h_v), h_v = d + 0.1 nm, and the force -dU/dd as for [`VanDerWaals`].
/// Near contact it is twice the attraction of two equal spheres of radius R (R_eff = R
/// against R / 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpherePlane {
    pub hamaker: f64,
    pub r: f64,
}

impl SpherePlane {
    /// Geometric term H(h) of the sphere-plate limit of Eq 5 [-] and its derivative dH/dh [1/m].
    pub fn geometric(&self, h: f64) -> (f64, f64) {
        let r = self.r;
        let t = h + 2.0 * r;
        let (inv_h, inv_t) = (1.0 / h, 1.0 / t);
        let value = (r * inv_h + r * inv_t + (h * inv_t).ln()) / 6.0;
        let derivative = (inv_h - inv_t - r * (inv_h * inv_h + inv_t * inv_t)) / 6.0;
        (value, derivative)
    }
}

impl GapLaw for SpherePlane {
    fn energy(&self, gap: f64) -> f64 {
        retarded_energy(self.hamaker, gap, |h| self.geometric(h))
    }

    fn force(&self, gap: f64) -> f64 {
        retarded_force(self.hamaker, gap, |h| self.geometric(h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::testing::{assert_force_is_minus_energy_gradient, gaps_nm_0_05_to_100};
    use approx::assert_relative_eq;

    #[test]
    fn geometric_term_derivative_matches_finite_difference() {
        let law = VanDerWaals { hamaker: 3e-20, r1: 0.08e-6, r2: 0.75e-6 };
        for h in [1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6] {
            let step = h * 1e-5;
            let numeric = (law.geometric(h + step).0 - law.geometric(h - step).0) / (2.0 * step);
            assert_relative_eq!(law.geometric(h).1, numeric, max_relative = 1e-5);
        }
    }

    /// ln(s/t) taken from the ratio against ln(1 - 2p/t), the form that keeps digits where
    /// s ~ t: the same H to 1e-12 from 0.05 nm to ten times the contact radius, where the
    /// terms of H cancel to about 1e-4 of each.
    #[test]
    fn geometric_term_keeps_its_digits_from_contact_to_far_gaps() {
        for (r1, r2) in [(0.075e-6, 0.075e-6), (0.075e-6, 0.75e-6), (0.75e-6, 0.75e-6)] {
            let law = VanDerWaals { hamaker: 3e-20, r1, r2 };
            let p = 2.0 * r1 * r2;
            let mut h = 0.05e-9;
            while h < 10.0 * r1.max(r2) {
                let s = h * h + 2.0 * (r1 + r2) * h;
                let t = s + 2.0 * p;
                let reference = (p / s + p / t + (-2.0 * p / t).ln_1p()) / 6.0;
                assert_relative_eq!(law.geometric(h).0, reference, max_relative = 1e-12);
                h *= 1.1;
            }
        }
    }

    #[test]
    fn small_gaps_approach_the_derjaguin_limit() {
        // For h << R, Eq 5 tends to [R_eff / h + 1/2 - R_eff / (2 (R1 + R2)) + ln(h / (2 R_eff))] / 6:
        // the Derjaguin term R_eff / (6 h) and its first corrections.
        for (r1, r2) in [(0.5e-6, 0.5e-6), (0.08e-6, 0.75e-6)] {
            let law = VanDerWaals { hamaker: 3e-20, r1, r2 };
            let reff = r1 * r2 / (r1 + r2);
            for h in [0.1e-9, 0.2e-9] {
                let expected = (reff / h + 0.5 - reff / (2.0 * (r1 + r2)) + (h / (2.0 * reff)).ln()) / 6.0;
                assert_relative_eq!(law.geometric(h).0, expected, max_relative = 1e-3);
            }
        }
    }

    #[test]
    fn force_is_minus_energy_gradient() {
        let law = VanDerWaals { hamaker: 3.036e-20, r1: 0.08e-6, r2: 0.08e-6 };
        assert_force_is_minus_energy_gradient(&law, &gaps_nm_0_05_to_100(), "van der Waals");
    }

    #[test]
    fn the_sphere_plane_force_is_minus_its_energy_gradient() {
        for r in [0.08e-6, 0.75e-6] {
            let law = SpherePlane { hamaker: 3.036e-20, r };
            assert_force_is_minus_energy_gradient(&law, &gaps_nm_0_05_to_100(), "van der Waals, sphere-plane");
        }
    }

    /// The plane is the limit of a sphere that grows without bound: Eq 5 with R2 = 1e5 R1
    /// agrees with the sphere-plate term to 1e-4 (the next order is R1 / R2) from contact to
    /// a contact radius, and two equal spheres near contact attract half as hard.
    #[test]
    fn the_sphere_plane_term_is_the_limit_of_a_sphere_that_grows_without_bound() {
        let r = 0.2e-6;
        let plane = SpherePlane { hamaker: 3e-20, r };
        let huge = VanDerWaals { hamaker: 3e-20, r1: r, r2: 1e5 * r };
        let mut h = 0.1e-9;
        while h < r {
            let (p, s) = (plane.geometric(h), huge.geometric(h));
            assert_relative_eq!(p.0, s.0, max_relative = 1e-4);
            assert_relative_eq!(p.1, s.1, max_relative = 1e-4);
            h *= 1.3;
        }
        let pair = VanDerWaals { hamaker: 3e-20, r1: r, r2: r };
        assert_relative_eq!(plane.force(0.0), 2.0 * pair.force(0.0), max_relative = 1e-2);
    }
}
