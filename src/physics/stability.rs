//! The integrator's stability and accuracy as pure functions of a contact's frequency,
//! damping ratio and time step: the largest stable step of velocity Verlet for a damped
//! contact (with the damping seeing the predicted or the half-step velocity, `engine::integrate`),
//! the same for the highest mode of a close-packed cluster, and the restitution the scheme
//! actually gives. They belong with the laws: `model` chooses the step from them without
//! depending on the engine.

/// The largest stable time step [s] of this integrator for a spring-dashpot of natural
/// frequency `omega0` = sqrt(k/m) [1/s] and damping ratio `zeta` = gamma / (2 sqrt(k m)), the
/// damping seeing the half-step velocity plus `prediction` (1 or 0) times the last half kick.
///
/// One step maps (x, v dt, f dt^2/m) linearly; with w = omega0 dt, g = 2 zeta w and
/// q = (1 + prediction) / 2 its matrix is
/// [[1, 1, 1/2], [-w^2/2, 1 - (w^2 + g)/2, 1/2 - w^2/4 - q g/2], [-w^2, -w^2 - g, -w^2/2 - q g]].
/// The step is stable while every root of its characteristic cubic lies inside the unit
/// circle (the Jury conditions); the bound on w is found by bisection. Undamped it is w = 2, as
/// for any velocity Verlet; the damping shrinks it, at e = 0.01 (zeta = 0.826) to w = 0.558
/// with the prediction, that is dt = t_c / 9.99 (Eq 28's dt = t_c / c is stable there only for
/// c >= 10), and to w = 0.942 with the half step.
pub fn max_stable_step(omega0: f64, zeta: f64, prediction: f64) -> f64 {
    let q = 0.5 * (1.0 + prediction);
    let stable = |w: f64| {
        let (k, g) = (w * w, 2.0 * zeta * w);
        let m = [
            [1.0, 1.0, 0.5],
            [-k / 2.0, 1.0 - (k + g) / 2.0, 0.5 - k / 4.0 - q * g / 2.0],
            [-k, -k - g, -k / 2.0 - q * g],
        ];
        let minor = |i: usize, j: usize| m[i][i] * m[j][j] - m[i][j] * m[j][i];
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        // z^3 + a2 z^2 + a1 z + a0; the last condition holds with equality on the undamped
        // oscillator's unit circle, which counts as stable.
        let (a2, a1, a0) = (-(m[0][0] + m[1][1] + m[2][2]), minor(0, 1) + minor(0, 2) + minor(1, 2), -det);
        1.0 + a2 + a1 + a0 > 0.0
            && 1.0 - a2 + a1 - a0 > 0.0
            && a0.abs() < 1.0
            && (a0 * a0 - 1.0).abs() >= (a0 * a2 - a1).abs() - 1e-12
    };
    let (mut lo, mut hi) = (0.0, 2.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) { lo = mid } else { hi = mid }
    }
    lo / omega0
}

/// How many times one pair's stiffness and damping per mass the highest mode of a
/// close-packed cluster of equal spheres carries: 4 for the infinite face-centred cubic
/// lattice with central contacts (its dynamical matrix peaks at 8 k / m against the pair's
/// 2 k / m; 3.74 for a block of 256 spheres). Contacts of one stiffness and one restitution
/// make the damping proportional to the stiffness, so that mode is a pair's with omega0 and
/// zeta both twice as large.
pub const CLOSE_PACKED_MODE_FACTOR: f64 = 4.0;

/// [`max_stable_step`] for the highest mode of a close-packed cluster of such contacts
/// ([`CLOSE_PACKED_MODE_FACTOR`]) [s].
pub fn cluster_stable_step(omega0: f64, zeta: f64, prediction: f64) -> f64 {
    let f = CLOSE_PACKED_MODE_FACTOR.sqrt();
    max_stable_step(f * omega0, f * zeta, prediction)
}

/// The restitution this integrator gives a free spring-dashpot collision (no adhesion, no
/// drag) of natural frequency omega0 and damping ratio `zeta`, at `w` = omega0 dt, the damping
/// seeing the velocity of [`max_stable_step`]'s `prediction`: the
/// rebound speed over the approach speed. `phase` in (0, 1] places the start of the last step
/// before contact: the gap there is `phase` times the distance the approach covers in a step.
/// A contact still closed after 100,000 steps counts as stuck, rebound 0 (the half step at
/// e = 0.01 and c = 10).
///
/// Stability is not accuracy. Near the stability limit one root of the step's map tends to
/// -1, a mode that flips sign every step and barely decays, and the overdamped contact
/// rebounds: at e = 0.01 (zeta = 0.826) and dt = t_c / 10, just inside the limit, the rebound
/// is 0.40 of the approach speed on average over entrance phases (up to 0.48) instead of 0.01;
/// at t_c / 12 it is 0.016, at t_c / 20 0.0103 and at t_c / 50 0.0101.
pub fn restitution_at_step(w: f64, zeta: f64, phase: f64, prediction: f64) -> f64 {
    // Units: omega0 = 1, approach speed 1, x the gap (negative in overlap).
    let (mut x, mut v, mut f) = (phase * w, -1.0f64, 0.0f64);
    let mut touched = false;
    for _ in 0..100_000 {
        let half_kick = 0.5 * w * f;
        v += half_kick;
        let predicted = v + half_kick * prediction;
        x += v * w;
        f = if x < 0.0 { -x - 2.0 * zeta * predicted } else { 0.0 };
        v += 0.5 * w * f;
        if x < 0.0 {
            touched = true;
        } else if touched {
            return v;
        }
    }
    // Still in contact: the overdamped contact creeps out at no speed worth the name.
    0.0
}

/// [`restitution_at_step`] averaged over 32 evenly spaced entrance phases: what a bed of such
/// contacts sees on average.
pub fn mean_restitution_at_step(w: f64, zeta: f64, prediction: f64) -> f64 {
    const PHASES: usize = 32;
    (0..PHASES).map(|j| restitution_at_step(w, zeta, (j as f64 + 0.5) / PHASES as f64, prediction)).sum::<f64>()
        / PHASES as f64
}

#[cfg(test)]
mod tests {
    use super::{CLOSE_PACKED_MODE_FACTOR, cluster_stable_step, max_stable_step, mean_restitution_at_step};

    const PREDICTED: f64 = 1.0;
    const HALF_STEP: f64 = 0.0;

    /// The scheme itself on one damped oscillator (m = k = 1): the amplitude after many steps.
    fn amplitude_after(dt: f64, zeta: f64, steps: usize, prediction: f64) -> f64 {
        let (mut x, mut v, gamma) = (1.0f64, 0.0f64, 2.0 * zeta);
        let mut f = -x;
        for _ in 0..steps {
            let half_kick = 0.5 * dt * f;
            v += half_kick;
            let predicted = v + half_kick * prediction;
            x += v * dt;
            f = -x - gamma * predicted;
            v += 0.5 * dt * f;
            if x.abs() > 1e6 {
                break;
            }
        }
        x.abs().max(v.abs())
    }

    #[test]
    fn the_stability_bound_separates_decay_from_growth_of_the_scheme() {
        for prediction in [PREDICTED, HALF_STEP] {
            assert!((max_stable_step(1.0, 0.0, prediction) - 2.0).abs() < 1e-12, "undamped velocity Verlet: w = 2");
            for e in [0.01f64, 0.1, 0.5, 0.9] {
                let zeta = damping_ratio(e);
                let bound = max_stable_step(1.0, zeta, prediction);
                let decays = amplitude_after(0.98 * bound, zeta, 20_000, prediction);
                assert!(decays < 1.0, "e = {e}, prediction {prediction}: decays below the bound");
                let grows = amplitude_after(1.05 * bound, zeta, 50_000, prediction);
                assert!(grows > 1e3, "e = {e}, prediction {prediction}: grows above it");
            }
        }
        let zeta = damping_ratio(0.01);
        let c_min = collision_time(zeta) / max_stable_step(1.0, zeta, PREDICTED);
        assert!((9.9..10.0).contains(&c_min), "e = 0.01 needs c >= {c_min}");
        let half_step = max_stable_step(1.0, zeta, HALF_STEP);
        assert!((0.94..0.945).contains(&half_step), "the half step takes w = {half_step}");
    }

    /// The highest mode of a close-packed cluster is a pair's with omega0 and zeta twice as
    /// large: at e = 0.01 it bounds the step to 0.27 of one pair's limit with the prediction,
    /// to 0.30 of it (1.89 times the predicted bound) with the half step. tests/engine.rs checks
    /// it on a block of spheres in the engine.
    #[test]
    fn a_close_packed_cluster_takes_about_a_quarter_of_the_pairs_step_with_the_prediction() {
        assert_eq!(CLOSE_PACKED_MODE_FACTOR, 4.0);
        let zeta = damping_ratio(0.01);
        let ratio = |p: f64| cluster_stable_step(1.0, zeta, p) / max_stable_step(1.0, zeta, p);
        assert!((0.26..0.27).contains(&ratio(PREDICTED)), "{}", ratio(PREDICTED));
        assert!((0.29..0.30).contains(&ratio(HALF_STEP)), "{}", ratio(HALF_STEP));
        let gain = cluster_stable_step(1.0, zeta, HALF_STEP) / cluster_stable_step(1.0, zeta, PREDICTED);
        assert!((1.88..1.89).contains(&gain), "{gain}");
    }

    /// The damping ratio of restitution `e` (Eq 27).
    fn damping_ratio(e: f64) -> f64 {
        -e.ln() / (std::f64::consts::PI.powi(2) + e.ln().powi(2)).sqrt()
    }

    /// The collision time of the unit oscillator (omega0 = 1) of damping ratio `zeta` (Eq 24).
    fn collision_time(zeta: f64) -> f64 {
        std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()
    }

    #[test]
    fn the_scheme_restitution_tends_to_e_and_departs_from_it_near_the_stability_limit() {
        for e in [0.01f64, 0.5, 0.9] {
            let zeta = damping_ratio(e);
            let tc = collision_time(zeta);
            let at = |c: f64| mean_restitution_at_step(tc / c, zeta, PREDICTED);
            assert!((at(2000.0) - e).abs() < 0.002 * e.max(0.1), "e = {e}: {} at c = 2000", at(2000.0));
            // First order in dt at worst: the error shrinks with c.
            assert!((at(100.0) - e).abs() < (at(30.0) - e).abs(), "e = {e}");
        }
        let zeta = damping_ratio(0.01);
        let tc = collision_time(zeta);
        let near_limit = mean_restitution_at_step(tc / 10.0, zeta, PREDICTED);
        assert!(near_limit > 0.3, "e = 0.01 at c = 10 rebounds at {near_limit}");
        let at_20 = mean_restitution_at_step(tc / 20.0, zeta, PREDICTED);
        assert!((0.0100..0.0106).contains(&at_20), "e = 0.01 at c = 20: {at_20}");
        // The half step's lag damps more: 8 % low at c = 400; at c = 20 the contact all but
        // sticks, at c = 10 it does not leave within 100,000 steps.
        let half = |c: f64| mean_restitution_at_step(tc / c, zeta, HALF_STEP);
        assert_eq!(half(10.0), 0.0);
        assert!((half(2000.0) - 0.01).abs() < 0.0005, "{}", half(2000.0));
        assert!((0.009..0.0095).contains(&half(400.0)), "{}", half(400.0));
        assert!(half(20.0) < 0.001, "{}", half(20.0));
    }

    /// Velocity Verlet carrying a unit mass from `(x, v)` under `force` (of its `potential`)
    /// with step `dt` until `done(x, v)`: the energy after over the energy before.
    fn verlet_energy_ratio(
        potential: impl Fn(f64) -> f64,
        force: impl Fn(f64) -> f64,
        (mut x, mut v): (f64, f64),
        dt: f64,
        done: impl Fn(f64, f64) -> bool,
    ) -> f64 {
        let energy = |x: f64, v: f64| 0.5 * v * v + potential(x);
        let before = energy(x, v);
        let mut f = force(x);
        while !done(x, v) {
            v += 0.5 * dt * f;
            x += v * dt;
            f = force(x);
            v += 0.5 * dt * f;
        }
        energy(x, v) / before
    }

    /// Velocity Verlet bouncing a unit mass off the wall F = exp(-x) (kappa = 1, the double
    /// layer's form) with the energy that turns it where the wall's stiffness is 1, so that
    /// `w` = dt is radians of the wall's oscillation per step at the turning point, entering at
    /// `phase` of a step: the energy after the bounce over the energy before.
    fn exponential_wall_bounce(w: f64, phase: f64) -> f64 {
        let wall = |x: f64| (-x).exp();
        let start = (8.0 + phase * w * 2f64.sqrt(), -(2f64.sqrt()));
        verlet_energy_ratio(wall, wall, start, w, |x, v| x > 8.0 && v > 0.0)
    }

    /// The figures behind `model::WALL_TIME_SCALE`: the largest gain of energy over 32 entrance
    /// phases is 0.2 % at one radian of the wall's oscillation per step, 6 % at 1.4, 50 % at 1.8.
    #[test]
    fn verlet_bounces_off_an_exponential_wall_within_two_tenths_of_a_percent_at_one_radian_per_step() {
        let worst = |w: f64| (0..32).map(|j| exponential_wall_bounce(w, (j as f64 + 0.5) / 32.0)).fold(0.0, f64::max);
        assert!(worst(1.0) < 1.003, "{}", worst(1.0));
        assert!((1.04..1.08).contains(&worst(1.4)), "{}", worst(1.4));
        assert!(worst(1.8) > 1.4, "{}", worst(1.8));
    }

    /// Velocity Verlet carrying a unit mass at `speed` over the barrier U = sech^2 x (height 1,
    /// a Debye length of 1; its steepest stiffness |dF/dx| is 2, at the top), with `w` radians
    /// of sqrt(2) per step, entering at `phase` of a step: the energy after the crossing (or
    /// the reflection) over the energy before.
    fn barrier_crossing(w: f64, speed: f64, phase: f64) -> f64 {
        let dt = w / 2f64.sqrt();
        let (potential, force) = (|x: f64| 1.0 / x.cosh().powi(2), |x: f64| 2.0 * x.tanh() / x.cosh().powi(2));
        verlet_energy_ratio(potential, force, (-12.0 - phase * speed * dt, speed), dt, |x, _| x.abs() >= 16.0)
    }

    /// The figures behind `model::CROSSING_WALL_TIME_SCALE`: over approach speeds from half the
    /// top's sqrt(2) to three times it and 16 entrance phases, the largest change of energy is
    /// about 25 % at one radian of the top's oscillation per step, 1.8 % at half a radian and
    /// 0.04 % at a third.
    #[test]
    fn verlet_crosses_a_barrier_within_a_tenth_of_a_percent_at_a_third_of_a_radian_per_step() {
        let speeds = [0.7, 1.0, 1.3, 1.38, 1.4, 1.42, 1.45, 1.5, 1.6, 1.8, 2.0, 2.5, 3.0, 4.0];
        let worst = |w: f64| {
            let mut worst = 0.0f64;
            for &s in &speeds {
                for j in 0..16 {
                    worst = worst.max((barrier_crossing(w, s, j as f64 / 16.0) - 1.0).abs());
                }
            }
            worst
        };
        assert!(worst(1.0) > 0.15, "{}", worst(1.0));
        assert!((0.01..0.03).contains(&worst(0.5)), "{}", worst(0.5));
        assert!(worst(1.0 / 3.0) < 1e-3, "{}", worst(1.0 / 3.0));
    }
}
