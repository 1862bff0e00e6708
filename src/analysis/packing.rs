//! Packing density per height level, computed exactly: the volume of each sphere inside each
//! slab (integrated spherical caps), minus, for every overlapping pair, the part of their
//! lens inside the slab, so that overlapping volume is counted once, and minus the part of a
//! sphere that a side wall's plane cuts off, which lies outside the box.
//!
//! The lens cross-section at height z is the intersection of the two spheres' discs, whose
//! area is closed-form; its integral over the slab is done by Gauss-Legendre quadrature
//! broken where the cross-section changes form (about 1e-7 of the lens volume) where a slab
//! boundary cuts the lens, and by the closed-form lens volume where it lies wholly inside one
//! slab. Of a cut lens, the highest slab takes what the others leave of the closed form.

use crate::frame::{Contact, Frame, Particles};
use serde::Serialize;
use std::f64::consts::PI;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Level {
    pub z_min_m: f64,
    pub z_max_m: f64,
    pub packing_density: f64,
    /// Particles whose centre lies in the level.
    pub particles: usize,
    /// Packing density of each material's spheres alone (lenses between unlike materials
    /// split half and half).
    pub by_material: Vec<f64>,
}

/// The box's cross-section, over which the levels' volumes are taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// [m^2]
    pub area: f64,
    /// The box's x and y sizes [m] where its sides are walls: a sphere's part beyond one lies
    /// outside the box. `None` where the sides are periodic (that part is inside the box,
    /// across the opposite side) or no walls bound the footprint.
    pub side_walls: Option<[f64; 2]>,
}

impl Footprint {
    /// The footprint of a box of `size` [m], its sides walls unless periodic.
    pub fn of_box(size: [f64; 3], periodic_sides: bool) -> Footprint {
        Footprint { area: size[0] * size[1], side_walls: (!periodic_sides).then_some([size[0], size[1]]) }
    }

    /// The footprint of a recorded run: its box, and whether its sides were periodic from the
    /// header's `periodic_sides` (walls where the key is absent).
    pub fn of_run(size: [f64; 3], metadata: &std::collections::BTreeMap<String, String>) -> Footprint {
        Footprint::of_box(size, metadata.get("periodic_sides").is_some_and(|v| v == "true"))
    }

    /// A footprint of `area` [m^2] that no wall cuts.
    pub fn open(area: f64) -> Footprint {
        Footprint { area, side_walls: None }
    }
}

/// How a level's packing density counts the solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Measure {
    /// The exact volume of the union of the spheres inside the slab: each sphere's part in it,
    /// less the part of every overlap lens in it ([`profile`]).
    #[default]
    Exact,
    /// Each sphere's whole volume in the slab that holds its centre, overlaps counted twice: the
    /// coarse-graining statistics of MercuryDPM with a bin (Heaviside) kernel along z, and what
    /// a count of particles per height gives ([`centre_profile`]).
    Centre,
}

/// The packing profile by `measure` ([`profile`] or [`centre_profile`]).
pub fn profile_by(
    measure: Measure,
    frame: &Frame,
    particles: &Particles,
    materials: usize,
    footprint: Footprint,
    slabs: Slabs,
) -> Vec<Level> {
    match measure {
        Measure::Exact => profile(frame, particles, materials, footprint, slabs),
        Measure::Centre => centre_profile(frame, particles, materials, footprint, slabs),
    }
}

/// Equal height slabs, the levels of a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slabs {
    /// Bottom of the lowest slab [m].
    pub z_min_m: f64,
    /// Top of the highest slab [m].
    pub z_max_m: f64,
    pub levels: usize,
}

impl Slabs {
    /// `levels` equal slabs between `z_min_m` and `z_max_m` [m].
    pub fn new(z_min_m: f64, z_max_m: f64, levels: usize) -> Slabs {
        Slabs { z_min_m, z_max_m, levels }
    }

    /// [m]
    fn thickness(&self) -> f64 {
        (self.z_max_m - self.z_min_m) / self.levels as f64
    }

    /// The index of the slab holding height `z` [m], as a float: negative below the slabs,
    /// `levels` or more above them.
    fn index_of(&self, z: f64) -> f64 {
        ((z - self.z_min_m) / self.thickness()).floor()
    }

    /// The slabs as levels with nothing in them yet.
    fn empty_levels(&self, materials: usize) -> Vec<Level> {
        let dz = self.thickness();
        (0..self.levels)
            .map(|l| Level {
                z_min_m: self.z_min_m + l as f64 * dz,
                z_max_m: self.z_min_m + (l + 1) as f64 * dz,
                packing_density: 0.0,
                particles: 0,
                by_material: vec![0.0; materials],
            })
            .collect()
    }
}

/// The packing profile over `slabs` and `footprint`, each sphere's whole volume 4/3 pi R^3
/// counted in the slab of its centre ([`Measure::Centre`]), walls or not.
pub fn centre_profile(
    frame: &Frame,
    particles: &Particles,
    materials: usize,
    footprint: Footprint,
    slabs: Slabs,
) -> Vec<Level> {
    let mut out = slabs.empty_levels(materials);
    for (i, p) in frame.position.iter().enumerate() {
        let l = slabs.index_of(p[2]);
        if l >= 0.0 && (l as usize) < slabs.levels {
            let lev = &mut out[l as usize];
            lev.particles += 1;
            lev.by_material[particles.material[i] as usize] += 4.0 / 3.0 * PI * particles.radius[i].powi(3);
        }
    }
    normalise(&mut out, footprint.area * slabs.thickness());
    out
}

/// Solid volumes per level to fractions of the slab volume `slab` [m^3].
fn normalise(levels: &mut [Level], slab: f64) {
    for lev in levels {
        for v in &mut lev.by_material {
            *v /= slab;
        }
        lev.packing_density = lev.by_material.iter().sum();
    }
}

/// Volume of the sphere of centre height `c`, radius `r` lying in the slab [z0, z1] [m^3].
pub fn sphere_in_slab(c: f64, r: f64, z0: f64, z1: f64) -> f64 {
    let u0 = (z0 - c).clamp(-r, r);
    let u1 = (z1 - c).clamp(-r, r);
    let prim = |u: f64| r * r * u - u * u * u / 3.0;
    PI * (prim(u1) - prim(u0))
}

/// Area of the intersection of two discs of radii `r1`, `r2` whose centres are `d` apart.
pub fn disc_intersection(r1: f64, r2: f64, d: f64) -> f64 {
    if r1 <= 0.0 || r2 <= 0.0 || d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        return PI * r1.min(r2).powi(2);
    }
    let a1 = ((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1)).clamp(-1.0, 1.0).acos();
    let a2 = ((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2)).clamp(-1.0, 1.0).acos();
    let k = ((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2)).max(0.0).sqrt();
    r1 * r1 * a1 + r2 * r2 * a2 - 0.5 * k
}

const GAUSS_X: [f64; 8] = [
    -0.960_289_856_497_536_3,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GAUSS_W: [f64; 8] = [
    0.101_228_536_290_376_3,
    0.222_381_034_453_374_5,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// Volume of the whole lens shared by two spheres whose centres are `d` apart [m^3]:
/// pi (R1 + R2 - d)^2 (d^2 + 2 d (R1 + R2) - 3 (R1 - R2)^2) / (12 d).
pub fn lens_volume(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        return 4.0 / 3.0 * PI * r1.min(r2).powi(3);
    }
    PI * (r1 + r2 - d).powi(2) * (d * d + 2.0 * d * (r1 + r2) - 3.0 * (r1 - r2).powi(2)) / (12.0 * d)
}

/// Heights [m] between which the lens of two overlapping spheres at distance `d` lies. The
/// lens is inside the cylinder on its intersection circle (radius a) that reaches the two cap
/// tips, h1 beyond the circle's plane on one side and h2 on the other; that cylinder's height
/// range is far tighter than the spheres' for the thin lenses of contacts, so that most lenses
/// take the closed form and the rest a short quadrature.
fn lens_height_range(p1: [f64; 3], r1: f64, p2: [f64; 3], r2: f64, d: f64) -> (f64, f64) {
    let spheres = ((p1[2] - r1).max(p2[2] - r2), (p1[2] + r1).min(p2[2] + r2));
    let Some(c) = IntersectionCircle::of(p1, r1, p2, r2, d) else { return spheres };
    let (lo, hi) = ((c.h1 * c.nz).min(-c.h2 * c.nz), (c.h1 * c.nz).max(-c.h2 * c.nz));
    (spheres.0.max(c.centre_z + lo - c.reach), spheres.1.min(c.centre_z + hi + c.reach))
}

/// The circle where two overlapping spheres at distance `d` intersect, seen from above.
struct IntersectionCircle {
    /// Height of its centre [m].
    centre_z: f64,
    /// Vertical reach of the circle about its centre, a sqrt(1 - nz^2) [m].
    reach: f64,
    /// z component of the unit vector from sphere 1 to sphere 2.
    nz: f64,
    /// Heights of the two caps beyond the circle's plane, sphere 1's and sphere 2's [m].
    h1: f64,
    h2: f64,
}

impl IntersectionCircle {
    fn of(p1: [f64; 3], r1: f64, p2: [f64; 3], r2: f64, d: f64) -> Option<IntersectionCircle> {
        if d <= (r1 - r2).abs() || d >= r1 + r2 {
            return None;
        }
        let x1 = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
        let a = (r1 * r1 - x1 * x1).max(0.0).sqrt();
        let nz = (p2[2] - p1[2]) / d;
        Some(IntersectionCircle {
            centre_z: p1[2] + x1 * nz,
            reach: a * (1.0 - nz * nz).max(0.0).sqrt(),
            nz,
            h1: r1 - x1,
            h2: r2 - (d - x1),
        })
    }
}

/// Volume of the lens shared by two spheres lying in the slab [z0, z1] [m^3].
pub fn lens_in_slab(p1: [f64; 3], r1: f64, p2: [f64; 3], r2: f64, z0: f64, z1: f64) -> f64 {
    let d = ((p1[0] - p2[0]).powi(2) + (p1[1] - p2[1]).powi(2) + (p1[2] - p2[2]).powi(2)).sqrt();
    let (z_lo, z_hi) = lens_height_range(p1, r1, p2, r2, d);
    if z_lo >= z0 && z_hi <= z1 {
        // Most lenses lie within one slab: the closed form.
        return lens_volume(r1, r2, d);
    }
    let (lo, hi) = (z_lo.max(z0), z_hi.min(z1));
    if hi <= lo {
        return 0.0;
    }
    let horizontal = ((p1[0] - p2[0]).powi(2) + (p1[1] - p2[1]).powi(2)).sqrt();
    let area = |z: f64| {
        let a = (r1 * r1 - (z - p1[2]).powi(2)).max(0.0).sqrt();
        let b = (r2 * r2 - (z - p2[2]).powi(2)).max(0.0).sqrt();
        disc_intersection(a, b, horizontal)
    };
    // A horizontal plane cuts the two spheres in two discs. Where it also cuts the spheres'
    // circle of intersection (the band) the discs overlap partially: the area is smooth there
    // but for square-root ends, which z = m - H cos(theta) smooths out. Elsewhere the discs are
    // nested or apart, and between the breakpoints (a sphere's top or bottom, the height where
    // the two discs are equal) the area is a quadratic in z: two Gauss points are exact.
    let (band_lo, band_hi) = intersection_band(p1, r1, p2, r2, d);
    let mut cuts = vec![lo, hi, band_lo, band_hi, p1[2] - r1, p1[2] + r1, p2[2] - r2, p2[2] + r2];
    if p1[2] != p2[2] {
        cuts.push((r1 * r1 - r2 * r2 + p2[2] * p2[2] - p1[2] * p1[2]) / (2.0 * (p2[2] - p1[2])));
    }
    cuts.retain(|z| (lo..=hi).contains(z));
    cuts.sort_by(f64::total_cmp);
    let (m, half) = (0.5 * (band_lo + band_hi), 0.5 * (band_hi - band_lo));
    let mut sum = 0.0;
    for w in cuts.windows(2) {
        let (u, v) = (w[0], w[1]);
        if v <= u {
            continue;
        }
        let mid = 0.5 * (u + v);
        if half > 0.0 && mid > band_lo && mid < band_hi {
            let (t0, t1) = (((m - u) / half).clamp(-1.0, 1.0).acos(), ((m - v) / half).clamp(-1.0, 1.0).acos());
            let (tm, th) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
            for (x, wt) in GAUSS_X.iter().zip(GAUSS_W) {
                let t = tm + th * x;
                sum += wt * th * area(m - half * t.cos()) * half * t.sin();
            }
        } else {
            let g = 0.5 * (v - u) / 3f64.sqrt();
            sum += 0.5 * (v - u) * (area(mid - g) + area(mid + g));
        }
    }
    sum
}

/// Heights [m] between which horizontal planes cut the circle where two overlapping spheres at
/// distance `d` intersect; an empty range when the spheres do not intersect in a circle.
fn intersection_band(p1: [f64; 3], r1: f64, p2: [f64; 3], r2: f64, d: f64) -> (f64, f64) {
    IntersectionCircle::of(p1, r1, p2, r2, d).map_or((0.0, 0.0), |c| (c.centre_z - c.reach, c.centre_z + c.reach))
}

/// The packing profile over `slabs` and `footprint`. Overlapping pairs are taken from the
/// frame's contacts. Where a sphere reaches beyond a side wall, its cap beyond the wall's plane
/// is left out. Two parts of the union beyond the walls are not: the region of a sphere beyond
/// two walls at once, which exists only where it reaches more than 0.29 R into both (walls that
/// attract hold a particle 0.25 R deep), is left out twice; and the part of a lens beyond a
/// wall, where two spheres overlap each other at the wall, is left out with each sphere's cap
/// and not added back.
pub fn profile(
    frame: &Frame,
    particles: &Particles,
    materials: usize,
    footprint: Footprint,
    slabs: Slabs,
) -> Vec<Level> {
    let mut out = slabs.empty_levels(materials);
    let levels = slabs.levels;
    for (i, p) in frame.position.iter().enumerate() {
        let r = particles.radius[i];
        let m = particles.material[i] as usize;
        let l = slabs.index_of(p[2]);
        if l >= 0.0 && (l as usize) < levels {
            out[l as usize].particles += 1;
        }
        let first = slabs.index_of(p[2] - r).max(0.0) as usize;
        let last = (slabs.index_of(p[2] + r).min(levels as f64 - 1.0)).max(-1.0);
        if last < 0.0 {
            continue;
        }
        for lev in out.iter_mut().take(last as usize + 1).skip(first) {
            lev.by_material[m] += sphere_in_slab(p[2], r, lev.z_min_m, lev.z_max_m);
        }
        let Some([lx, ly]) = footprint.side_walls else { continue };
        for a in [p[0], lx - p[0], p[1], ly - p[1]].into_iter().filter(|&a| a < r) {
            for lev in out.iter_mut().take(last as usize + 1).skip(first) {
                lev.by_material[m] -= wall_cap_in_slab(p[2], r, a, lev.z_min_m, lev.z_max_m);
            }
        }
    }
    for c in frame.contacts.iter().filter(|c| c.gap < 0.0) {
        subtract_lens(c, frame, particles, &mut out);
    }
    normalise(&mut out, footprint.area * slabs.thickness());
    out
}

/// Volume of the cap that a vertical plane at distance `a` (0 <= a < r) from the centre cuts
/// off a sphere of radius `r` centred at height `c`, lying in the slab [z0, z1] [m^3]. A
/// horizontal plane at height z cuts the cap in a segment of the disc of radius rho(z) =
/// sqrt(r^2 - (z - c)^2) beyond a chord at distance `a`, of area rho^2 acos(a / rho) - a
/// sqrt(rho^2 - a^2); the cap spans c +- w, w = sqrt(r^2 - a^2). With z = c - w cos(t) that
/// area times dz is smooth in t (sqrt(rho^2 - a^2) = w sin t, acos(a / rho) = atan(w sin t /
/// a)), and eight Gauss points over the slab's part of t give the cap to 1e-10 of its volume
/// for a >= 0.4 r, the caps of walls (tested); a cap wholly inside the slab takes the closed
/// form pi h^2 (3 r - h) / 3, h = r - a.
pub fn wall_cap_in_slab(c: f64, r: f64, a: f64, z0: f64, z1: f64) -> f64 {
    let w = (r * r - a * a).max(0.0).sqrt();
    let (lo, hi) = ((c - w).max(z0), (c + w).min(z1));
    if hi <= lo {
        return 0.0;
    }
    if lo == c - w && hi == c + w {
        let h = r - a;
        return PI * h * h * (3.0 * r - h) / 3.0;
    }
    let t_of = |z: f64| ((c - z) / w).clamp(-1.0, 1.0).acos();
    let (t0, t1) = (t_of(lo), t_of(hi));
    let (tm, th) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
    let mut sum = 0.0;
    for (x, wt) in GAUSS_X.iter().zip(GAUSS_W) {
        let t = tm + th * x;
        let (sin, cos) = t.sin_cos();
        let rho2 = r * r - w * w * cos * cos;
        let segment = rho2 * (w * sin).atan2(a) - a * w * sin;
        sum += wt * th * segment * w * sin;
    }
    sum
}

fn subtract_lens(c: &Contact, frame: &Frame, particles: &Particles, out: &mut [Level]) {
    let (a, b) = (c.a as usize, c.b as usize);
    let (ma, mb) = (particles.material[a] as usize, particles.material[b] as usize);
    let (ra, rb) = (particles.radius[a], particles.radius[b]);
    let pa = frame.position[a];
    let mut pb = frame.position[b];
    let mut d = ((pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2) + (pa[2] - pb[2]).powi(2)).sqrt();
    if d >= ra + rb {
        // An overlap across periodic sides: b's image overlaps a. Sides are periodic in x and y
        // only, so the image's lens has b's height, and its part in each slab depends on the
        // horizontal distance alone, which the contact's gap gives.
        d = ra + rb + c.gap;
        let horizontal = (d * d - (pa[2] - pb[2]).powi(2)).max(0.0).sqrt();
        pb = [pa[0] + horizontal, pa[1], pb[2]];
    }
    let (lo, hi) = lens_height_range(pa, ra, pb, rb, d);
    let touches = |l: &Level| l.z_max_m > lo && l.z_min_m < hi;
    let (Some(first), Some(last)) = (out.iter().position(touches), out.iter().rposition(touches)) else {
        return;
    };
    // Where the levels hold the whole lens, the last one takes what the others leave of its
    // closed-form volume: one quadrature fewer for each cut lens (most are cut once), and the
    // levels' parts add up to the lens exactly.
    let whole = lo >= out[first].z_min_m && hi <= out[last].z_max_m;
    let mut rest = lens_volume(ra, rb, d);
    for (k, lev) in out.iter_mut().enumerate().take(last + 1).skip(first) {
        let v = if whole && k == last { rest } else { lens_in_slab(pa, ra, pb, rb, lev.z_min_m, lev.z_max_m) };
        rest -= v;
        lev.by_material[ma] -= 0.5 * v;
        lev.by_material[mb] -= 0.5 * v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn lattice(positions: Vec<[f64; 3]>, r: f64) -> (Frame, Particles) {
        let n = positions.len();
        (
            Frame { position: positions, ..Default::default() },
            Particles { radius: vec![r; n], material: vec![0; n], mass: vec![1.0; n] },
        )
    }

    #[test]
    fn single_sphere_caps_by_hand() {
        let r = 1.0;
        assert_relative_eq!(sphere_in_slab(0.0, r, -2.0, 2.0), 4.0 / 3.0 * PI, max_relative = 1e-14);
        // A cap of height h has volume pi h^2 (3r - h) / 3.
        let h = 0.3;
        assert_relative_eq!(
            sphere_in_slab(0.0, r, 1.0 - h, 5.0),
            PI * h * h * (3.0 * r - h) / 3.0,
            max_relative = 1e-13
        );
        assert_relative_eq!(
            sphere_in_slab(0.0, r, -0.5, 0.5) + 2.0 * sphere_in_slab(0.0, r, 0.5, 9.0),
            4.0 / 3.0 * PI,
            max_relative = 1e-13
        );
    }

    /// n x n x n touching spheres of diameter `a` on a simple cubic lattice from the origin.
    fn simple_cubic(a: f64, n: usize) -> (Frame, Particles) {
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    pos.push([(i as f64 + 0.5) * a, (j as f64 + 0.5) * a, (k as f64 + 0.5) * a]);
                }
            }
        }
        lattice(pos, 0.5 * a)
    }

    #[test]
    fn simple_cubic_lattice_is_pi_over_six_in_any_slab() {
        let (a, n) = (1.0, 6);
        let (f, p) = simple_cubic(a, n);
        // Slabs spanning whole lattice periods, at arbitrary offsets.
        for (z0, levels) in [(0.37, 1), (1.13, 2), (0.5, 4)] {
            for l in profile(&f, &p, 1, Footprint::open((n as f64 * a).powi(2)), Slabs::new(z0, z0 + 4.0 * a, levels)) {
                assert_relative_eq!(l.packing_density, PI / 6.0, max_relative = 1e-12);
            }
        }
    }

    /// By centre, a simple cubic lattice is pi/6 in slabs of whole periods whose bounds fall
    /// between the layers of centres; a slab holding no centre is empty, whatever crosses it.
    #[test]
    fn by_centre_the_simple_cubic_lattice_is_pi_over_six_and_a_sphere_counts_where_its_centre_is() {
        let (a, n) = (1.0, 6);
        let (f, p) = simple_cubic(a, n);
        for (z0, levels) in [(0.37, 1), (1.13, 2), (0.0, 4)] {
            for l in
                centre_profile(&f, &p, 1, Footprint::open((n as f64 * a).powi(2)), Slabs::new(z0, z0 + 4.0 * a, levels))
            {
                assert_relative_eq!(l.packing_density, PI / 6.0, max_relative = 1e-12);
            }
        }
        // One sphere of radius 1 centred at z = 1.5 in unit slabs over a unit footprint: all of
        // its 4/3 pi in [1, 2], none in [0, 1] or [2, 3], where the exact measure puts its caps.
        let (one, q) = lattice(vec![[0.0, 0.0, 1.5]], 1.0);
        let centre: Vec<f64> = centre_profile(&one, &q, 1, Footprint::open(1.0), Slabs::new(0.0, 3.0, 3))
            .iter()
            .map(|l| l.packing_density)
            .collect();
        assert_eq!(centre, vec![0.0, 4.0 / 3.0 * PI, 0.0]);
        let exact: Vec<f64> = profile(&one, &q, 1, Footprint::open(1.0), Slabs::new(0.0, 3.0, 3))
            .iter()
            .map(|l| l.packing_density)
            .collect();
        let cap = PI * 0.5f64.powi(2) * (3.0 - 0.5) / 3.0;
        assert_relative_eq!(exact[0], cap, max_relative = 1e-12);
        assert_relative_eq!(exact[0] + exact[1] + exact[2], 4.0 / 3.0 * PI, max_relative = 1e-12);
        // Two overlapping spheres count twice by centre, once exactly.
        let (two, w) = lattice(vec![[0.0, 0.0, 1.5], [0.0, 0.0, 1.9]], 1.0);
        let both = centre_profile(&two, &w, 1, Footprint::open(1.0), Slabs::new(0.0, 3.0, 3));
        assert_relative_eq!(both[1].packing_density, 8.0 / 3.0 * PI, max_relative = 1e-12);
        assert_eq!(both[1].particles, 2);
    }

    #[test]
    fn fcc_lattice_is_0_7405() {
        let (a, n) = (1.0f64, 5);
        let r = a / (2.0 * 2f64.sqrt());
        let basis = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]];
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in -1..=n {
                    for b in basis {
                        pos.push([(i as f64 + b[0] + 0.25) * a, (j as f64 + b[1] + 0.25) * a, (k as f64 + b[2]) * a]);
                    }
                }
            }
        }
        let (f, p) = lattice(pos, r);
        // Whole spheres are counted over a footprint of n x n cells, as with periodic sides;
        // the slabs span whole lattice periods at arbitrary heights.
        for (z0, z1) in [(0.13, 2.13), (1.0, 3.0), (0.71, 1.71)] {
            let l = &profile(&f, &p, 1, Footprint::open((n as f64 * a).powi(2)), Slabs::new(z0, z1, 1))[0];
            assert_relative_eq!(l.packing_density, PI / (3.0 * 2f64.sqrt()), max_relative = 1e-12);
        }
    }

    #[test]
    fn quadrature_of_the_lens_matches_its_closed_form() {
        let (p1, p2, r1, r2) = ([0.0, 0.0, 0.0], [0.7, 0.3, 0.9], 1.0, 0.6);
        let d = (0.49f64 + 0.09 + 0.81).sqrt();
        // Cut into two slabs at z = 0.4, each part is integrated; their sum is the whole lens.
        let parts = lens_in_slab(p1, r1, p2, r2, -2.0, 0.4) + lens_in_slab(p1, r1, p2, r2, 0.4, 3.0);
        assert_relative_eq!(parts, lens_volume(r1, r2, d), max_relative = 1e-7);
    }

    #[test]
    fn lens_height_range_holds_every_point_of_the_lens() {
        // Points inside both spheres, over tilts from vertical to horizontal and unequal radii.
        for (k, (dx, dz, r2)) in [(0.0, 1.2, 0.6), (0.5, 1.0, 1.0), (1.3, 0.4, 0.8), (1.5, 0.0, 0.7)].iter().enumerate()
        {
            let (p1, p2, r1) = ([0.0, 0.0, 0.0], [*dx, 0.1 * k as f64, *dz], 1.0);
            let d = (dx * dx + 0.01 * (k * k) as f64 + dz * dz).sqrt();
            let (lo, hi) = lens_height_range(p1, r1, p2, *r2, d);
            let inside = |q: [f64; 3], c: [f64; 3], r: f64| (0..3).map(|i| (q[i] - c[i]).powi(2)).sum::<f64>() <= r * r;
            let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
            let n = 60;
            for i in 0..=n {
                for j in 0..=n {
                    for l in 0..=n {
                        let q = [
                            -1.0 + 3.0 * i as f64 / n as f64,
                            -1.0 + 3.0 * j as f64 / n as f64,
                            -1.0 + 3.0 * l as f64 / n as f64,
                        ];
                        if inside(q, p1, r1) && inside(q, p2, *r2) {
                            zmin = zmin.min(q[2]);
                            zmax = zmax.max(q[2]);
                        }
                    }
                }
            }
            assert!(lo <= zmin && zmax <= hi, "case {k}: lens points in [{zmin}, {zmax}], range [{lo}, {hi}]");
            // Cut anywhere, the parts add up to the whole lens.
            for cut in [0.25, 0.5, 0.75] {
                let z = zmin + cut * (zmax - zmin);
                let parts = lens_in_slab(p1, r1, p2, *r2, -5.0, z) + lens_in_slab(p1, r1, p2, *r2, z, 5.0);
                assert_relative_eq!(parts, lens_volume(r1, *r2, d), max_relative = 1e-7);
            }
        }
    }

    #[test]
    fn overlapping_pair_lens_is_counted_once() {
        // Two unit spheres on a vertical axis, centres 1.5 apart: union volume is
        // 2 * 4/3 pi - lens, lens = pi (4 + d)(2 - d)^2 / 12 for r = 1.
        let d = 1.5;
        let (mut f, p) = lattice(vec![[0.0, 0.0, 0.0], [0.0, 0.0, d]], 1.0);
        f.contacts = vec![Contact { a: 0, b: 1, gap: d - 2.0, normal_force: 0.0, adhesion: 0.0 }];
        let lens = PI * (4.0 + d) * (2.0 - d).powi(2) / 12.0;
        let total: f64 = profile(&f, &p, 1, Footprint::open(1.0), Slabs::new(-1.0, 1.0 + d, 5))
            .iter()
            .map(|l| l.packing_density * (2.0 + d) / 5.0)
            .sum();
        assert_relative_eq!(total, 8.0 / 3.0 * PI - lens, max_relative = 1e-9);
        // A tilted pair: the lens volume does not depend on orientation.
        let (mut g, q) = lattice(vec![[0.0, 0.0, 0.0], [0.9, 0.6, 0.87]], 1.0);
        let dist = (0.81f64 + 0.36 + 0.87 * 0.87).sqrt();
        g.contacts = vec![Contact { a: 0, b: 1, gap: dist - 2.0, normal_force: 0.0, adhesion: 0.0 }];
        let lens = PI * (4.0 + dist) * (2.0 - dist).powi(2) / 12.0;
        let total: f64 = profile(&g, &q, 1, Footprint::open(1.0), Slabs::new(-1.0, 1.87, 3))
            .iter()
            .map(|l| l.packing_density * 2.87 / 3.0)
            .sum();
        assert_relative_eq!(total, 8.0 / 3.0 * PI - lens, max_relative = 1e-7);
    }

    /// A side wall's cap: its parts in slabs add up to the closed form, and each part matches a
    /// midpoint sum of the segment areas over 200,000 heights.
    #[test]
    fn a_wall_cap_in_slabs_matches_its_closed_form_and_a_fine_sum() {
        let (c, r) = (1.3, 1.0);
        for a in [0.0, 0.4, 0.75, 0.99] {
            let h = r - a;
            let whole = PI * h * h * (3.0 * r - h) / 3.0;
            let cuts = [0.0, 0.7, 1.25, 1.9, 2.6];
            let parts: f64 = cuts.windows(2).map(|w| wall_cap_in_slab(c, r, a, w[0], w[1])).sum();
            assert!((parts - whole).abs() <= 1e-9 * whole, "a = {a}: {parts} against {whole}");
            for w in cuts.windows(2) {
                let n = 200_000;
                let dz = (w[1] - w[0]) / n as f64;
                let fine: f64 = (0..n)
                    .map(|k| {
                        let z = w[0] + (k as f64 + 0.5) * dz;
                        let rho2 = r * r - (z - c) * (z - c);
                        if rho2 <= a * a {
                            return 0.0;
                        }
                        let rho = rho2.sqrt();
                        (rho2 * (a / rho).acos() - a * (rho2 - a * a).sqrt()) * dz
                    })
                    .sum();
                let got = wall_cap_in_slab(c, r, a, w[0], w[1]);
                assert!((got - fine).abs() <= 1e-6 * whole, "a = {a}, slab {w:?}: {got} against {fine}");
            }
        }
    }

    /// A sphere reaching a quarter radius into the side wall at x = 0 and into the corner's other
    /// wall not at all: with side walls its cap beyond x = 0 is not counted; periodic sides
    /// count the whole sphere; the centre-binned measure counts the whole sphere either way.
    #[test]
    fn the_part_of_a_sphere_beyond_a_side_wall_is_not_counted() {
        let (r, a) = (1.0, 0.75);
        let (frame, particles) = lattice(vec![[a, 5.0, 1.5]], r);
        let size = [10.0, 10.0, 3.0];
        let volume = |footprint| {
            profile(&frame, &particles, 1, footprint, Slabs::new(0.0, 3.0, 3))
                .iter()
                .map(|l| l.packing_density * 100.0)
                .sum::<f64>()
        };
        let cap = PI * 0.25 * 0.25 * (3.0 - 0.25) / 3.0;
        let sphere = 4.0 / 3.0 * PI;
        assert!((volume(Footprint::of_box(size, false)) - (sphere - cap)).abs() < 1e-9 * cap);
        assert!((volume(Footprint::of_box(size, true)) - sphere).abs() < 1e-12);
        let centre: f64 =
            centre_profile(&frame, &particles, 1, Footprint::of_box(size, false), Slabs::new(0.0, 3.0, 3))
                .iter()
                .map(|l| l.packing_density * 100.0)
                .sum();
        assert!((centre - sphere).abs() < 1e-12);
    }

    #[test]
    fn a_lens_across_periodic_sides_is_counted_as_the_same_pair_side_by_side() {
        // A box 10 wide, periodic in x: b at x = 9.6 overlaps a at x = 0.3 through the side, its
        // image at -0.4, tilted up by 0.5; the profile is that of the direct pair, slab by slab.
        let (pa, image, pb) = ([0.3, 5.0, 2.0], [-0.4, 5.1, 2.5], [9.6, 5.1, 2.5]);
        let dist = (0.49f64 + 0.01 + 0.25).sqrt();
        let contact = Contact { a: 0, b: 1, gap: dist - 2.0, normal_force: 0.0, adhesion: 0.0 };
        let (mut direct, p) = lattice(vec![pa, image], 1.0);
        direct.contacts = vec![contact];
        let (mut across, _) = lattice(vec![pa, pb], 1.0);
        across.contacts = vec![contact];
        let (want, got) = (
            profile(&direct, &p, 1, Footprint::open(100.0), Slabs::new(0.5, 4.0, 7)),
            profile(&across, &p, 1, Footprint::open(100.0), Slabs::new(0.5, 4.0, 7)),
        );
        for (w, g) in want.iter().zip(&got) {
            assert_relative_eq!(g.packing_density, w.packing_density, max_relative = 1e-12);
        }
        let lens = PI * (4.0 + dist) * (2.0 - dist).powi(2) / 12.0;
        let total: f64 = got.iter().map(|l| l.packing_density * 100.0 * 0.5).sum();
        assert_relative_eq!(total, 8.0 / 3.0 * PI - lens, max_relative = 1e-7);
    }
}
