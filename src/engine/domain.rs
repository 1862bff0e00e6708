//! The box: a floor at z = 0, side walls or periodic sides, open at the top.

use crate::physics::adhesion::Adhesion;
use crate::physics::van_der_waals::SpherePlane;
use glam::DVec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// Box size [m].
    pub size: DVec3,
    pub periodic_sides: bool,
}

impl Domain {
    /// The separation vector from `a` to `b`, with the minimum image across periodic sides
    /// (both inside the box, so the image is at most one box away).
    #[inline(always)]
    pub fn separation(&self, a: DVec3, b: DVec3) -> DVec3 {
        let mut d = b - a;
        if self.periodic_sides {
            d.x = minimum_image(d.x, self.size.x);
            d.y = minimum_image(d.y, self.size.y);
        }
        d
    }

    /// Maps a position back into the box across periodic sides.
    #[inline(always)]
    pub fn wrap(&self, p: DVec3) -> DVec3 {
        if self.periodic_sides { DVec3::new(p.x.rem_euclid(self.size.x), p.y.rem_euclid(self.size.y), p.z) } else { p }
    }

    /// Whether a sphere at `p` of radius `r` overlaps a wall: where [`Domain::wall_force`] can
    /// be other than zero, from the same differences.
    #[inline(always)]
    pub fn touches_wall(&self, p: DVec3, r: f64) -> bool {
        r - p.z > 0.0
            || (!self.periodic_sides
                && (r - p.x > 0.0 || r - (self.size.x - p.x) > 0.0 || r - p.y > 0.0 || r - (self.size.y - p.y) > 0.0))
    }

    /// Wall force on a sphere at `p` with velocity `v`, radius `r`, wall stiffness `k` and damping `g` [N].
    #[inline(always)]
    pub fn wall_force(&self, p: DVec3, v: DVec3, r: f64, k: f64, g: f64) -> DVec3 {
        // Selects, not branches: which particles touch a wall follows no pattern in memory.
        let push = |overlap: f64, velocity: f64| if overlap > 0.0 { k * overlap - g * velocity } else { 0.0 };
        let pull = |overlap: f64, velocity: f64| if overlap > 0.0 { k * overlap + g * velocity } else { 0.0 };
        let mut f = DVec3::ZERO;
        f.z += push(r - p.z, v.z);
        if !self.periodic_sides {
            f.x += push(r - p.x, v.x);
            f.x -= pull(r - (self.size.x - p.x), v.x);
            f.y += push(r - p.y, v.y);
            f.y -= pull(r - (self.size.y - p.y), v.y);
        }
        f
    }

    /// The attraction of the walls within reach on a sphere at `p` of radius `r` whose
    /// adhesion to a wall is `law` [N]: each pulls it along the wall's normal by the applied
    /// adhesion at their gap, held at its contact value in overlap. Only walls that attract
    /// (`walls.material`) call this.
    pub fn wall_pull(&self, p: DVec3, r: f64, law: &Adhesion<SpherePlane>) -> DVec3 {
        let pull = |gap: f64| law.adhesion(gap);
        let mut f = DVec3::new(0.0, 0.0, -pull(p.z - r));
        if !self.periodic_sides {
            f.x += pull(self.size.x - p.x - r) - pull(p.x - r);
            f.y += pull(self.size.y - p.y - r) - pull(p.y - r);
        }
        f
    }
}

/// `d` shifted by one box length `size` when it spans more than half the box; a select that
/// the force kernel repeats in vector form.
#[inline(always)]
fn minimum_image(d: f64, size: f64) -> f64 {
    let half = 0.5 * size;
    let above = if d > half { size } else { 0.0 };
    let below = if d < -half { size } else { 0.0 };
    d - above + below
}
