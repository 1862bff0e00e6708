//! The adhesive force the simulation applies (Eq 12), with the in-contact rule and a cutoff
//! (PHYSICS.md items 7-8).

use super::GapLaw;
use super::double_layer::DoubleLayer;
use super::van_der_waals::VanDerWaals;

/// The bare superposition of Eq 12, F_adh = F_vdW - F_EDL, with either term switched off;
/// between two spheres ([`VanDerWaals`]) or a sphere and a wall
/// ([`crate::physics::van_der_waals::SpherePlane`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceForces<V = VanDerWaals> {
    pub van_der_waals: Option<V>,
    pub double_layer: Option<DoubleLayer>,
}

impl<V: GapLaw + Copy> SurfaceForces<V> {
    /// F_adh(d) of Eq 12 [N]: positive for net attraction, negative for net repulsion.
    pub fn adhesion(&self, gap: f64) -> f64 {
        -self.force(gap)
    }
}

impl<V: GapLaw + Copy> GapLaw for SurfaceForces<V> {
    fn energy(&self, gap: f64) -> f64 {
        self.van_der_waals.map_or(0.0, |l| l.energy(gap)) + self.double_layer.map_or(0.0, |l| l.energy(gap))
    }

    fn force(&self, gap: f64) -> f64 {
        self.van_der_waals.map_or(0.0, |l| l.force(gap)) + self.double_layer.map_or(0.0, |l| l.force(gap))
    }
}

/// The applied adhesion law:
///
/// - overlap (d < 0): held at its d = 0 value, as MercuryDPM's adhesive species do, since
///   Eq 5 diverges at an overlap of 0.1 nm while overlaps reach R_min / 4 (Eq 25);
/// - 0 <= d < d_c: F_adh(d) - F_adh(d_c), shifted so the force is continuous at the cutoff;
/// - d >= d_c: zero.
///
/// The energy is the matching shifted-force potential, so `force == -dU/dd` everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adhesion<V = VanDerWaals> {
    pub bare: SurfaceForces<V>,
    /// Cutoff gap d_c [m].
    pub cutoff: f64,
    /// F_adh(d_c) [N], subtracted inside the cutoff.
    shift: f64,
    /// U_bare(d_c) [J].
    energy_at_cutoff: f64,
}

impl<V: GapLaw + Copy> Adhesion<V> {
    pub fn new(bare: SurfaceForces<V>, cutoff: f64) -> Self {
        Adhesion { bare, cutoff, shift: bare.adhesion(cutoff), energy_at_cutoff: bare.energy(cutoff) }
    }

    /// The applied adhesive force [N], positive for attraction.
    pub fn adhesion(&self, gap: f64) -> f64 {
        -self.force(gap)
    }

    /// F_adh(d_c) [N], subtracted between contact and cutoff.
    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// The force held while in contact, F_adh(0) - F_adh(d_c) [N], positive for attraction.
    pub fn in_contact(&self) -> f64 {
        self.bare.adhesion(0.0) - self.shift
    }
}

impl<V: GapLaw + Copy> GapLaw for Adhesion<V> {
    fn energy(&self, gap: f64) -> f64 {
        if gap >= self.cutoff {
            0.0
        } else if gap >= 0.0 {
            self.bare.energy(gap) - self.energy_at_cutoff - (gap - self.cutoff) * self.shift
        } else {
            self.energy(0.0) + gap * self.in_contact()
        }
    }

    fn force(&self, gap: f64) -> f64 {
        if gap >= self.cutoff {
            0.0
        } else if gap >= 0.0 {
            -(self.bare.adhesion(gap) - self.shift)
        } else {
            -self.in_contact()
        }
    }
}

/// The smallest gap d_c [m] beyond which |F_adh| stays below `threshold` [N], searched up to
/// `max_gap` [m]. Beyond the double layer's few Debye lengths the force is van der Waals
/// alone and falls monotonically, so a geometric scan brackets the last crossing and a
/// bisection refines it.
pub fn cutoff_gap<V: GapLaw + Copy>(bare: &SurfaceForces<V>, threshold: f64, max_gap: f64) -> f64 {
    let mut last_above = 0.0;
    let mut d = 1e-11;
    while d < max_gap {
        if bare.adhesion(d).abs() > threshold {
            last_above = d;
        }
        d *= 1.02;
    }
    if last_above == 0.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (last_above, (last_above * 1.02).min(max_gap));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if bare.adhesion(mid).abs() > threshold {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// A stable rest outside contact: where the net force turns from repulsive to attractive
/// with growing gap (the outer edge of the double-layer barrier, PHYSICS.md item 9), a
/// pair sits in a well of stiffness dF_adh/dd. Verlet must resolve its oscillation as well as
/// the contact's, so the time step counts it beside Eq 24. Returns (gap [m], stiffness [N/m])
/// of the stiffest such well below `max_gap`.
pub fn secondary_minimum<V: GapLaw + Copy>(bare: &SurfaceForces<V>, max_gap: f64) -> Option<(f64, f64)> {
    let mut best: Option<(f64, f64)> = None;
    let (mut d, mut f) = (1e-12, bare.adhesion(1e-12));
    while d < max_gap {
        let next = d * 1.01;
        let g = bare.adhesion(next);
        if f < 0.0 && g >= 0.0 {
            let (mut lo, mut hi) = (d, next);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if bare.adhesion(mid) < 0.0 { lo = mid } else { hi = mid }
            }
            let h = hi * 1e-4;
            let stiffness = (bare.adhesion(hi + h) - bare.adhesion(hi - h)) / (2.0 * h);
            if best.is_none_or(|b| stiffness > b.1) {
                best = Some((hi, stiffness));
            }
        }
        (d, f) = (next, g);
    }
    best
}

/// The steepest wall of the law between contact and `max_gap`: where the net force pushes the
/// surfaces apart the harder the closer they come (the double layer), it acts on an
/// approaching pair as a spring of stiffness dF_adh/dd > 0. Returns (gap [m], stiffness
/// [N/m]) of the largest such slope, from the slope at 160 gaps per decade between 1e-12 m
/// and `max_gap` refined by a golden-section search, or `None` where the law has no wall.
pub fn steepest_wall<V: GapLaw + Copy>(bare: &SurfaceForces<V>, max_gap: f64) -> Option<(f64, f64)> {
    let slope = |d: f64| {
        let h = d * 1e-4;
        (bare.adhesion(d + h) - bare.adhesion(d - h)) / (2.0 * h)
    };
    let step = 10f64.powf(1.0 / 160.0);
    let mut best = (0.0, 0.0);
    let mut d = 1e-12;
    while d < max_gap {
        let s = slope(d);
        if s > best.1 {
            best = (d, s);
        }
        d *= step;
    }
    if best.1 <= 0.0 {
        return None;
    }
    let (mut lo, mut hi) = (best.0 / step, (best.0 * step).min(max_gap));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if slope(a) > slope(b) { hi = b } else { lo = a }
    }
    let d = 0.5 * (lo + hi);
    let s = slope(d);
    Some(if s > best.1 { (d, s) } else { best })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::material::{hamaker_constant, tests::table1};
    use crate::physics::testing::{assert_force_is_minus_energy_gradient, gaps_nm_0_05_to_100};
    use approx::assert_relative_eq;

    fn bare(i: usize, j: usize, r1: f64, r2: f64) -> SurfaceForces {
        let (m, fluid) = table1();
        let (rc1, rc2) = (r1 / 10.0, r2 / 10.0);
        SurfaceForces {
            van_der_waals: Some(VanDerWaals { hamaker: hamaker_constant(&m[i], &m[j], &fluid), r1: rc1, r2: rc2 }),
            double_layer: Some(DoubleLayer::new(
                rc1,
                rc2,
                fluid.permittivity,
                fluid.debye_parameter(),
                m[i].surface_potential,
                m[j].surface_potential,
            )),
        }
    }

    #[test]
    fn force_is_minus_energy_gradient_for_every_pair_and_size_ratio() {
        for i in 0..3 {
            for j in i..3 {
                for ratio in [1.0, 2.0, 5.0, 10.0] {
                    let law = bare(i, j, 0.75e-6, 0.75e-6 * ratio);
                    assert_force_is_minus_energy_gradient(
                        &law,
                        &gaps_nm_0_05_to_100(),
                        &format!("F_adh {i}-{j} x{ratio}"),
                    );
                    let applied = Adhesion::new(law, 80e-9);
                    let gaps: Vec<f64> =
                        gaps_nm_0_05_to_100().into_iter().filter(|&d| (d - 80e-9).abs() > 1e-10).collect();
                    assert_force_is_minus_energy_gradient(&applied, &gaps, &format!("applied {i}-{j} x{ratio}"));
                }
            }
        }
    }

    /// The same for a sphere and a wall (Eq 5 and 8 with the second radius infinite), bare and
    /// applied, for every particle material against every wall material.
    #[test]
    fn the_sphere_plane_force_is_minus_its_energy_gradient_for_every_wall() {
        use crate::physics::pair::{MaterialPair, SurfaceTerms};
        let (m, fluid) = table1();
        for i in 0..3 {
            for w in 0..3 {
                for r in [0.75e-6, 7.5e-6] {
                    let law = MaterialPair::new(&m[i], &m[w], &fluid).plane_forces(r, SurfaceTerms::ALL);
                    let what = format!("sphere {i} on wall {w}, R = {r:e} m");
                    assert_force_is_minus_energy_gradient(&law, &gaps_nm_0_05_to_100(), &what);
                    let applied = Adhesion::new(law, 80e-9);
                    let gaps: Vec<f64> =
                        gaps_nm_0_05_to_100().into_iter().filter(|&d| (d - 80e-9).abs() > 1e-10).collect();
                    assert_force_is_minus_energy_gradient(&applied, &gaps, &format!("applied, {what}"));
                }
            }
        }
    }

    /// Where the double layer is dropped as negligible, it is far below the last bit of the
    /// van der Waals force, for every pair of materials and the paper's range of radii.
    #[test]
    fn the_double_layer_is_dropped_only_below_the_last_bit_of_the_net_force() {
        use crate::physics::double_layer::{FIXED_LAYER_THICKNESS, NEGLIGIBLE_DECAY};
        for i in 0..3 {
            for j in i..3 {
                for (r1, r2) in [(0.75e-6, 0.75e-6), (0.75e-6, 7.5e-6), (7.5e-6, 7.5e-6)] {
                    let law = bare(i, j, r1, r2);
                    let dl = law.double_layer.unwrap();
                    let gap = FIXED_LAYER_THICKNESS + NEGLIGIBLE_DECAY / dl.kappa;
                    let dropped = dl.kappa * dl.energy_scale * (-NEGLIGIBLE_DECAY).exp();
                    let vdw = law.van_der_waals.unwrap().force(gap).abs();
                    assert!(dropped < 1e-20 * vdw, "{i}-{j} {r1:e} {r2:e}: {dropped:e} N against {vdw:e} N");
                    assert_eq!(dl.force(gap * 1.001), 0.0);
                }
            }
        }
    }

    #[test]
    fn applied_force_is_continuous_at_contact_and_cutoff() {
        let law = Adhesion::new(bare(0, 0, 0.8e-6, 0.8e-6), 50e-9);
        assert_eq!(law.adhesion(-1e-7), law.adhesion(0.0));
        // The bare law is steep at contact (|dF/dd| ~ 1e2 N/m): compare within 1e-18 m.
        assert_relative_eq!(law.adhesion(-1e-18), law.adhesion(1e-18), max_relative = 1e-6);
        assert!(law.adhesion(50e-9 - 1e-15).abs() < 1e-12 * law.in_contact());
        assert_eq!(law.adhesion(50e-9), 0.0);
        assert_relative_eq!(law.energy(50e-9 - 1e-15), 0.0, epsilon = 1e-30);
    }

    #[test]
    fn clinker_pair_has_a_repulsive_window_near_contact() {
        // PHYSICS.md item 9: for 1-1 pairs of R ~ 1 um the double layer wins between about 0.19 and 1.12 nm.
        let law = bare(0, 0, 1e-6, 1e-6);
        let gaps: Vec<f64> = (1..400).map(|i| i as f64 * 0.005e-9).collect();
        let repulsive: Vec<f64> = gaps.iter().copied().filter(|&d| law.adhesion(d) < 0.0).collect();
        let (start, end) = (repulsive[0], *repulsive.last().unwrap());
        assert!((start - 0.19e-9).abs() < 0.03e-9, "window starts at {start:e}");
        assert!((end - 1.12e-9).abs() < 0.05e-9, "window ends at {end:e}");
        assert!(law.adhesion(0.0) > 0.0 && law.adhesion(2e-9) > 0.0);
    }

    #[test]
    fn clinker_pair_rests_in_a_well_at_the_outer_edge_of_the_barrier() {
        let law = bare(0, 0, 1e-6, 1e-6);
        let (gap, stiffness) = secondary_minimum(&law, 100e-9).expect("a well");
        assert!((gap - 1.12e-9).abs() < 0.05e-9, "well at {gap:e}");
        assert!(law.adhesion(gap * 0.99) < 0.0 && law.adhesion(gap * 1.01) > 0.0);
        assert!(stiffness > 0.0);
        let vdw_only = SurfaceForces { double_layer: None, ..law };
        assert_eq!(secondary_minimum(&vdw_only, 100e-9), None);
    }

    /// The double layer alone is an exponential wall, F = F0 exp(-kappa d) (Eq 8 at large
    /// Debye parameter), steepest at contact, kappa F0; van der Waals alone has none.
    #[test]
    fn the_double_layer_alone_is_a_wall_steepest_at_contact() {
        let law = bare(0, 0, 1e-6, 1e-6);
        let dl_only = SurfaceForces { van_der_waals: None, ..law };
        let (gap, k) = steepest_wall(&dl_only, 100e-9).expect("a wall");
        let dl = dl_only.double_layer.unwrap();
        assert!(gap < 1e-11, "steepest at {gap:e} m");
        // The scan starts at 1e-12 m, where the slope is kappa F0 exp(-kappa 1e-12).
        assert_relative_eq!(k, dl.kappa * dl_only.adhesion(0.0).abs(), max_relative = 5e-3);
        assert_eq!(steepest_wall(&SurfaceForces { double_layer: None, ..law }, 100e-9), None);
        // With both terms the wall is the barrier's, at least as steep as the well it ends in.
        let (_, well) = secondary_minimum(&law, 100e-9).unwrap();
        assert!(steepest_wall(&law, 100e-9).unwrap().1 >= well);
    }

    #[test]
    fn cutoff_gap_brackets_the_threshold() {
        let law = bare(0, 0, 0.8e-6, 0.8e-6);
        let threshold = 1e-3 * law.adhesion(0.0);
        let dc = cutoff_gap(&law, threshold, 10e-6);
        assert_relative_eq!(law.adhesion(dc), threshold, max_relative = 1e-6);
        assert!(law.adhesion(2.0 * dc) < threshold);
    }
}
