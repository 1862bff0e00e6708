//! Verlet list over a cell grid. The list holds every pair whose gap is below its adhesion
//! cutoff plus the skin, and is rebuilt once the two particles that moved most have together
//! moved the skin. Each rebuild also sorts the particles by cell (then id), so that neighbours
//! sit close in memory, and caches per pair what depends only on the pair: the stiffness, the
//! damping and the adhesive force held in contact (Eq 26, 27 and PHYSICS.md item 7).
//!
//! Those three are kept in f32, rounded once when the pair enters the list (a relative 6e-8,
//! far below what the material data are known to), and widened exactly where they are used:
//! in f64 the adhesive bench bed's step touched more than a 2 MiB L2 holds, and every pass
//! over it missed that cache. A constant contact law is kept once, in f64.
//!
//! The search sweeps each particle's neighbour cells as a few ranges of memory and tests the
//! candidates in f32, eight at a time (`Centres`), then in f64 only those that pass: it
//! finds exactly the pairs of a search in f64 alone, and the list is the same, bit for bit.

use super::domain::Domain;
use super::state::{Kinematics, State};
use crate::model::Model;
use crate::physics::pair::{DampingRule, StiffnessRule};
use glam::DVec3;
use rayon::prelude::*;

/// Particles per task of the candidate search.
const SEARCH_CHUNK: usize = 256;

/// Pairs per task when the parameters are filled in.
const PARAMS_CHUNK: usize = 1024;

/// What the force loop needs of the pairs, fixed while a pair is in the list: one array per
/// field, indexed by pair, so that a batch of consecutive pairs loads a field as one vector.
#[derive(Debug, Clone, Default)]
pub struct PairParams {
    /// Adhesion cutoff gap [m]; zero without adhesion.
    pub cutoff: Vec<f64>,
    /// Contact stiffness [N/m], rounded to f32 (see the module's header).
    pub stiffness: Vec<f32>,
    /// Contact damping [kg/s], rounded to f32.
    pub damping: Vec<f32>,
    /// Adhesive force held while in contact [N], attraction positive, rounded to f32.
    pub adhesion_in_contact: Vec<f32>,
    /// F_adh(d_c) [N], subtracted from the law between contact and cutoff; zero without adhesion.
    pub shift: Vec<f64>,
    /// 1 / min(R_a, R_b) [1/m], rounded to f32: the overlap watch's scale
    /// (`watchdog::OverlapWatch`).
    pub inverse_smaller_radius: Vec<f32>,
}

/// One pair's entries of [`PairParams`].
#[derive(Debug, Clone, Copy)]
struct PairValues {
    cutoff: f64,
    stiffness: f32,
    damping: f32,
    adhesion_in_contact: f32,
    shift: f64,
    inverse_smaller_radius: f32,
}

impl PairParams {
    fn values(&self, k: usize) -> PairValues {
        PairValues {
            cutoff: self.cutoff[k],
            stiffness: self.stiffness[k],
            damping: self.damping[k],
            adhesion_in_contact: self.adhesion_in_contact[k],
            shift: self.shift[k],
            inverse_smaller_radius: self.inverse_smaller_radius[k],
        }
    }

    /// Every array `len` long, keeping what was allocated.
    fn resize(&mut self, len: usize) {
        self.cutoff.resize(len, 0.0);
        self.stiffness.resize(len, 0.0);
        self.damping.resize(len, 0.0);
        self.adhesion_in_contact.resize(len, 0.0);
        self.shift.resize(len, 0.0);
        self.inverse_smaller_radius.resize(len, 0.0);
    }

    fn bytes(&self) -> usize {
        8 * (self.cutoff.capacity() + self.shift.capacity())
            + 4 * (self.stiffness.capacity()
                + self.damping.capacity()
                + self.adhesion_in_contact.capacity()
                + self.inverse_smaller_radius.capacity())
    }
}

/// One task's share of the arrays of [`PairParams`], written in place.
struct ParamChunk<'a> {
    cutoff: &'a mut [f64],
    stiffness: &'a mut [f32],
    damping: &'a mut [f32],
    adhesion_in_contact: &'a mut [f32],
    shift: &'a mut [f64],
    inverse_smaller_radius: &'a mut [f32],
}

impl ParamChunk<'_> {
    fn set(&mut self, j: usize, v: PairValues) {
        self.cutoff[j] = v.cutoff;
        self.stiffness[j] = v.stiffness;
        self.damping[j] = v.damping;
        self.adhesion_in_contact[j] = v.adhesion_in_contact;
        self.shift[j] = v.shift;
        self.inverse_smaller_radius[j] = v.inverse_smaller_radius;
    }
}

/// The list before a rebuild, in the memory order before the particles were sorted anew.
struct Previous<'a> {
    first_start: Vec<u32>,
    second: Vec<u32>,
    params: PairParams,
    /// New index -> previous index.
    order: &'a [u32],
}

impl Previous<'_> {
    /// The previous index of the pair of particles now at `a` and `b`, if it was listed.
    fn index_of(&self, a: u32, b: u32) -> Option<usize> {
        let (a, b) = (self.order[a as usize], self.order[b as usize]);
        let (first, second) = (a.min(b) as usize, a.max(b));
        let range = self.first_start.get(first..first + 2)?;
        let start = range[0] as usize;
        self.second[start..range[1] as usize].iter().position(|&s| s == second).map(|j| start + j)
    }
}

/// The cell grid of one build: cells at least as wide as the longest reach of a pair (twice
/// the largest radius, the widest cutoff and the skin), up to the highest particle, numbered
/// along `axes`, fastest first: x, then y, then z, unless a plane of cells across z would hold
/// more than [`PLANE_PARTICLES`] on average ([`Grid::axes`]).
struct Grid {
    dims: [i64; 3],
    /// The axes from the fastest-varying cell index to the slowest.
    axes: [usize; 3],
    /// [m]
    cell_size: DVec3,
}

/// Particles that one plane of cells (the cells sharing the slowest index) may hold on average
/// before the grid is numbered along another axis. A pair reaches into the next plane, so the
/// force loop comes back to a particle's record a plane after it first loaded it: a plane of
/// 16,384 particles is 1.5 MiB of kinematics and forces, within a 2 MiB L2 with the list
/// streaming through it. The settled bed of a million particles in BENCHMARKS.md ("Scaling",
/// 7,000 x 3,500 um and three cells high) has planes across z of a third of its particles,
/// whose records came back from memory, not from the cache.
const PLANE_PARTICLES: usize = 16_384;

impl Grid {
    /// The grid for pairs reaching `reach` [m] beyond their two radii.
    fn new(state: &State, reach: f64, domain: &Domain) -> Grid {
        let r_max = state.radius.iter().copied().fold(0.0, f64::max);
        let cell = 2.0 * r_max + reach;
        let z_top = state.kinematics.iter().map(|k| k.position[2]).fold(0.0, f64::max);
        let dims = [
            ((domain.size.x / cell).floor() as i64).max(1),
            ((domain.size.y / cell).floor() as i64).max(1),
            ((z_top / cell).floor() as i64 + 1).max(1),
        ];
        let cell_size = DVec3::new(domain.size.x / dims[0] as f64, domain.size.y / dims[1] as f64, cell);
        Grid { dims, axes: Grid::axes(dims, state.len()), cell_size }
    }

    /// x fastest, then y, then z, the order a bed settling under gravity fills; where the
    /// planes across z hold more than [`PLANE_PARTICLES`] each on average, the axis with the
    /// most cells varies slowest (the first of equals), the others in that order: its planes
    /// are then the smallest the grid has. Small scenes keep the one order whatever their shape.
    fn axes(dims: [i64; 3], particles: usize) -> [usize; 3] {
        if particles <= PLANE_PARTICLES * dims[2] as usize {
            return [0, 1, 2];
        }
        let slowest = (0..3).rev().max_by_key(|&a| dims[a]).expect("three axes");
        let mut rest = (0..3).filter(|&a| a != slowest);
        [rest.next().expect("two axes left"), rest.next().expect("one axis left"), slowest]
    }

    fn cells(&self) -> usize {
        (self.dims[0] * self.dims[1] * self.dims[2]) as usize
    }

    #[inline(always)]
    fn cell_of(&self, p: DVec3) -> [i64; 3] {
        // Truncation, not floor (a library call without SSE4.1): the two differ only below
        // zero, which the clamp maps to the first cell either way.
        let c = p / self.cell_size;
        let d = self.dims;
        [(c.x as i64).clamp(0, d[0] - 1), (c.y as i64).clamp(0, d[1] - 1), (c.z as i64).clamp(0, d[2] - 1)]
    }

    #[inline(always)]
    fn linear(&self, c: [i64; 3]) -> usize {
        let ([f, m, s], d) = (self.axes, self.dims);
        ((c[s] * d[m] + c[m]) * d[f] + c[f]) as usize
    }

    /// The cell at linear index `cell`.
    fn coordinates(&self, cell: usize) -> [i64; 3] {
        let ([f, m, s], d) = (self.axes, self.dims);
        let cell = cell as i64;
        let mut c = [0; 3];
        (c[f], c[m], c[s]) = (cell % d[f], cell / d[f] % d[m], cell / (d[f] * d[m]));
        c
    }

    /// The memory order by cell, then id (new index -> old index), and where each cell's
    /// members start in it. A counting sort over the particles taken in id order: ties
    /// within a cell come out by id without a comparison, in time linear in the particles
    /// (the ids are 0..n, the insertion order).
    fn order(&self, state: &State) -> (Vec<u32>, Vec<u32>) {
        let n = state.len();
        let cell: Vec<u32> = state.kinematics.iter().map(|k| self.linear(self.cell_of(k.position())) as u32).collect();
        let mut start = vec![0u32; self.cells() + 1];
        for &c in &cell {
            start[c as usize + 1] += 1;
        }
        for c in 0..self.cells() {
            start[c + 1] += start[c];
        }
        let mut by_id = vec![0u32; n];
        for (i, &id) in state.id.iter().enumerate() {
            by_id[id as usize] = i as u32;
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; n];
        for &i in &by_id {
            let c = cell[i as usize] as usize;
            order[fill[c] as usize] = i;
            fill[c] += 1;
        }
        (order, start)
    }
}

/// Each cell's neighbours that can hold partners of its particles, as runs of consecutive
/// cells: memory follows the cells, so a cell before another holds only particles before the
/// other's, and only cells from a particle's own on hold partners after it in memory. A run is
/// cells of one row (the same offsets along the two slower axes) whose members are consecutive
/// in memory, so the candidate test sweeps them as one range. It depends only on the grid's
/// dimensions and axes and the sides, so builds keep it while those stay.
#[derive(Debug)]
struct Stencil {
    dims: [i64; 3],
    axes: [usize; 3],
    periodic_sides: bool,
    start: Vec<u32>,
    runs: Vec<Run>,
}

/// Cells `first..=last` of one row of a cell's neighbours.
#[derive(Debug, Clone, Copy)]
struct Run {
    first: u32,
    last: u32,
    /// The offset (dx, dy, dz) plus one of the run's cell nearest the own cell along the
    /// fastest axis: the run's distance from a particle is that cell's.
    nearest: [u8; 3],
}

impl Stencil {
    fn new(grid: &Grid, domain: &Domain) -> Stencil {
        let (dims, cells) = (grid.dims, grid.cells());
        let [fast, middle, slow] = grid.axes;
        let mut start = Vec::with_capacity(cells + 1);
        let mut runs: Vec<Run> = Vec::with_capacity(5 * cells);
        let mut forward: Vec<(usize, [i64; 3])> = Vec::with_capacity(27);
        for own in 0..cells {
            start.push(runs.len() as u32);
            let c = grid.coordinates(own);
            forward.clear();
            for dz in -1..=1 {
                let z = c[2] + dz;
                if z < 0 || z >= dims[2] {
                    continue;
                }
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (mut x, mut y) = (c[0] + dx, c[1] + dy);
                        if domain.periodic_sides {
                            x = x.rem_euclid(dims[0]);
                            y = y.rem_euclid(dims[1]);
                        } else if x < 0 || x >= dims[0] || y < 0 || y >= dims[1] {
                            continue;
                        }
                        let cell = grid.linear([x, y, z]);
                        if cell >= own {
                            forward.push((cell, [dx, dy, dz]));
                        }
                    }
                }
            }
            forward.sort_unstable();
            for &(cell, offset) in &forward {
                let nearest = offset.map(|d| (d + 1) as u8);
                if let Some(run) = runs[start[own] as usize..].last_mut()
                    && run.last as usize + 1 == cell
                    && run.nearest[middle] == nearest[middle]
                    && run.nearest[slow] == nearest[slow]
                {
                    run.last = cell as u32;
                    if offset[fast] == 0 {
                        run.nearest = nearest;
                    }
                    continue;
                }
                runs.push(Run { first: cell as u32, last: cell as u32, nearest });
            }
        }
        start.push(runs.len() as u32);
        Stencil { dims, axes: grid.axes, periodic_sides: domain.periodic_sides, start, runs }
    }

    fn fits(&self, grid: &Grid, domain: &Domain) -> bool {
        self.dims == grid.dims && self.axes == grid.axes && self.periodic_sides == domain.periodic_sides
    }

    fn runs_of(&self, own: usize) -> &[Run] {
        &self.runs[self.start[own] as usize..self.start[own + 1] as usize]
    }

    fn bytes(&self) -> usize {
        4 * self.start.capacity() + std::mem::size_of::<Run>() * self.runs.capacity()
    }
}

/// Candidates the f32 test takes at a time.
const LANES: usize = 8;

/// The centres and radii in f32, one array each, in memory order and padded by [`LANES`]: the
/// candidate search tests [`LANES`] candidates at a time with vector instructions, and tests
/// exactly, in f64, only those that pass. Most candidates are far, and the search testing each
/// in f64 took more than half of a rebuild (1.6-2.3 of 3.0-3.5 ms on the compacting adhesive
/// bench bed, timed phase by phase). The f32 test is widened to pass every pair the exact one
/// passes: by a relative 1e-5 and by sixteen roundings of the largest coordinate, where the
/// f32 distance is off by less than seven (each coordinate, its difference and the box size
/// rounded once; the sums and squares add a relative 4e-7).
struct Centres {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    /// Radius [m], widened.
    r: Vec<f32>,
    /// Half the box across periodic sides, infinite across walls (no image is ever taken) [m].
    half: [f32; 2],
    size: [f32; 2],
    /// The absolute widening [m].
    margin: f32,
    #[cfg(target_arch = "x86_64")]
    avx: bool,
}

/// Relative widening of the f32 test.
const WIDEN: f32 = 1e-5;

impl Centres {
    fn new(state: &State, domain: &Domain) -> Centres {
        // Generic, not a closure over `&dyn Fn`: one indirect call per particle and array.
        fn lane(state: &State, f: impl Fn(&Kinematics) -> f32) -> Vec<f32> {
            state.kinematics.iter().map(f).chain(std::iter::repeat_n(0.0, LANES)).collect()
        }
        let largest = state
            .kinematics
            .iter()
            .map(|k| k.position().abs().max_element())
            .fold(domain.size.x.max(domain.size.y), f64::max);
        let half = if domain.periodic_sides {
            [0.5 * domain.size.x as f32, 0.5 * domain.size.y as f32]
        } else {
            [f32::INFINITY; 2]
        };
        Centres {
            x: lane(state, |k| k.position[0] as f32),
            y: lane(state, |k| k.position[1] as f32),
            z: lane(state, |k| k.position[2] as f32),
            r: lane(state, |k| k.radius() as f32 * (1.0 + WIDEN)),
            half,
            size: [domain.size.x as f32, domain.size.y as f32],
            margin: 16.0 * f32::EPSILON * largest as f32,
            #[cfg(target_arch = "x86_64")]
            avx: std::arch::is_x86_feature_detected!("avx"),
        }
    }

    /// Calls `exact` with each candidate in `ranges` (of memory indices, `start..end`) that
    /// may lie within `reach` [m] of particle `a`'s surface plus its own radius, in the order
    /// of the ranges: `reach` is a's radius, its widest cutoff and the skin.
    #[inline(always)]
    fn within(&self, a: usize, reach: f64, ranges: &[(u32, u32)], exact: impl FnMut(usize)) {
        let reach = self.widened(reach);
        #[cfg(target_arch = "x86_64")]
        if self.avx {
            // SAFETY: the CPU has AVX (checked in `Centres::new`).
            return unsafe { self.within_avx(a, reach, ranges, exact) };
        }
        self.within_portable(a, reach, ranges, exact)
    }

    /// `reach` [m] widened for the f32 test.
    #[inline(always)]
    fn widened(&self, reach: f64) -> f32 {
        reach as f32 * (1.0 + WIDEN) + self.margin
    }

    /// [`Centres::within`] with the widened `reach` [m], in code the compiler vectorises for
    /// the target's baseline (four lanes of SSE2 on x86-64).
    #[inline(always)]
    fn within_portable(&self, a: usize, reach: f32, ranges: &[(u32, u32)], mut exact: impl FnMut(usize)) {
        let (ax, ay, az) = (self.x[a], self.y[a], self.z[a]);
        // As `Domain::separation`, in selects rather than branches, so that it vectorises.
        let image = |d: f32, axis: usize| {
            let above = if d > self.half[axis] { self.size[axis] } else { 0.0 };
            let below = if d < -self.half[axis] { self.size[axis] } else { 0.0 };
            d - above + below
        };
        for &(start, end) in ranges {
            let (mut b, end) = (start as usize, end as usize);
            while b < end {
                let lanes = b..b + LANES;
                let (xs, ys, zs, rs): (&[f32; LANES], &[f32; LANES], &[f32; LANES], &[f32; LANES]) = (
                    self.x[lanes.clone()].try_into().expect("LANES long"),
                    self.y[lanes.clone()].try_into().expect("LANES long"),
                    self.z[lanes.clone()].try_into().expect("LANES long"),
                    self.r[lanes].try_into().expect("LANES long"),
                );
                let mut mask = 0u32;
                for l in 0..LANES {
                    let (dx, dy, dz) = (image(xs[l] - ax, 0), image(ys[l] - ay, 1), zs[l] - az);
                    let r = reach + rs[l];
                    mask |= u32::from(dx * dx + dy * dy + dz * dz < r * r) << l;
                }
                take_lanes(mask, b, end, &mut exact);
                b += LANES;
            }
        }
    }

    /// [`Centres::within_portable`] in eight lanes of AVX: the compiler's own vectors for it
    /// took 19 instructions a candidate (callgrind), most of them gathering the lanes' results.
    ///
    /// # Safety
    /// The CPU must have AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn within_avx(&self, a: usize, reach: f32, ranges: &[(u32, u32)], mut exact: impl FnMut(usize)) {
        use std::arch::x86_64::*;
        let (ax, ay, az) = (_mm256_set1_ps(self.x[a]), _mm256_set1_ps(self.y[a]), _mm256_set1_ps(self.z[a]));
        let reach = _mm256_set1_ps(reach);
        let image = |d: __m256, axis: usize| {
            let size = _mm256_set1_ps(self.size[axis]);
            let above = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(d, _mm256_set1_ps(self.half[axis])), size);
            let below = _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(d, _mm256_set1_ps(-self.half[axis])), size);
            _mm256_add_ps(_mm256_sub_ps(d, above), below)
        };
        let len = self.x.len() - LANES;
        for &(start, end) in ranges {
            let (mut b, end) = (start as usize, end as usize);
            assert!(end <= len);
            while b < end {
                // SAFETY: b < end, and every array runs LANES past the last particle.
                let load = |v: &[f32]| unsafe { _mm256_loadu_ps(v.as_ptr().add(b)) };
                let dx = image(_mm256_sub_ps(load(&self.x), ax), 0);
                let dy = image(_mm256_sub_ps(load(&self.y), ay), 1);
                let dz = _mm256_sub_ps(load(&self.z), az);
                let r = _mm256_add_ps(reach, load(&self.r));
                let d2 =
                    _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
                let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(d2, _mm256_mul_ps(r, r))) as u32;
                take_lanes(mask, b, end, &mut exact);
                b += LANES;
            }
        }
    }
}

/// Calls `exact` with `b` plus each lane set in `mask` that lies before `end`.
#[inline(always)]
fn take_lanes(mut mask: u32, b: usize, end: usize, exact: &mut impl FnMut(usize)) {
    if end - b < LANES {
        mask &= (1 << (end - b)) - 1;
    }
    while mask != 0 {
        exact(b + mask.trailing_zeros() as usize);
        mask &= mask - 1;
    }
}

#[derive(Debug, Default)]
pub struct NeighbourList {
    pub first: Vec<u32>,
    pub second: Vec<u32>,
    pub params: PairParams,
    /// The parameter arrays of the build before last, kept for their allocations.
    spare: PairParams,
    /// Pairs touching each particle: `incident[start[p]..start[p + 1]]`, each a pair index
    /// shifted left by one, low bit set when the particle is the pair's second.
    pub start: Vec<u32>,
    /// Pairs whose first particle is p: `first_start[p]..first_start[p + 1]` (the list is sorted by first).
    pub first_start: Vec<u32>,
    pub incident: Vec<u32>,
    /// Positions at the last build [m].
    reference: Vec<DVec3>,
    pub skin: f64,
    pub builds: u64,
    /// Whether any pair has an adhesion law.
    adhesive: bool,
    /// The stiffness [N/m] and damping [kg/s] of every pair, where the contact law is constant.
    uniform_contact: Option<(f64, f64)>,
    /// Whether every pair has the same cutoff (one material, or none adhesive).
    uniform_cutoff: bool,
    /// The cell neighbours of the last build's grid.
    stencil: Option<Stencil>,
}

impl NeighbourList {
    pub fn new(skin: f64) -> Self {
        NeighbourList { skin, ..Default::default() }
    }

    /// Positions at the last build [m].
    pub fn reference(&self) -> &[DVec3] {
        &self.reference
    }

    /// Whether the two largest squared displacements `moved` [m^2] since the last build call
    /// for a rebuild. A gap shrinks by at most the sum of its two particles' displacements, so a
    /// pair missing from the list (gap above cutoff + skin at the build) cannot have come within
    /// the cutoff while the two largest displacements sum to less than the skin. This is exact,
    /// and rebuilds less often than the usual half-skin test on any particle when a few
    /// particles move much faster than the rest (fines snapping into adhesive contact).
    pub fn is_stale(&self, moved: (f64, f64)) -> bool {
        moved.0.sqrt() + moved.1.sqrt() > self.skin
    }

    /// Sorts the particles by cell and rebuilds the list.
    pub fn rebuild(&mut self, state: &mut State, model: &Model, domain: &Domain) {
        let n = state.len();
        let grid = Grid::new(state, model.max_cutoff() + self.skin, domain);
        let (order, cell_start) = grid.order(state);
        state.permute(&order);
        let previous = Previous {
            first_start: std::mem::take(&mut self.first_start),
            second: std::mem::take(&mut self.second),
            params: std::mem::take(&mut self.params),
            order: &order,
        };
        if self.stencil.as_ref().is_none_or(|s| !s.fits(&grid, domain)) {
            self.stencil = Some(Stencil::new(&grid, domain));
        }
        let stencil = self.stencil.as_ref().expect("made just above");
        // The largest radius in each cell [m]: a cell farther from a particle than their
        // reach cannot hold one of its pairs, and many of a small particle's 26 neighbour
        // cells are that far.
        let cell_radius: Vec<f64> = cell_start
            .windows(2)
            .map(|m| state.radius[m[0] as usize..m[1] as usize].iter().copied().fold(0.0, f64::max))
            .collect();
        let centres = Centres::new(state, domain);
        // Each material's largest cutoff with any material [m].
        let widest_cutoff: Vec<f64> =
            (0..model.materials.len()).map(|m| model.cutoffs_of(m).iter().copied().fold(0.0, f64::max)).collect();
        let skin = self.skin;
        let st: &State = state;
        let search = |a: usize, found: &mut Vec<u32>| {
            let pa = st.position(a);
            let c = grid.cell_of(pa);
            let own = grid.linear(c);
            let ra = st.radius[a];
            let cutoffs = model.cutoffs_of(st.material[a] as usize);
            let widest = ra + widest_cutoff[st.material[a] as usize] + skin;
            // Squared distance along each axis from a to the neighbour cells at offsets -1, 0,
            // +1 [m^2] (zero where a lies outside its clamped cell).
            let near = |axis: usize| {
                let lo = c[axis] as f64 * grid.cell_size[axis];
                [(pa[axis] - lo).max(0.0), 0.0, (lo + grid.cell_size[axis] - pa[axis]).max(0.0)].map(|g| g * g)
            };
            let (near_x, near_y, near_z) = (near(0), near(1), near(2));
            let before = found.len();
            // The ranges of memory the runs within reach cover, swept in one call.
            let mut ranges = [(0u32, 0u32); 27];
            let mut count = 0;
            for run in stencil.runs_of(own) {
                let (first, last, [ix, iy, iz]) = (run.first as usize, run.last as usize, run.nearest);
                // A run farther than the reach of its largest particle is skipped whole; the
                // margin covers the rounding of the box distance against the separations.
                let largest = cell_radius[first..=last].iter().copied().fold(0.0, f64::max);
                let reach = (widest + largest) * (1.0 + 1e-9);
                if near_x[ix as usize] + near_y[iy as usize] + near_z[iz as usize] >= reach * reach {
                    continue;
                }
                let from = if first == own { a as u32 + 1 } else { cell_start[first] };
                ranges[count] = (from, cell_start[last + 1]);
                count += 1;
            }
            centres.within(a, widest, &ranges[..count], |b| {
                // The kinematics record holds the position and the radius.
                let kb = &st.kinematics[b];
                let cutoff = cutoffs[st.material[b] as usize];
                // gap < cutoff + skin, compared squared: no root per candidate.
                let reach = ra + kb.position[3] + cutoff + skin;
                if domain.separation(pa, kb.position()).length_squared() < reach * reach {
                    found.push(b as u32);
                }
            });
            // Wrapped cells come out of order, and small periodic grids visit a cell twice.
            let mine = &mut found[before..];
            mine.sort_unstable();
            let mut kept = 0;
            for j in 0..mine.len() {
                if j == 0 || mine[j] != mine[kept - 1] {
                    mine[kept] = mine[j];
                    kept += 1;
                }
            }
            found.truncate(before + kept);
        };
        // One buffer per task rather than one per particle.
        let pieces: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(SEARCH_CHUNK))
            .into_par_iter()
            .map(|t| {
                let particles = t * SEARCH_CHUNK..((t + 1) * SEARCH_CHUNK).min(n);
                let (mut counts, mut found) = (Vec::with_capacity(particles.len()), Vec::new());
                for a in particles {
                    let before = found.len();
                    search(a, &mut found);
                    counts.push((found.len() - before) as u32);
                }
                (counts, found)
            })
            .collect();
        self.first.clear();
        self.second.clear();
        self.first_start.clear();
        let mut a = 0u32;
        for (counts, found) in &pieces {
            for &count in counts {
                self.first_start.push(self.first.len() as u32);
                self.first.extend(std::iter::repeat_n(a, count as usize));
                a += 1;
            }
            self.second.extend_from_slice(found);
        }
        self.first_start.push(self.first.len() as u32);
        // A pair's parameters depend only on the pair, and cost several evaluations of the
        // adhesion law (its shift and its force held in contact): pairs already in the list
        // keep theirs.
        let mut params = std::mem::take(&mut self.spare);
        params.resize(self.first.len());
        let (first, second) = (&self.first, &self.second);
        let PairParams { cutoff, stiffness, damping, adhesion_in_contact, shift, inverse_smaller_radius } = &mut params;
        let tasks = cutoff
            .par_chunks_mut(PARAMS_CHUNK)
            .zip(stiffness.par_chunks_mut(PARAMS_CHUNK))
            .zip(damping.par_chunks_mut(PARAMS_CHUNK))
            .zip(adhesion_in_contact.par_chunks_mut(PARAMS_CHUNK))
            .zip(shift.par_chunks_mut(PARAMS_CHUNK))
            .zip(inverse_smaller_radius.par_chunks_mut(PARAMS_CHUNK));
        tasks.enumerate().for_each(|(t, (((((cutoff, stiffness), damping), adhesion_in_contact), shift), inverse))| {
            let mut chunk =
                ParamChunk { cutoff, stiffness, damping, adhesion_in_contact, shift, inverse_smaller_radius: inverse };
            for j in 0..chunk.cutoff.len() {
                let k = t * PARAMS_CHUNK + j;
                let values = match previous.index_of(first[k], second[k]) {
                    Some(old) => previous.params.values(old),
                    None => fresh_values(st, model, first[k] as usize, second[k] as usize),
                };
                chunk.set(j, values);
            }
        });
        self.params = params;
        self.spare = previous.params;
        self.adhesive = model.terms.any() && !self.first.is_empty();
        self.uniform_contact = match (model.rules.stiffness, model.rules.damping) {
            (StiffnessRule::Constant(k), DampingRule::Constant(g)) => Some((k, g)),
            _ => None,
        };
        self.uniform_cutoff = self.params.cutoff.iter().all(|x| x.to_bits() == self.params.cutoff[0].to_bits());

        let mut count = vec![0u32; n + 1];
        for (&a, &b) in self.first.iter().zip(&self.second) {
            count[a as usize + 1] += 1;
            count[b as usize + 1] += 1;
        }
        for p in 0..n {
            count[p + 1] += count[p];
        }
        let mut fill = count.clone();
        self.incident = vec![0; 2 * self.first.len()];
        for (k, (&a, &b)) in self.first.iter().zip(&self.second).enumerate() {
            self.incident[fill[a as usize] as usize] = (k as u32) << 1;
            fill[a as usize] += 1;
            self.incident[fill[b as usize] as usize] = ((k as u32) << 1) | 1;
            fill[b as usize] += 1;
        }
        self.start = count;
        self.reference = state.kinematics.iter().map(Kinematics::position).collect();
        self.builds += 1;
    }

    pub fn len(&self) -> usize {
        self.first.len()
    }

    /// Whether any pair of the list has an adhesion law.
    pub fn is_adhesive(&self) -> bool {
        self.adhesive
    }

    /// The stiffness [N/m] and damping [kg/s] shared by every pair, where the contact law is
    /// constant: the force loop then reads them once instead of per pair.
    pub fn uniform_contact(&self) -> Option<(f64, f64)> {
        self.uniform_contact
    }

    /// The stiffness [N/m] and damping [kg/s] of pair `k`, as the force loop applies them.
    #[inline(always)]
    pub fn contact_law(&self, k: usize) -> (f64, f64) {
        self.uniform_contact.unwrap_or_else(|| (f64::from(self.params.stiffness[k]), f64::from(self.params.damping[k])))
    }

    /// Whether every pair of the list has the cutoff of pair 0.
    pub fn has_uniform_cutoff(&self) -> bool {
        self.uniform_cutoff
    }

    /// The number of particles the list was built over.
    pub fn particles(&self) -> usize {
        self.first_start.len().saturating_sub(1)
    }

    /// Bytes held by the list.
    pub fn bytes(&self) -> usize {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        b(&self.first)
            + b(&self.second)
            + self.params.bytes()
            + self.spare.bytes()
            + b(&self.start)
            + b(&self.first_start)
            + b(&self.incident)
            + b(&self.reference)
            + self.stencil.as_ref().map_or(0, Stencil::bytes)
    }

    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }
}

/// The parameters of the pair of particles `a` and `b` as it enters the list. The laws give
/// the same bits with the two particles either way round ([`Model::contact`]), so these do
/// not depend on which of the two the memory order put first: a run resumed from a frame (a
/// fresh list) repeats the original bit for bit.
fn fresh_values(st: &State, model: &Model, a: usize, b: usize) -> PairValues {
    let (ma, mb) = (st.material[a] as usize, st.material[b] as usize);
    let inter = model
        .contact(ma, mb, st.radius[a], st.radius[b])
        .expect("every pair of the scene was given a stiffness when the model was built");
    PairValues {
        cutoff: inter.adhesion.map_or(0.0, |l| l.cutoff),
        stiffness: inter.contact.stiffness as f32,
        damping: inter.contact.damping as f32,
        adhesion_in_contact: inter.adhesion.map_or(0.0, |l| l.in_contact()) as f32,
        shift: inter.adhesion.map_or(0.0, |l| l.shift()),
        inverse_smaller_radius: (1.0 / st.radius[a].min(st.radius[b])) as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Simulation;
    use crate::engine::testing::{across_periodic_sides, adhesive_bench_bed};
    use crate::scene::insertion::Seeded;
    use std::collections::BTreeSet;

    /// Every pair whose gap is below its cutoff plus the skin, by ids: each particle against
    /// all those not farther along x than any pair reaches, also across a periodic side.
    fn all_pairs_within_reach(state: &State, model: &Model, domain: &Domain, skin: f64) -> BTreeSet<(u32, u32)> {
        let r_max = state.radius.iter().copied().fold(0.0, f64::max);
        let widest = 2.0 * r_max + model.max_cutoff() + skin;
        let x = |a: usize| state.position(a).x;
        let mut by_x: Vec<usize> = (0..state.len()).collect();
        by_x.sort_by(|&a, &b| x(a).total_cmp(&x(b)));
        let mut pairs = BTreeSet::new();
        for (i, &a) in by_x.iter().enumerate() {
            let ahead = by_x[i + 1..].iter().take_while(|&&b| x(b) - x(a) < widest);
            let across = by_x.iter().take_while(|&&b| domain.periodic_sides && x(b) + domain.size.x - x(a) < widest);
            for &b in ahead.chain(across).filter(|&&b| b != a) {
                let cutoff = model.cutoff(state.material[a] as usize, state.material[b] as usize);
                let gap = domain.separation(state.position(a), state.position(b)).length()
                    - state.radius[a]
                    - state.radius[b];
                if gap < cutoff + skin {
                    pairs.insert((state.id[a].min(state.id[b]), state.id[a].max(state.id[b])));
                }
            }
        }
        pairs
    }

    /// The pairs of `list` over `state`, by ids, each first before second in memory.
    fn listed_pairs(list: &NeighbourList, state: &State) -> BTreeSet<(u32, u32)> {
        let listed: BTreeSet<(u32, u32)> = (0..list.len())
            .map(|k| {
                assert!(list.first[k] < list.second[k], "pair {k}");
                let (a, b) = (state.id[list.first[k] as usize], state.id[list.second[k] as usize]);
                (a.min(b), a.max(b))
            })
            .collect();
        assert_eq!(listed.len(), list.len(), "a pair listed twice");
        listed
    }

    /// Every third particle of the adhesive bench bed (polydisperse, in contact, within the
    /// cutoff and beyond), as it is between walls and shifted by half a box across periodic
    /// sides: the exhaustive searches over it stay quick.
    fn bench_bed_between_walls_and_across_periodic_sides() -> (Model, [(State, Domain); 2]) {
        let (scene, model, particles) = adhesive_bench_bed();
        let particles: Vec<_> = particles.into_iter().step_by(3).collect();
        let sim = Simulation::new(&scene, model.clone(), &particles).unwrap();
        let mut shifted = sim.state.clone();
        let periodic = across_periodic_sides(&mut shifted.kinematics, &sim.domain);
        (model, [(sim.state, sim.domain), (shifted, periodic)])
    }

    /// The cell search with its pruning of far cells finds exactly the pairs of the exhaustive
    /// search, on the adhesive bench bed (polydisperse, walls) and on the same bed shifted by
    /// half a box across periodic sides, for a small and a large skin.
    #[test]
    fn the_list_holds_exactly_the_pairs_within_reach() {
        let (model, beds) = bench_bed_between_walls_and_across_periodic_sides();
        for (state, domain) in &beds {
            for skin in [0.1e-6, 3e-6] {
                let mut state = state.clone();
                let mut list = NeighbourList::new(skin);
                list.rebuild(&mut state, &model, domain);
                let listed = listed_pairs(&list, &state);
                let expected = all_pairs_within_reach(&state, &model, domain, skin);
                assert!(expected.len() > state.len(), "{} pairs", expected.len());
                assert_eq!(listed, expected, "periodic {}, skin {skin:e} m", domain.periodic_sides);
            }
        }
    }

    /// A bed 300 by 60 particles wide and two high (the bench bed's materials, radii 0.8-1.6 um
    /// on a lattice 3.4 um apart, jittered): planes of cells across z would hold half its 36,000
    /// particles, so the grid numbers its cells with x, the longest axis, slowest, and the list
    /// still holds exactly the pairs within reach, between walls and across periodic sides.
    #[test]
    fn a_wide_shallow_bed_is_numbered_along_its_longest_axis_and_lists_exactly_the_pairs_within_reach() {
        let (scene, model, _) = adhesive_bench_bed();
        let (nx, ny, pitch) = (300, 60, 3.4e-6);
        let mut particles = Vec::new();
        for (i, j, layer) in (0..nx).flat_map(|i| (0..ny).flat_map(move |j| [(i, j, 0), (i, j, 1)])) {
            // A fixed scatter of offsets and radii (a Weyl sequence), so that the test is the
            // same on every run.
            let u = |k: u32| ((i * 7919 + j * 104_729 + layer * 1_299_709 + k * 15_485_863) as f64 * 0.618_034).fract();
            let radius = 0.8e-6 + 0.8e-6 * u(0);
            let centre =
                [(i as f64 + 0.5) * pitch + 0.2e-6 * (u(1) - 0.5), (j as f64 + 0.5) * pitch + 0.2e-6 * (u(2) - 0.5)];
            let z = 1.7e-6 + f64::from(layer) * pitch;
            let material = (u(3) * model.materials.len() as f64) as usize;
            particles.push(Seeded { position: [centre[0], centre[1], z], radius, material, velocity: [0.0; 3] });
        }
        let walls =
            Domain { size: DVec3::new(nx as f64 * pitch, ny as f64 * pitch, scene.box_size[2]), periodic_sides: false };
        let periodic = Domain { periodic_sides: true, ..walls };
        for domain in [walls, periodic] {
            let mut state = State::new(&model, &particles).unwrap();
            let skin = 1e-6;
            let grid = Grid::new(&state, model.max_cutoff() + skin, &domain);
            assert_eq!((grid.dims[2], grid.axes), (2, [1, 2, 0]), "dims {:?}", grid.dims);
            let mut list = NeighbourList::new(skin);
            list.rebuild(&mut state, &model, &domain);
            let expected = all_pairs_within_reach(&state, &model, &domain, skin);
            assert!(expected.len() > state.len(), "{} pairs", expected.len());
            assert_eq!(listed_pairs(&list, &state), expected, "periodic {}", domain.periodic_sides);
        }
    }

    /// The f32 candidate test passes every pair within reach, in its portable form and in
    /// AVX, and both forms pass the same candidates: on the adhesive bench bed with walls and
    /// across periodic sides, each particle tested against all the others.
    #[test]
    fn both_forms_of_the_candidate_test_pass_the_same_candidates_and_every_pair_within_reach() {
        let (model, beds) = bench_bed_between_walls_and_across_periodic_sides();
        let skin = 1e-6;
        for (state, domain) in &beds {
            let centres = Centres::new(state, domain);
            let everyone = [(0, state.len() as u32)];
            let mut passed = 0;
            for a in 0..state.len() {
                let reach = state.radius[a] + model.max_cutoff() + skin;
                let mut portable = Vec::new();
                centres.within_portable(a, centres.widened(reach), &everyone, |b| portable.push(b));
                #[cfg(target_arch = "x86_64")]
                if centres.avx {
                    let mut avx = Vec::new();
                    // SAFETY: the CPU has AVX.
                    unsafe { centres.within_avx(a, centres.widened(reach), &everyone, |b| avx.push(b)) };
                    assert_eq!(portable, avx, "particle {a}, periodic {}", domain.periodic_sides);
                }
                for b in 0..state.len() {
                    let limit = reach + state.radius[b];
                    if domain.separation(state.position(a), state.position(b)).length_squared() < limit * limit {
                        assert!(portable.contains(&b), "{a} and {b}, periodic {}", domain.periodic_sides);
                    }
                }
                passed += portable.len();
            }
            // About four a particle are within reach (both ways round): the test is not wide.
            assert!(passed < 6 * state.len(), "{passed} candidates passed");
        }
    }
}
