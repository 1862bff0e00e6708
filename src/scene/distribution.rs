//! Particle size distributions by number, sampled from the scene's seeded generator.

use super::schema::RadiusDistribution;
use crate::physics::constants::UM;
use rand::Rng;
use rand_distr::{Distribution as _, LogNormal};

/// A validated size distribution, radii in metres.
#[derive(Debug, Clone)]
pub enum Distribution {
    Uniform {
        min: f64,
        max: f64,
    },
    /// Log-normal truncated to [min, max] by rejection.
    Lognormal {
        law: LogNormal<f64>,
        min: f64,
        max: f64,
    },
    /// Cumulative number fraction `cdf[i]` at radius `radius[i]`, both increasing.
    Table {
        radius: Vec<f64>,
        cdf: Vec<f64>,
    },
}

impl Distribution {
    pub fn from_spec(spec: &RadiusDistribution) -> Result<Self, String> {
        let range = |min: f64, max: f64| {
            if min > 0.0 && min <= max && max.is_finite() {
                Ok((min * UM, max * UM))
            } else {
                Err(format!("need 0 < min_um <= max_um, got min_um = {min}, max_um = {max}"))
            }
        };
        match *spec {
            RadiusDistribution::Uniform { min_um, max_um } => {
                let (min, max) = range(min_um, max_um)?;
                Ok(Distribution::Uniform { min, max })
            }
            RadiusDistribution::Lognormal { median_um, sigma, min_um, max_um } => {
                let (min, max) = range(min_um, max_um)?;
                if !(median_um > 0.0 && sigma > 0.0 && sigma.is_finite()) {
                    return Err(format!("need median_um > 0 and sigma > 0, got {median_um}, {sigma}"));
                }
                let law = LogNormal::new((median_um * UM).ln(), sigma).map_err(|e| e.to_string())?;
                let mass = law_mass(median_um * UM, sigma, min, max);
                if mass < 1e-6 {
                    return Err(format!("[{min_um}, {max_um}] um holds only {mass:.1e} of this log-normal"));
                }
                Ok(Distribution::Lognormal { law, min, max })
            }
            RadiusDistribution::Table { ref radius_um, ref cumulative_fraction } => {
                let ok = radius_um.len() >= 2
                    && radius_um.len() == cumulative_fraction.len()
                    && radius_um[0] > 0.0
                    && radius_um.windows(2).all(|w| w[1] > w[0])
                    && cumulative_fraction.windows(2).all(|w| w[1] >= w[0])
                    && cumulative_fraction[0] == 0.0
                    && *cumulative_fraction.last().unwrap() == 1.0;
                if !ok {
                    return Err("radius_um must increase from > 0, cumulative_fraction must rise from 0 to 1, same lengths >= 2".into());
                }
                Ok(Distribution::Table {
                    radius: radius_um.iter().map(|r| r * UM).collect(),
                    cdf: cumulative_fraction.clone(),
                })
            }
        }
    }

    /// Smallest and largest radius it can produce [m].
    pub fn bounds(&self) -> (f64, f64) {
        match self {
            Distribution::Uniform { min, max } | Distribution::Lognormal { min, max, .. } => (*min, *max),
            Distribution::Table { radius, .. } => (radius[0], *radius.last().unwrap()),
        }
    }

    pub fn sample(&self, rng: &mut impl Rng) -> f64 {
        match self {
            Distribution::Uniform { min, max } => min + (max - min) * rng.random::<f64>(),
            Distribution::Lognormal { law, min, max } => loop {
                let r = law.sample(rng);
                if r >= *min && r <= *max {
                    break r;
                }
            },
            Distribution::Table { radius, cdf } => {
                let u: f64 = rng.random();
                let i = cdf.partition_point(|&c| c < u).clamp(1, cdf.len() - 1);
                let t = if cdf[i] > cdf[i - 1] { (u - cdf[i - 1]) / (cdf[i] - cdf[i - 1]) } else { 0.0 };
                radius[i - 1] + t * (radius[i] - radius[i - 1])
            }
        }
    }
}

/// Probability mass of a log-normal in [min, max], by the error function.
fn law_mass(median: f64, sigma: f64, min: f64, max: f64) -> f64 {
    let cdf = |r: f64| 0.5 * (1.0 + erf((r / median).ln() / (sigma * std::f64::consts::SQRT_2)));
    cdf(max) - cdf(min)
}

/// Abramowitz and Stegun 7.1.26 (|error| < 1.5e-7), enough to reject empty truncations.
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    (1.0 - poly * (-x * x).exp()).copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn samples_stay_in_bounds_and_follow_the_table() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let t = Distribution::from_spec(&RadiusDistribution::Table {
            radius_um: vec![1.0, 2.0, 4.0],
            cumulative_fraction: vec![0.0, 0.5, 1.0],
        })
        .unwrap();
        let n = 20000;
        let below2 = (0..n).map(|_| t.sample(&mut rng)).filter(|r| {
            assert!(*r >= 1e-6 && *r <= 4e-6);
            *r < 2e-6
        });
        let frac = below2.count() as f64 / n as f64;
        assert!((frac - 0.5).abs() < 0.02, "{frac}");
        let l = Distribution::from_spec(&RadiusDistribution::Lognormal {
            median_um: 2.0,
            sigma: 0.5,
            min_um: 0.8,
            max_um: 7.5,
        })
        .unwrap();
        for _ in 0..1000 {
            let r = l.sample(&mut rng);
            assert!((0.8e-6..=7.5e-6).contains(&r));
        }
    }

    #[test]
    fn bad_ranges_are_refused() {
        assert!(Distribution::from_spec(&RadiusDistribution::Uniform { min_um: -1.0, max_um: 2.0 }).is_err());
        assert!(Distribution::from_spec(&RadiusDistribution::Uniform { min_um: 3.0, max_um: 2.0 }).is_err());
        assert!(
            Distribution::from_spec(&RadiusDistribution::Lognormal {
                median_um: 1.0,
                sigma: 0.1,
                min_um: 50.0,
                max_um: 60.0
            })
            .is_err()
        );
    }
}
