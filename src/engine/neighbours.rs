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
}

/// One pair's entries of [`PairParams`].
#[derive(Debug, Clone, Copy)]
struct PairValues {
    cutoff: f64,
    stiffness: f32,
    damping: f32,
    adhesion_in_contact: f32,
    shift: f64,
}

impl PairParams {
    fn values(&self, k: usize) -> PairValues {
        PairValues {
            cutoff: self.cutoff[k],
            stiffness: self.stiffness[k],
            damping: self.damping[k],
            adhesion_in_contact: self.adhesion_in_contact[k],
            shift: self.shift[k],
        }
    }

    /// Every array `len` long, keeping what was allocated.
    fn resize(&mut self, len: usize) {
        self.cutoff.resize(len, 0.0);
        self.stiffness.resize(len, 0.0);
        self.damping.resize(len, 0.0);
        self.adhesion_in_contact.resize(len, 0.0);
        self.shift.resize(len, 0.0);
    }

    fn bytes(&self) -> usize {
        8 * (self.cutoff.capacity() + self.shift.capacity())
            + 4 * (self.stiffness.capacity() + self.damping.capacity() + self.adhesion_in_contact.capacity())
    }
}

/// One task's share of the arrays of [`PairParams`], written in place.
struct ParamChunk<'a> {
    cutoff: &'a mut [f64],
    stiffness: &'a mut [f32],
    damping: &'a mut [f32],
    adhesion_in_contact: &'a mut [f32],
    shift: &'a mut [f64],
}

impl ParamChunk<'_> {
    fn set(&mut self, j: usize, v: PairValues) {
        self.cutoff[j] = v.cutoff;
        self.stiffness[j] = v.stiffness;
        self.damping[j] = v.damping;
        self.adhesion_in_contact[j] = v.adhesion_in_contact;
        self.shift[j] = v.shift;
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
        let r_max = state.radius.iter().copied().fold(0.0, f64::max);
        let cell = 2.0 * r_max + model.max_cutoff() + self.skin;
        let z_top = state.kinematics.iter().map(|k| k.position[2]).fold(0.0, f64::max);
        let dims = [
            ((domain.size.x / cell).floor() as i64).max(1),
            ((domain.size.y / cell).floor() as i64).max(1),
            ((z_top / cell).floor() as i64 + 1).max(1),
        ];
        let cell_size = DVec3::new(domain.size.x / dims[0] as f64, domain.size.y / dims[1] as f64, cell);
        // Truncation, not floor (a library call without SSE4.1): the two differ only below
        // zero, which the clamp maps to the first cell either way.
        let cell_of = |p: DVec3| -> [i64; 3] {
            let c = p / cell_size;
            [(c.x as i64).clamp(0, dims[0] - 1), (c.y as i64).clamp(0, dims[1] - 1), (c.z as i64).clamp(0, dims[2] - 1)]
        };
        let linear = |c: [i64; 3]| ((c[2] * dims[1] + c[1]) * dims[0] + c[0]) as usize;
        let mut order: Vec<u32> = (0..n as u32).collect();
        let keys: Vec<(usize, u32)> = (0..n).map(|i| (linear(cell_of(state.position(i))), state.id[i])).collect();
        order.sort_unstable_by_key(|&i| keys[i as usize]);
        state.permute(&order);
        let previous = Previous {
            first_start: std::mem::take(&mut self.first_start),
            second: std::mem::take(&mut self.second),
            params: std::mem::take(&mut self.params),
            order: &order,
        };

        let cells = (dims[0] * dims[1] * dims[2]) as usize;
        let mut cell_start = vec![0u32; cells + 1];
        for k in &state.kinematics {
            cell_start[linear(cell_of(k.position())) + 1] += 1;
        }
        for c in 0..cells {
            cell_start[c + 1] += cell_start[c];
        }
        // The largest radius in each cell [m]: a cell farther from a particle than their
        // reach cannot hold one of its pairs, and many of a small particle's 26 neighbour
        // cells are that far.
        let mut cell_radius = vec![0.0f64; cells];
        for (c, r) in cell_radius.iter_mut().enumerate() {
            let members = cell_start[c] as usize..cell_start[c + 1] as usize;
            *r = state.radius[members].iter().copied().fold(0.0, f64::max);
        }
        // Each cell's neighbours that can hold partners of its particles, once per build:
        // memory follows the cells, so a cell before another holds only particles before the
        // other's, and only cells from a particle's own on hold partners after it in memory.
        // Each entry is the cell and its offset (dx, dy, dz) as one index into 3 x 3 x 3.
        let mut forward_start = Vec::with_capacity(cells + 1);
        let mut forward: Vec<(u32, u8)> = Vec::with_capacity(14 * cells);
        for own in 0..cells {
            forward_start.push(forward.len() as u32);
            let c = [own as i64 % dims[0], own as i64 / dims[0] % dims[1], own as i64 / (dims[0] * dims[1])];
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
                        let cell = linear([x, y, z]);
                        if cell >= own {
                            forward.push((cell as u32, ((dz + 1) * 9 + (dy + 1) * 3 + dx + 1) as u8));
                        }
                    }
                }
            }
        }
        forward_start.push(forward.len() as u32);
        // Each material's largest cutoff with any material [m].
        let widest_cutoff: Vec<f64> =
            (0..model.materials.len()).map(|m| model.cutoffs_of(m).iter().copied().fold(0.0, f64::max)).collect();
        let skin = self.skin;
        let st: &State = state;
        let search = |a: usize, found: &mut Vec<u32>| {
            let pa = st.position(a);
            let c = cell_of(pa);
            let own = linear(c);
            let ra = st.radius[a];
            let cutoffs = model.cutoffs_of(st.material[a] as usize);
            let widest = ra + widest_cutoff[st.material[a] as usize] + skin;
            // Squared distance along each axis from a to the neighbour cells at offsets -1, 0,
            // +1 [m^2] (zero where a lies outside its clamped cell).
            let near = |axis: usize| {
                let lo = c[axis] as f64 * cell_size[axis];
                [(pa[axis] - lo).max(0.0), 0.0, (lo + cell_size[axis] - pa[axis]).max(0.0)].map(|g| g * g)
            };
            let (near_x, near_y, near_z) = (near(0), near(1), near(2));
            let before = found.len();
            for &(cell, offset) in &forward[forward_start[own] as usize..forward_start[own + 1] as usize] {
                let (cell, offset) = (cell as usize, offset as usize);
                // A cell farther than the reach of its largest particle is skipped whole; the
                // margin covers the rounding of the box distance against the separations.
                let reach = (widest + cell_radius[cell]) * (1.0 + 1e-9);
                if near_x[offset % 3] + near_y[offset / 3 % 3] + near_z[offset / 9] >= reach * reach {
                    continue;
                }
                let from = if cell == own { a + 1 } else { cell_start[cell] as usize };
                for b in from..cell_start[cell + 1] as usize {
                    // The kinematics record holds the position and the radius.
                    let kb = &st.kinematics[b];
                    let cutoff = cutoffs[st.material[b] as usize];
                    // gap < cutoff + skin, compared squared: no root per candidate.
                    let reach = ra + kb.position[3] + cutoff + skin;
                    if domain.separation(pa, kb.position()).length_squared() < reach * reach {
                        found.push(b as u32);
                    }
                }
            }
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
        let PairParams { cutoff, stiffness, damping, adhesion_in_contact, shift } = &mut params;
        let tasks = cutoff
            .par_chunks_mut(PARAMS_CHUNK)
            .zip(stiffness.par_chunks_mut(PARAMS_CHUNK))
            .zip(damping.par_chunks_mut(PARAMS_CHUNK))
            .zip(adhesion_in_contact.par_chunks_mut(PARAMS_CHUNK))
            .zip(shift.par_chunks_mut(PARAMS_CHUNK));
        tasks.enumerate().for_each(|(t, ((((cutoff, stiffness), damping), adhesion_in_contact), shift))| {
            let mut chunk = ParamChunk { cutoff, stiffness, damping, adhesion_in_contact, shift };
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
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Simulation;
    use crate::engine::testing::{across_periodic_sides, adhesive_bench_bed};
    use std::collections::BTreeSet;

    /// Every pair whose gap is below its cutoff plus the skin, by ids, from all n^2 / 2 pairs.
    fn all_pairs_within_reach(state: &State, model: &Model, domain: &Domain, skin: f64) -> BTreeSet<(u32, u32)> {
        let mut pairs = BTreeSet::new();
        for a in 0..state.len() {
            for b in a + 1..state.len() {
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

    /// The cell search with its pruning of far cells finds exactly the pairs of the exhaustive
    /// search, on the adhesive bench bed (polydisperse, walls) and on the same bed shifted by
    /// half a box across periodic sides, for a small and a large skin.
    #[test]
    fn the_list_holds_exactly_the_pairs_within_reach() {
        let (scene, model, particles) = adhesive_bench_bed();
        // Every third particle: the exhaustive search stays quick.
        let particles: Vec<_> = particles.into_iter().step_by(3).collect();
        let sim = Simulation::new(&scene, model.clone(), &particles).unwrap();
        let mut shifted = sim.state.clone();
        let periodic = across_periodic_sides(&mut shifted.kinematics, &sim.domain);
        for (state, domain) in [(&sim.state, &sim.domain), (&shifted, &periodic)] {
            for skin in [0.1e-6, 3e-6] {
                let mut state = state.clone();
                let mut list = NeighbourList::new(skin);
                list.rebuild(&mut state, &model, domain);
                let listed: BTreeSet<(u32, u32)> = (0..list.len())
                    .map(|k| {
                        let (a, b) = (state.id[list.first[k] as usize], state.id[list.second[k] as usize]);
                        (a.min(b), a.max(b))
                    })
                    .collect();
                assert_eq!(listed.len(), list.len(), "a pair listed twice");
                let expected = all_pairs_within_reach(&state, &model, domain, skin);
                assert!(expected.len() > state.len(), "{} pairs", expected.len());
                assert_eq!(listed, expected, "periodic {}, skin {skin:e} m", domain.periodic_sides);
            }
        }
    }
}
