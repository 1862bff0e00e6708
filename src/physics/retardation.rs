//! Flatt's retardation function f_R (Eq 4).
//!
//! f_R(h) = (m1 h^2 + m2 h + m3) exp(-m4 h) + m5 exp(-m6 h), with h in **nanometres**
//! (PHYSICS.md item 1: the paper's "E-9" factors are a transcription error; read literally
//! they give f_R ~ 1e-9 and switch van der Waals off).

use super::constants::NM;

const M1: f64 = 0.00017; // nm^-2
const M2: f64 = -0.01163; // nm^-1
const M3: f64 = 0.92551;
const M4: f64 = 0.03237; // nm^-1
const M5: f64 = 0.08743;
const M6: f64 = 0.00270; // nm^-1

/// f_R at distance `h` [m] (Eq 4), dimensionless.
pub fn retardation(h: f64) -> f64 {
    let x = h / NM;
    (M1 * x * x + M2 * x + M3) * (-M4 * x).exp() + M5 * (-M6 * x).exp()
}

/// f_R and df_R/dh [1/m] at distance `h` [m], from one pair of exponentials: the force needs
/// both, and the exponentials are most of the law's cost. f_R is the same bits as
/// [`retardation`].
pub fn retardation_with_derivative(h: f64) -> (f64, f64) {
    let x = h / NM;
    let poly = M1 * x * x + M2 * x + M3;
    let dpoly = 2.0 * M1 * x + M2;
    let (e4, e6) = ((-M4 * x).exp(), (-M6 * x).exp());
    let per_nm = (dpoly - M4 * poly) * e4 - M5 * M6 * e6;
    (poly * e4 + M5 * e6, per_nm / NM)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn check_values_of_physics_md() {
        assert_relative_eq!(retardation(0.0), 1.01294, max_relative = 1e-6);
        assert_relative_eq!(retardation(1e-9), 0.97213, max_relative = 1e-5);
        assert_relative_eq!(retardation(10e-9), 0.68284, max_relative = 1e-5);
        assert_relative_eq!(retardation(100e-9), 0.12419, max_relative = 1e-4);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        for h_nm in [0.05, 0.1, 0.5, 1.0, 5.0, 20.0, 100.0, 500.0] {
            let h = h_nm * 1e-9;
            let step = h * 1e-5;
            let numeric = (retardation(h + step) - retardation(h - step)) / (2.0 * step);
            let (value, derivative) = retardation_with_derivative(h);
            assert_eq!(value.to_bits(), retardation(h).to_bits());
            assert_relative_eq!(derivative, numeric, max_relative = 1e-6);
        }
    }
}
