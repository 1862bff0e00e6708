//! Verlet list over a cell grid. The list holds every pair whose gap is below its adhesion
//! cutoff plus the skin, and is rebuilt once the two particles that moved most have together
//! moved the skin. Each rebuild also sorts the particles by cell (then id), so that neighbours
//! sit close in memory, and caches per pair what depends only on the pair: the stiffness, the
//! damping and the adhesive force held in contact (Eq 26, 27 and PHYSICS.md item 7).

use super::domain::Domain;
use super::state::{Kinematics, State};
use crate::model::Model;
use crate::physics::adhesion::Adhesion;
use glam::DVec3;
use rayon::prelude::*;

/// What the force loop needs of the pairs, fixed while a pair is in the list: one array per
/// field, indexed by pair, so that a batch of consecutive pairs loads a field as one vector.
#[derive(Debug, Clone, Default)]
pub struct PairParams {
    /// Adhesion cutoff gap [m]; zero without adhesion.
    pub cutoff: Vec<f64>,
    /// Contact stiffness [N/m].
    pub stiffness: Vec<f64>,
    /// Contact damping [kg/s].
    pub damping: Vec<f64>,
    /// Adhesive force held while in contact [N], attraction positive.
    pub adhesion_in_contact: Vec<f64>,
}

/// One pair's entries of [`PairParams`].
#[derive(Debug, Clone, Copy)]
struct PairValues {
    cutoff: f64,
    stiffness: f64,
    damping: f64,
    adhesion_in_contact: f64,
}

impl PairParams {
    fn values(&self, k: usize) -> PairValues {
        PairValues {
            cutoff: self.cutoff[k],
            stiffness: self.stiffness[k],
            damping: self.damping[k],
            adhesion_in_contact: self.adhesion_in_contact[k],
        }
    }

    fn push(&mut self, v: PairValues) {
        self.cutoff.push(v.cutoff);
        self.stiffness.push(v.stiffness);
        self.damping.push(v.damping);
        self.adhesion_in_contact.push(v.adhesion_in_contact);
    }

    fn bytes(&self) -> usize {
        8 * (self.cutoff.capacity()
            + self.stiffness.capacity()
            + self.damping.capacity()
            + self.adhesion_in_contact.capacity())
    }
}

/// The list before a rebuild, in the memory order before the particles were sorted anew.
struct Previous<'a> {
    first_start: Vec<u32>,
    second: Vec<u32>,
    params: PairParams,
    laws: Vec<Option<Adhesion>>,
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
    /// The adhesion law of each pair, evaluated only between contact and cutoff.
    pub laws: Vec<Option<Adhesion>>,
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
    /// Whether every pair has the same stiffness and damping (a constant contact law).
    uniform_contact: bool,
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
            laws: std::mem::take(&mut self.laws),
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
        let skin = self.skin;
        let st: &State = state;
        let neighbours: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|a| {
                let pa = st.position(a);
                let c = cell_of(pa);
                let own = linear(c);
                let ra = st.radius[a];
                let cutoffs = model.cutoffs_of(st.material[a] as usize);
                let mut found = Vec::new();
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
                            // Memory follows the cells: a cell before a's holds only particles
                            // before a, a cell after it only particles after a.
                            let cell = linear([x, y, z]);
                            if cell < own {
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
                    }
                }
                // Small periodic grids visit a cell twice.
                found.sort_unstable();
                found.dedup();
                found
            })
            .collect();
        self.first.clear();
        self.second.clear();
        self.first_start.clear();
        for (a, list) in neighbours.iter().enumerate() {
            self.first_start.push(self.first.len() as u32);
            for &b in list {
                self.first.push(a as u32);
                self.second.push(b);
            }
        }
        self.first_start.push(self.first.len() as u32);
        // A pair's parameters depend only on the pair, and cost several evaluations of the
        // adhesion law (its shift and its force held in contact): pairs already in the list
        // keep theirs.
        let pairs: Vec<(PairValues, Option<Adhesion>)> = self
            .first
            .par_iter()
            .zip(&self.second)
            .with_min_len(1024)
            .map(|(&a, &b)| {
                if let Some(k) = previous.index_of(a, b) {
                    return (previous.params.values(k), previous.laws[k]);
                }
                // In id order, so that the parameters do not depend on which of the two the
                // memory order put first when the pair entered the list: a run resumed from a
                // frame (a fresh list) then repeats the original bit for bit.
                let (a, b) = if st.id[a as usize] < st.id[b as usize] { (a, b) } else { (b, a) };
                let (a, b) = (a as usize, b as usize);
                let (ma, mb) = (st.material[a] as usize, st.material[b] as usize);
                let inter = model
                    .contact(ma, mb, st.radius[a], st.radius[b])
                    .expect("every pair of the scene was given a stiffness when the model was built");
                let values = PairValues {
                    cutoff: inter.adhesion.map_or(0.0, |l| l.cutoff),
                    stiffness: inter.contact.stiffness,
                    damping: inter.contact.damping,
                    adhesion_in_contact: inter.adhesion.map_or(0.0, |l| l.in_contact()),
                };
                (values, inter.adhesion)
            })
            .collect();
        self.params = PairParams::default();
        self.laws = Vec::with_capacity(pairs.len());
        for (values, law) in pairs {
            self.params.push(values);
            self.laws.push(law);
        }
        self.adhesive = self.laws.iter().any(Option::is_some);
        let same = |v: &[f64]| v.iter().all(|x| x.to_bits() == v[0].to_bits());
        self.uniform_contact = same(&self.params.stiffness) && same(&self.params.damping);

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

    /// Whether every pair of the list has the same stiffness and damping, those of pair 0:
    /// the force loop then reads them once instead of per pair.
    pub fn has_uniform_contact(&self) -> bool {
        self.uniform_contact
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
            + b(&self.laws)
            + b(&self.start)
            + b(&self.first_start)
            + b(&self.incident)
            + b(&self.reference)
    }

    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }
}
