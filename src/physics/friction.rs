//! Tangential contact mechanics: sliding friction, rolling and twisting resistance. Not in the
//! paper, whose contacts are central; switched on per scene (`[contact]` and `[walls]`).
//!
//! Each resistance is a spring-dashpot-slider on a displacement that the contact accumulates
//! while it lasts (Cundall and Strack, Geotechnique 29, 1979; the rolling displacement of Wang
//! et al., Particuology 23, 2015, Eq 31; the conventions of LAMMPS `pair_style granular`
//! `linear_history`, `rolling sds` and `twisting sds`):
//!
//! F = -k xi - gamma w, limited to |F| <= mu F_c; past the limit F is scaled back onto it and
//! the displacement is reset to the spring length that gives it, xi = -(F + gamma w) / k,
//!
//! where w is the rate of the displacement (tangential, rolling or twisting velocity) and
//! F_c the magnitude of the contact's repulsive force, spring plus dashpot, |k_n delta +
//! gamma_n d(delta)/dt|. Without adhesion F_c = |F_n| (LAMMPS' `hooke`). With adhesion the
//! contact's net normal force is F_c - F_adh, and the grains are pressed together by F_c:
//! the adhesion adds to the load the asperities carry. MercuryDPM's adhesive species limit
//! friction by mu times the repulsive force without the adhesive part
//! (`LinearViscoelasticInteraction` with `SlidingFrictionInteraction`), and LAMMPS' JKR and
//! DMT models by mu |F_ne + 2 F_pulloff|, which also rises with the adhesion; in the
//! Johnson-Kendall-Roberts and Derjaguin-Muller-Toporov limits of adhesive contact the
//! friction of a contact at rest under zero external load is mu times (two to three times) the
//! pull-off force, not zero (Thornton and Yin, Powder Technol. 65, 1991).
//!
//! Each displacement lives in the current tangent plane: a contact that turns carries it along
//! ([`project`], its magnitude kept), so a rigid rotation of a pair stores no spring energy.

use glam::DVec3;

/// The friction coefficients of one kind of contact [ratio].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Coefficients {
    pub sliding: f64,
    pub rolling: f64,
    pub twisting: f64,
}

impl Coefficients {
    pub fn any(&self) -> bool {
        self.sliding > 0.0 || self.rolling > 0.0 || self.twisting > 0.0
    }
}

/// A scene's tangential mechanics, resolved: the coefficients of particle pairs and of walls,
/// and the tangential, rolling and twisting springs and dashpots as ratios to the normal
/// contact's (`[contact]`, `[walls]`, `forces.rotational_drag`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialLaw {
    pub particles: Coefficients,
    pub walls: Coefficients,
    /// k_t / k_n [ratio]
    pub tangential_stiffness_ratio: f64,
    /// gamma_t / gamma_n [ratio]
    pub tangential_damping_ratio: f64,
    /// k_r / k_n [ratio], rolling and twisting alike
    pub rolling_stiffness_ratio: f64,
    /// gamma_r / gamma_n [ratio], rolling and twisting alike
    pub rolling_damping_ratio: f64,
    /// Whether the rotational Stokes drag acts.
    pub rotational_drag: bool,
}

/// The three resistances of one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resistances {
    pub sliding: Slider,
    pub rolling: Slider,
    pub twisting: Twister,
}

impl TangentialLaw {
    /// The default ratio of each spring and dashpot to the normal one: 2/7.
    pub const DEFAULT_RATIO: f64 = 2.0 / 7.0;

    /// The resistances of a contact of normal stiffness `kn` [N/m] and damping `gn` [kg/s]
    /// with effective radius `r_eff` [m], with the coefficients `mu`. The twisting spring and
    /// dashpot are the rolling ones acting at the effective radius (k_r R_eff^2,
    /// gamma_r R_eff^2), limited to mu_t R_eff F_c.
    #[inline(always)]
    pub fn resistances(&self, mu: &Coefficients, kn: f64, gn: f64, r_eff: f64) -> Resistances {
        let (kr, gr) = (self.rolling_stiffness_ratio * kn, self.rolling_damping_ratio * gn);
        Resistances {
            sliding: Slider {
                stiffness: self.tangential_stiffness_ratio * kn,
                damping: self.tangential_damping_ratio * gn,
                coefficient: mu.sliding,
            },
            rolling: Slider { stiffness: kr, damping: gr, coefficient: mu.rolling },
            twisting: Twister { stiffness: kr * r_eff * r_eff, damping: gr * r_eff * r_eff, arm: mu.twisting * r_eff },
        }
    }
}

/// A spring-dashpot-slider on a vector displacement in the tangent plane: sliding friction
/// (displacement [m], force [N]) or rolling resistance (the rolling displacement [m], a force
/// [N] that acts as a torque at the effective radius).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slider {
    /// Spring stiffness k [N/m].
    pub stiffness: f64,
    /// Dashpot gamma [kg/s].
    pub damping: f64,
    /// Friction coefficient mu [-]: the limit is mu F_c.
    pub coefficient: f64,
}

/// What a slider gives for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliderForce {
    /// The force [N] on the first surface.
    pub force: DVec3,
    /// The displacement [m] after the limit.
    pub displacement: DVec3,
    /// Whether the force is at its Coulomb limit.
    pub sliding: bool,
}

impl Slider {
    /// The force at displacement `xi` [m] and rate `w` [m/s], under a repulsive normal force
    /// `normal` [N] (F_c of the module's header): F = -k xi - gamma w, scaled onto mu F_c
    /// where it exceeds it, with the displacement reset to match.
    ///
    /// Without branches: whether a contact sticks or slides follows no pattern from one pair to
    /// the next, and a mispredicted branch here cost more than the arithmetic of both outcomes.
    /// Sliding scales the force by s = mu F_c / |F| < 1, and the displacement that gives it is
    /// s xi + (s - 1) (gamma / k) w; sticking is s = 1, which leaves xi as it is, bit for bit.
    /// The stiffness must be positive (the scene refuses a slider without a spring).
    #[inline(always)]
    pub fn force(&self, xi: DVec3, w: DVec3, normal: f64) -> SliderForce {
        let trial = -self.stiffness * xi - self.damping * w;
        let limit = self.coefficient * normal.abs();
        let squared = trial.length_squared();
        let sliding = squared > limit * limit;
        // When it slides |F| > mu F_c >= 0, so the root is positive.
        let scale = if sliding { limit / squared.sqrt() } else { 1.0 };
        let force = trial * scale;
        let displacement = xi * scale + w * ((scale - 1.0) * (self.damping / self.stiffness));
        SliderForce { force, displacement, sliding }
    }

    /// Elastic energy k |xi|^2 / 2 [J] stored at displacement `xi` [m].
    pub fn energy(&self, xi: DVec3) -> f64 {
        0.5 * self.stiffness * xi.length_squared()
    }
}

/// A spring-dashpot-slider on the twist angle of a contact (LAMMPS `twisting sds`): torque
/// M = -k theta - gamma omega_n [N m] about the normal, limited to mu R_eff F_c.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twister {
    /// [N m / rad]
    pub stiffness: f64,
    /// [N m s / rad]
    pub damping: f64,
    /// Limit per unit normal force [m]: mu_twist times the effective radius.
    pub arm: f64,
}

impl Twister {
    /// (torque [N m], twist angle after the limit [rad], sliding) at angle `theta` [rad] and
    /// relative spin about the normal `spin` [rad/s] under the repulsive force `normal` [N].
    #[inline(always)]
    pub fn torque(&self, theta: f64, spin: f64, normal: f64) -> (f64, f64, bool) {
        let trial = -self.stiffness * theta - self.damping * spin;
        let limit = self.arm * normal.abs();
        if trial.abs() <= limit {
            return (trial, theta, false);
        }
        let torque = limit.copysign(trial);
        let theta = if self.stiffness > 0.0 { -(torque + self.damping * spin) / self.stiffness } else { theta };
        (torque, theta, true)
    }

    /// Elastic energy k theta^2 / 2 [J].
    pub fn energy(&self, theta: f64) -> f64 {
        0.5 * self.stiffness * theta * theta
    }
}

/// `xi` carried into the tangent plane of the unit normal `n`, its magnitude kept (the
/// contact turned since the displacement was stored; LAMMPS `pair_granular.cpp`).
#[inline(always)]
pub fn project(xi: DVec3, n: DVec3) -> DVec3 {
    let flat = xi - xi.dot(n) * n;
    let (before, after) = (xi.length_squared(), flat.length_squared());
    // A select, not a branch (as in `Slider::force`); a zero displacement stays zero.
    let scale = if after > 0.0 { (before / after).sqrt() } else { 0.0 };
    flat * scale
}

/// The relative tangential velocity at the contact point of spheres `a` and `b` [m/s]: centre
/// velocities `va`, `vb`, spins `wa`, `wb` [rad/s], the contact point at `arm_a` and `arm_b`
/// [m] from the centres along the unit normal `n` from a to b. Spins that turn the two
/// surfaces together at the contact (a rigid rotation) give zero.
#[inline(always)]
pub fn contact_slip(va: DVec3, vb: DVec3, wa: DVec3, wb: DVec3, arm_a: f64, arm_b: f64, n: DVec3) -> DVec3 {
    let relative = va - vb + (arm_a * wa + arm_b * wb).cross(n);
    relative - relative.dot(n) * n
}

/// The rolling velocity R_eff n x (omega_a - omega_b) [m/s] of Wang et al. (2015, Eq 31) and
/// LAMMPS' `rolling sds`, for the unit normal `n` from a to b; the rolling resistance force F
/// acts on a as the torque -R_eff n x F.
#[inline(always)]
pub fn rolling_velocity(wa: DVec3, wb: DVec3, effective_radius: f64, n: DVec3) -> DVec3 {
    effective_radius * n.cross(wa - wb)
}

/// Effective radius R_a R_b / (R_a + R_b) [m]; a flat wall (`rb` infinite) gives R_a.
pub fn effective_radius(ra: f64, rb: f64) -> f64 {
    if rb.is_infinite() { ra } else { ra * rb / (ra + rb) }
}

/// Moment of inertia of a solid sphere 2/5 m R^2 [kg m^2].
pub fn sphere_inertia(mass: f64, radius: f64) -> f64 {
    0.4 * mass * radius * radius
}

/// Rotational Stokes drag coefficient 8 pi eta R^3 [N m s]: the torque -8 pi eta R^3 omega on a
/// sphere turning in a viscous fluid (Happel and Brenner, Low Reynolds number hydrodynamics,
/// 1965).
pub fn rotational_drag_coefficient(viscosity: f64, radius: f64) -> f64 {
    8.0 * std::f64::consts::PI * viscosity * radius.powi(3)
}

/// The natural frequency sqrt(k / m) [1/s] and damping ratio gamma / (2 sqrt(k m)) [-] of the
/// tangential oscillation of a contact between two free spheres: the slip at the contact point
/// moves both centres and turns both spheres, so the mass that the spring k_t sees is
/// 1 / (1/m_a + 1/m_b + R_a^2/I_a + R_b^2/I_b) = 2/7 m_eff for solid spheres, whatever their
/// sizes; a wall gives the same with m_eff the particle's mass. At k_t = 2/7 k_n the tangential
/// mode has the normal one's frequency.
pub fn tangential_mode(stiffness: f64, damping: f64, effective_mass: f64) -> (f64, f64) {
    let m = 2.0 / 7.0 * effective_mass;
    ((stiffness / m).sqrt(), damping / (2.0 * (stiffness * m).sqrt()))
}

/// The natural frequency [1/s] and damping ratio [-] of the rolling (and twisting) mode: the
/// relative rotation phi of the two spheres under the torque -R_eff^2 (k_r phi + gamma_r phi'),
/// with the inertia 1 / (1/I_a + 1/I_b) [kg m^2] (`inertia`).
pub fn rolling_mode(stiffness: f64, damping: f64, effective_radius: f64, inertia: f64) -> (f64, f64) {
    let (k, g) = (effective_radius.powi(2) * stiffness, effective_radius.powi(2) * damping);
    ((k / inertia).sqrt(), g / (2.0 * (k * inertia).sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const SLIDER: Slider = Slider { stiffness: 0.02, damping: 1e-9, coefficient: 0.5 };

    /// Below the limit the spring is conservative: its force is minus the gradient of its
    /// energy, by central differences along each axis.
    #[test]
    fn the_spring_force_is_minus_the_gradient_of_its_energy() {
        let xi = DVec3::new(3e-9, -1e-9, 2e-9);
        let h = 1e-13;
        let f = SLIDER.force(xi, DVec3::ZERO, 1.0).force;
        for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
            let numeric = -(SLIDER.energy(xi + h * axis) - SLIDER.energy(xi - h * axis)) / (2.0 * h);
            assert_relative_eq!(numeric, f.dot(axis), max_relative = 1e-6);
        }
        let tw = Twister { stiffness: 3e-14, damping: 0.0, arm: 1e-7 };
        let (theta, dh) = (0.02, 1e-7);
        let numeric = -(tw.energy(theta + dh) - tw.energy(theta - dh)) / (2.0 * dh);
        assert_relative_eq!(numeric, tw.torque(theta, 0.0, 1.0).0, max_relative = 1e-6);
    }

    /// Past the limit the force has the magnitude mu F_c and the direction of the trial force,
    /// and the displacement is reset so that the spring-dashpot gives exactly that force.
    #[test]
    fn past_the_coulomb_limit_the_force_is_mu_fc_and_the_spring_is_reset_to_it() {
        let (xi, w, fc) = (DVec3::new(4e-6, 1e-6, 0.0), DVec3::new(0.0, 2e-3, 0.0), 1e-8);
        let out = SLIDER.force(xi, w, fc);
        assert!(out.sliding);
        assert_relative_eq!(out.force.length(), 0.5 * fc, max_relative = 1e-12);
        let trial = -SLIDER.stiffness * xi - SLIDER.damping * w;
        assert_relative_eq!(out.force.normalize().dot(trial.normalize()), 1.0, max_relative = 1e-12);
        let again = -SLIDER.stiffness * out.displacement - SLIDER.damping * w;
        assert!((again - out.force).length() < 1e-12 * fc);
        // Below it nothing changes; the limit scales with |F_c|, whatever its sign.
        let stuck = SLIDER.force(DVec3::new(1e-9, 0.0, 0.0), DVec3::ZERO, -1.0);
        assert!(!stuck.sliding && stuck.displacement == DVec3::new(1e-9, 0.0, 0.0));
        let (m, theta, slid) = Twister { stiffness: 1.0, damping: 0.0, arm: 0.1 }.torque(5.0, 0.0, 2.0);
        assert!(slid && m == -0.2 && (theta - 0.2).abs() < 1e-15);
    }

    #[test]
    fn projection_keeps_the_magnitude_and_lands_in_the_tangent_plane() {
        let n = DVec3::new(1.0, 2.0, 2.0) / 3.0;
        let xi = DVec3::new(1e-9, -3e-9, 5e-10);
        let p = project(xi, n);
        assert!(p.dot(n).abs() < 1e-24);
        assert_relative_eq!(p.length(), xi.length(), max_relative = 1e-12);
        let flat = DVec3::new(2.0, -1.0, 0.0) * 1e-9;
        assert_eq!(project(flat, DVec3::Z), flat);
    }

    /// Two spheres turning together as one rigid body about any axis through any point: their
    /// contact points move together, so there is no slip, and the relative spin is zero, so
    /// no rolling either.
    #[test]
    fn a_rigid_rotation_of_a_pair_has_no_slip_and_no_rolling() {
        let (ra, rb, overlap) = (2e-6, 5e-6, 1e-8);
        let (xa, n) = (DVec3::new(1e-6, -2e-6, 3e-6), DVec3::new(0.0, 0.6, 0.8));
        let xb = xa + (ra + rb - overlap) * n;
        let (omega, pivot, drift) =
            (DVec3::new(30.0, -20.0, 45.0), DVec3::new(-4e-6, 7e-6, 1e-6), DVec3::new(1e-3, 0.0, -2e-3));
        let v = |x: DVec3| drift + omega.cross(x - pivot);
        let (arm_a, arm_b) = (ra - overlap / 2.0, rb - overlap / 2.0);
        let slip = contact_slip(v(xa), v(xb), omega, omega, arm_a, arm_b, n);
        assert!(slip.length() < 1e-15, "{slip}");
        assert_eq!(rolling_velocity(omega, omega, effective_radius(ra, rb), n), DVec3::ZERO);
    }

    /// Equal spheres at k_t = 2/7 k_n: the tangential mode has the normal frequency.
    #[test]
    fn at_two_sevenths_the_tangential_mode_has_the_normal_frequency() {
        let (k, m) = (0.08, 3e-15);
        let (w, _) = tangential_mode(2.0 / 7.0 * k, 0.0, m);
        assert_relative_eq!(w, (k / m).sqrt(), max_relative = 1e-12);
        let i = sphere_inertia(2.0 * m, 1e-6) / 2.0;
        let (wr, _) = rolling_mode(k, 0.0, 0.5e-6, i);
        assert_relative_eq!(wr, (0.25e-12 * k / i).sqrt(), max_relative = 1e-12);
    }
}
