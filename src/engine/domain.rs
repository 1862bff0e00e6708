//! The box: a floor at z = 0, side walls or periodic sides, open at the top.

use glam::DVec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// Box size [m].
    pub size: DVec3,
    pub periodic_sides: bool,
}

impl Domain {
    /// The separation vector from `a` to `b`, with the minimum image across periodic sides.
    #[inline(always)]
    pub fn separation(&self, a: DVec3, b: DVec3) -> DVec3 {
        let mut d = b - a;
        if self.periodic_sides {
            d.x -= self.size.x * (d.x / self.size.x).round();
            d.y -= self.size.y * (d.y / self.size.y).round();
        }
        d
    }

    /// Maps a position back into the box across periodic sides.
    #[inline(always)]
    pub fn wrap(&self, p: DVec3) -> DVec3 {
        if self.periodic_sides { DVec3::new(p.x.rem_euclid(self.size.x), p.y.rem_euclid(self.size.y), p.z) } else { p }
    }

    /// Wall force on a sphere at `p` with velocity `v`, radius `r`, wall stiffness `k` and damping `g` [N].
    #[inline(always)]
    pub fn wall_force(&self, p: DVec3, v: DVec3, r: f64, k: f64, g: f64) -> DVec3 {
        let mut f = DVec3::ZERO;
        let overlap = r - p.z;
        if overlap > 0.0 {
            f.z += k * overlap - g * v.z;
        }
        if !self.periodic_sides {
            let o = r - p.x;
            if o > 0.0 {
                f.x += k * o - g * v.x;
            }
            let o = r - (self.size.x - p.x);
            if o > 0.0 {
                f.x -= k * o + g * v.x;
            }
            let o = r - p.y;
            if o > 0.0 {
                f.y += k * o - g * v.y;
            }
            let o = r - (self.size.y - p.y);
            if o > 0.0 {
                f.y -= k * o + g * v.y;
            }
        }
        f
    }
}
