//! Force evaluation whose result does not depend on the thread count. Each particle's force
//! is its body, drag and wall forces, then its pair forces added in pair-index order. On one
//! thread each pair's force is scattered to its two particles as it is computed, in pair
//! order; on several each pair's force goes to its own slot (in parallel) and each particle
//! gathers its slots through the incidence list, which holds them in the same pair-index
//! order. So the sums are the same floating-point operations in the same order, bit for bit.
//!
//! On x86-64 with AVX2 the pairs go through the arithmetic four at a time ([`avx2`]), so
//! that the root and the division, which bound the scalar loop, are shared by four pairs.
//! The vector and the scalar forms of each operation round alike (IEEE 754, and Rust fuses
//! no multiply-adds), so the result is the same on machines with and without AVX2.

use super::domain::Domain;
use super::neighbours::NeighbourList;
use super::state::{Kinematics, State};
use crate::model::Model;
use glam::{DVec3, DVec4};
use rayon::prelude::*;
use std::ops::Range;

/// Pairs the kernel takes at a time: a range of pairs of a multiple of this length has no
/// scalar tail.
pub const LANES: usize = 4;

/// Pairs per task on the parallel path.
const BLOCK: usize = 2048;

/// Fewer pairs than this are summed on one thread whatever the pool size.
const PARALLEL_MIN_PAIRS: usize = 16_384;

/// Where the pair forces go, in pair order.
trait PairSink {
    /// The force `f` [N] (then 0) of pair `k` on its first particle.
    fn put(&mut self, k: usize, f: DVec4);

    /// [`PairSink::put`] from the vector kernel, as one register.
    ///
    /// # Safety
    /// The CPU must have AVX2, and `k` must be one of the pairs the sink was made for.
    #[cfg(target_arch = "x86_64")]
    unsafe fn put_avx2(&mut self, k: usize, f: std::arch::x86_64::__m256d);

    /// Asks the cache for what [`PairSink::put`] will touch of particle `p`.
    #[cfg(target_arch = "x86_64")]
    fn prefetch(&self, p: usize);
}

/// One thread: each force added to its first particle and taken from its second as it is
/// computed.
struct Scatter<'a> {
    force: &'a mut [DVec4],
    first: &'a [u32],
    second: &'a [u32],
}

impl<'a> Scatter<'a> {
    /// A sink for the pairs of `list` into `force`, which has an entry for each of its particles.
    fn new(force: &'a mut [DVec4], list: &'a NeighbourList) -> Self {
        assert!(force.len() >= list.particles() && list.first.len() == list.len() && list.second.len() == list.len());
        Scatter { force, first: &list.first, second: &list.second }
    }
}

impl PairSink for Scatter<'_> {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn prefetch(&self, p: usize) {
        use std::arch::x86_64::*;
        // SAFETY: a prefetch of any address is harmless; `p` is a particle of the list.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(self.force.as_ptr().wrapping_add(p).cast()) };
    }

    #[inline(always)]
    fn put(&mut self, k: usize, f: DVec4) {
        self.force[self.first[k] as usize] += f;
        self.force[self.second[k] as usize] -= f;
    }

    /// One 32-byte load and store per particle: the compiler splits the lanes of a glam
    /// subtraction into pieces, and the next pair's load of the same force then cannot be
    /// forwarded from them.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn put_avx2(&mut self, k: usize, f: std::arch::x86_64::__m256d) {
        use std::arch::x86_64::*;
        // SAFETY: `k` is a pair of the list and both its particles have a force
        // ([`Scatter::new`]), so no index needs a check here, where the kernel spent a tenth of
        // its instructions on them; a DVec4 is four f64 (repr C); AVX2 is the caller's guarantee.
        unsafe {
            let force = self.force.as_mut_ptr();
            let a: *mut f64 = force.add(*self.first.get_unchecked(k) as usize).cast();
            _mm256_storeu_pd(a, _mm256_add_pd(_mm256_loadu_pd(a), f));
            let b: *mut f64 = force.add(*self.second.get_unchecked(k) as usize).cast();
            _mm256_storeu_pd(b, _mm256_sub_pd(_mm256_loadu_pd(b), f));
        }
    }
}

/// Several threads: each force in its pair's slot of a block starting at pair `first_pair`.
struct Slots<'a> {
    block: &'a mut [DVec4],
    first_pair: usize,
}

impl PairSink for Slots<'_> {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn prefetch(&self, _: usize) {}

    #[inline(always)]
    fn put(&mut self, k: usize, f: DVec4) {
        self.block[k - self.first_pair] = f;
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn put_avx2(&mut self, k: usize, f: std::arch::x86_64::__m256d) {
        let slot: *mut f64 = (&mut self.block[k - self.first_pair] as *mut DVec4).cast();
        // SAFETY: a DVec4 is four f64 (repr C); AVX2 is the caller's guarantee.
        unsafe { std::arch::x86_64::_mm256_storeu_pd(slot, f) };
    }
}

/// Gives `sink` the force of each pair of `pairs`, in pair order; returns the largest overlap
/// over the smaller radius among them (0 where none touch).
#[inline(always)]
fn for_each_pair_force(
    kin: &[Kinematics],
    model: &Model,
    list: &NeighbourList,
    domain: &Domain,
    pairs: Range<usize>,
    sink: &mut impl PairSink,
) -> f64 {
    let (mut scalar_from, mut peak) = (pairs.start, 0.0f64);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        scalar_from = pairs.end - pairs.len() % LANES;
        let batches = pairs.start..scalar_from;
        // SAFETY: the CPU has AVX2, and every pair of the list indexes `kin` (the list was
        // built over these particles; checked once here).
        assert!(list.len() >= pairs.end && kin.len() >= list.particles());
        let (m, l, d) = (model, list, domain);
        peak = unsafe {
            match (list.is_adhesive(), list.uniform_contact().is_some()) {
                (true, true) => avx2::pair_forces::<true, true>(kin, m, l, d, batches, sink),
                (true, false) => avx2::pair_forces::<true, false>(kin, m, l, d, batches, sink),
                (false, true) => avx2::pair_forces::<false, true>(kin, m, l, d, batches, sink),
                (false, false) => avx2::pair_forces::<false, false>(kin, m, l, d, batches, sink),
            }
        };
    }
    for k in scalar_from..pairs.end {
        let (force, overlap) = pair_force(kin, model, list, domain, k);
        sink.put(k, force.extend(0.0));
        peak = peak.max(overlap);
    }
    peak
}

/// Force of pair `k` on its first particle [N] (the second gets the opposite), from Eq 14:
/// the spring-dashpot repulsion k delta + gamma d(delta)/dt in contact, minus the adhesion
/// (held in contact, the shifted law between contact and cutoff), along the line of centres;
/// and the overlap over the smaller radius (negative apart), for the overlap watch.
/// [`avx2::pair_forces`] does the same operations, in the same order, on four pairs at once.
#[inline(always)]
pub fn pair_force(kin: &[Kinematics], model: &Model, list: &NeighbourList, domain: &Domain, k: usize) -> (DVec3, f64) {
    let (a, b) = (&kin[list.first[k] as usize], &kin[list.second[k] as usize]);
    let p = &list.params;
    let d = domain.separation(a.position(), b.position());
    let u = a.predicted_velocity() - b.predicted_velocity();
    let r = (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
    let gap = r - (b.position[3] + a.position[3]);
    // One division serves the normal and the speed.
    let inv_r = 1.0 / r;
    let approach = (u.x * d.x + u.y * d.y + u.z * d.z) * inv_r;
    let (stiffness, damping) = list.contact_law(k);
    let contact = stiffness * -gap + damping * approach - f64::from(p.adhesion_in_contact[k]);
    // Half the pairs of a dense bed touch: a select, not a branch.
    let mut repulsion = if gap < 0.0 { contact } else { 0.0 };
    if gap >= 0.0 && gap < p.cutoff[k] {
        repulsion = -adhesion_out_of_contact(model, list, k, (a, b), gap);
    }
    let scale = -repulsion * inv_r;
    (DVec3::new(d.x * scale, d.y * scale, d.z * scale), -gap * f64::from(p.inverse_smaller_radius[k]))
}

/// The applied adhesion [N] of pair `k` of particles `a`, `b` at a `gap` [m] between contact
/// and cutoff, from their kinematics records (radius and material), which are in cache, where
/// the particles' other arrays are not.
#[inline(always)]
pub(super) fn adhesion_out_of_contact(
    model: &Model,
    list: &NeighbourList,
    k: usize,
    (a, b): (&Kinematics, &Kinematics),
    gap: f64,
) -> f64 {
    model.adhesion_out_of_contact(a.material(), b.material(), a.radius(), b.radius(), list.params.shift[k], gap)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::super::lanes::{load, minimum_image, store, transpose, widen};
    use super::{Domain, Kinematics, LANES, Model, NeighbourList, PairSink, adhesion_out_of_contact};
    use std::arch::x86_64::*;
    use std::ops::Range;

    /// Pairs ahead whose second particle's records (kinematics and force) the loop asks the
    /// cache for. A second particle lies up to a plane of cells ahead of the first in memory,
    /// and the pairs jump between the rows of the stencil, a pattern the hardware prefetchers
    /// do not follow: on settled beds of 100,000 and 1,000,000 particles the loop waited for
    /// those records a fifth and a third of its time (BENCHMARKS.md, "Scaling").
    const AHEAD: usize = 32;

    /// Fewer particles than this and their kinematics and forces (96 bytes each) fit a 2 MiB
    /// L2, where the prefetches are instructions for nothing: no gain was measured on the
    /// 7,200-particle beds or the paper scene.
    const PREFETCH_MIN_PARTICLES: usize = 16_384;

    /// [`super::pair_force`] on `pairs`, four at a time, each force given to `sink` in pair
    /// order, and the largest of their overlaps over the smaller radius (0 if none touch);
    /// `pairs.len()` is a multiple of four. Without `ADHESIVE` the list has no
    /// adhesion, and its adhesion fields are not read; with `UNIFORM` every pair has the
    /// list's one stiffness and damping, which are read once, as is the cutoff where the list
    /// has one for all pairs.
    ///
    /// # Safety
    /// The CPU must have AVX2, and every pair in range must index `kin`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn pair_forces<const ADHESIVE: bool, const UNIFORM: bool>(
        kinematics: &[Kinematics],
        model: &Model,
        list: &NeighbourList,
        domain: &Domain,
        pairs: Range<usize>,
        sink: &mut impl PairSink,
    ) -> f64 {
        debug_assert_eq!(pairs.len() % LANES, 0);
        let kin = kinematics.as_ptr();
        let p = &list.params;
        let (size_x, size_y) = (_mm256_set1_pd(domain.size.x), _mm256_set1_pd(domain.size.y));
        let (half_x, half_y) = (_mm256_set1_pd(0.5 * domain.size.x), _mm256_set1_pd(0.5 * domain.size.y));
        let zero = _mm256_setzero_pd();
        let sign = _mm256_set1_pd(-0.0);
        let (uniform_stiffness, uniform_damping) = match list.uniform_contact() {
            Some((k, g)) if UNIFORM => (_mm256_set1_pd(k), _mm256_set1_pd(g)),
            _ => (zero, zero),
        };
        // One material pair, one cutoff: an array fewer to stream through the cache.
        let uniform_cutoff = list.has_uniform_cutoff();
        let first_cutoff = _mm256_set1_pd(p.cutoff.first().copied().unwrap_or(0.0));
        // The fourth lane of a position is the radius: flipping its sign in the first
        // particle makes the difference of the records carry the sum of the radii.
        let radius_sign = _mm256_set_pd(-0.0, 0.0, 0.0, 0.0);
        let params = [&p.stiffness, &p.damping, &p.adhesion_in_contact];
        assert!(list.first.len() >= pairs.end && list.second.len() >= pairs.end);
        assert!(params.iter().all(|v| v.len() >= pairs.end) && p.cutoff.len() >= pairs.end);
        assert!(p.inverse_smaller_radius.len() >= pairs.end);
        let mut peak = zero;
        let (first, second) = (list.first.as_ptr(), list.second.as_ptr());
        let ahead_end = if list.particles() >= PREFETCH_MIN_PARTICLES { list.len().saturating_sub(AHEAD) } else { 0 };
        for k in pairs.step_by(LANES) {
            if k < ahead_end {
                for l in 0..LANES {
                    // SAFETY: k + AHEAD + l < list.len() is a pair of the list, and its second
                    // particle is in `kin`; a prefetch reads nothing.
                    let b = unsafe { *second.add(k + AHEAD + l) } as usize;
                    _mm_prefetch::<_MM_HINT_T0>(unsafe { kin.add(b) }.cast());
                    sink.prefetch(b);
                }
            }
            // Each lane's separation and relative velocity as [x, y, z, radius sum or 0],
            // then transposed.
            let mut d = [zero; LANES];
            let mut u = [zero; LANES];
            for l in 0..LANES {
                // SAFETY: `k + l` is a pair of the list (checked above), and both its particles
                // are in `kin` (the caller's guarantee).
                let (ka, kb): (&Kinematics, &Kinematics) =
                    unsafe { (&*kin.add(*first.add(k + l) as usize), &*kin.add(*second.add(k + l) as usize)) };
                d[l] = _mm256_sub_pd(load(&kb.position), _mm256_xor_pd(load(&ka.position), radius_sign));
                u[l] = _mm256_sub_pd(load(&ka.predicted_velocity), load(&kb.predicted_velocity));
            }
            let [mut dx, mut dy, dz, radius_sum] = transpose(d);
            let [ux, uy, uz, _] = transpose(u);
            if domain.periodic_sides {
                dx = minimum_image(dx, size_x, half_x);
                dy = minimum_image(dy, size_y, half_y);
            }
            let r2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
            let r = _mm256_sqrt_pd(r2);
            let gap = _mm256_sub_pd(r, radius_sum);
            // SAFETY: as for the parameters below.
            let overlap = _mm256_mul_pd(_mm256_xor_pd(gap, sign), unsafe { widen(&p.inverse_smaller_radius, k) });
            // A NaN ratio keeps the peak: the watchdog's finiteness check reports it.
            peak = _mm256_max_pd(overlap, peak);
            let inv_r = _mm256_div_pd(_mm256_set1_pd(1.0), r);
            let dot = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(ux, dx), _mm256_mul_pd(uy, dy)), _mm256_mul_pd(uz, dz));
            let approach = _mm256_mul_pd(dot, inv_r);
            // SAFETY (the three widenings): pairs `k..k + 4` are in every parameter array
            // (checked above).
            let (stiffness, damping) = if UNIFORM {
                (uniform_stiffness, uniform_damping)
            } else {
                unsafe { (widen(&p.stiffness, k), widen(&p.damping, k)) }
            };
            let spring_dashpot =
                _mm256_add_pd(_mm256_mul_pd(stiffness, _mm256_xor_pd(gap, sign)), _mm256_mul_pd(damping, approach));
            let contact = if ADHESIVE {
                _mm256_sub_pd(spring_dashpot, unsafe { widen(&p.adhesion_in_contact, k) })
            } else {
                spring_dashpot
            };
            let touching = _mm256_cmp_pd::<_CMP_LT_OQ>(gap, zero);
            let repulsion = _mm256_and_pd(touching, contact);
            if ADHESIVE {
                let cutoff = if uniform_cutoff { first_cutoff } else { load(&p.cutoff[k..k + LANES]) };
                let within_cutoff = _mm256_andnot_pd(touching, _mm256_cmp_pd::<_CMP_LT_OQ>(gap, cutoff));
                let mask = _mm256_movemask_pd(within_cutoff);
                if mask != 0 {
                    // SAFETY: as for this batch; AVX2 is enabled here.
                    unsafe {
                        put_with_adhesion(kinematics, model, list, k, mask, [dx, dy, dz], inv_r, gap, repulsion, sink)
                    };
                    continue;
                }
            }
            // SAFETY: as for this batch; AVX2 is enabled here.
            unsafe { put(k, [dx, dy, dz], inv_r, repulsion, sink) };
        }
        store(peak).into_iter().fold(0.0, f64::max)
    }

    /// Gives `sink` the forces of pairs `k..k + 4`: `repulsion` [N] along the separations
    /// `d` [m], whose reciprocal lengths are `inv_r` [1/m].
    ///
    /// # Safety
    /// The CPU must have AVX2, and the pairs must be the sink's.
    #[inline(always)]
    unsafe fn put(k: usize, [dx, dy, dz]: [__m256d; 3], inv_r: __m256d, repulsion: __m256d, sink: &mut impl PairSink) {
        // SAFETY: AVX2 is the caller's guarantee.
        unsafe {
            let scale = _mm256_mul_pd(_mm256_xor_pd(repulsion, _mm256_set1_pd(-0.0)), inv_r);
            let zero = _mm256_setzero_pd();
            let columns = [_mm256_mul_pd(dx, scale), _mm256_mul_pd(dy, scale), _mm256_mul_pd(dz, scale), zero];
            for (l, f) in transpose(columns).into_iter().enumerate() {
                sink.put_avx2(k + l, f);
            }
        }
    }

    /// [`put`] for a batch with pairs between contact and cutoff (the lanes of `mask`, at
    /// `gap` [m]), whose repulsion becomes minus the pair's adhesion. Out of line: few batches
    /// have such a pair, and the calls to the law would otherwise make every batch keep its
    /// vectors in memory across them, and crowd the loop's registers.
    ///
    /// # Safety
    /// As for [`put`].
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    unsafe fn put_with_adhesion(
        kin: &[Kinematics],
        model: &Model,
        list: &NeighbourList,
        k: usize,
        mask: i32,
        d: [__m256d; 3],
        inv_r: __m256d,
        gap: __m256d,
        repulsion: __m256d,
        sink: &mut impl PairSink,
    ) {
        let gap = store(gap);
        let mut repulsion = repulsion;
        for l in 0..LANES {
            if mask & (1 << l) != 0 {
                let pair = (&kin[list.first[k + l] as usize], &kin[list.second[k + l] as usize]);
                let lane = _mm256_set1_pd(-adhesion_out_of_contact(model, list, k + l, pair, gap[l]));
                // Lane by lane in registers: a vector loaded from four scalar stores would wait
                // for them to reach the cache (a quarter of this function's time, perf annotate).
                repulsion = match l {
                    0 => _mm256_blend_pd::<1>(repulsion, lane),
                    1 => _mm256_blend_pd::<2>(repulsion, lane),
                    2 => _mm256_blend_pd::<4>(repulsion, lane),
                    _ => _mm256_blend_pd::<8>(repulsion, lane),
                };
            }
        }
        // SAFETY: the caller's guarantee.
        unsafe { put(k, d, inv_r, repulsion, sink) };
    }
}

/// Whether [`add_pair_forces`] sums on this thread alone: both paths give the same bits, and
/// the parallel one pays off only with work to share.
pub fn on_one_thread(list: &NeighbourList) -> bool {
    rayon::current_num_threads() == 1 || list.len() < PARALLEL_MIN_PAIRS
}

/// Adds the forces of `pairs` to `state.force`, on this thread, in pair order: after the pairs
/// before `list.first_start[p]`, the forces of the particles before `p` are whole, since every
/// pair's first particle comes before its second in memory. Returns the pairs' largest
/// overlap over the smaller radius.
pub fn scatter_pair_forces(
    state: &mut State,
    model: &Model,
    list: &NeighbourList,
    domain: &Domain,
    pairs: Range<usize>,
) -> f64 {
    let mut sink = Scatter::new(&mut state.force, list);
    for_each_pair_force(&state.kinematics, model, list, domain, pairs, &mut sink)
}

/// Adds every pair force to `state.force` (which holds each particle's own forces, from
/// [`super::integrate::KickDrift`]), using `pair_slots` as scratch. Returns the largest
/// overlap over the smaller radius.
pub fn add_pair_forces(
    state: &mut State,
    model: &Model,
    list: &NeighbourList,
    domain: &Domain,
    pair_slots: &mut Vec<DVec4>,
) -> f64 {
    if on_one_thread(list) {
        return scatter_pair_forces(state, model, list, domain, 0..list.len());
    }
    let kin = &state.kinematics;
    pair_slots.resize(list.len(), DVec4::ZERO);
    let peak = pair_slots
        .par_chunks_mut(BLOCK)
        .enumerate()
        .map(|(c, block)| {
            let k0 = c * BLOCK;
            let pairs = k0..k0 + block.len();
            for_each_pair_force(kin, model, list, domain, pairs, &mut Slots { block, first_pair: k0 })
        })
        .reduce(|| 0.0, f64::max);
    let slots: &[DVec4] = pair_slots;
    state.force.par_iter_mut().enumerate().with_min_len(2048).for_each(|(i, f)| {
        let mut total = *f;
        for &e in &list.incident[list.start[i] as usize..list.start[i + 1] as usize] {
            let s = slots[(e >> 1) as usize];
            if e & 1 == 0 { total += s } else { total -= s }
        }
        *f = total;
    });
    peak
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Simulation;
    use crate::engine::testing::{across_periodic_sides, adhesive_bench_bed};

    /// The vector kernel against the scalar pair force, bit for bit (forces and the largest
    /// overlap), on the adhesive bench bed after some settling (pairs in contact, within the
    /// cutoff and beyond it), and again with the bed shifted by half a box across periodic
    /// sides (the minimum image).
    #[test]
    fn the_vector_kernel_gives_the_bits_of_the_scalar_pair_force() {
        let (scene, model, particles) = adhesive_bench_bed();
        let mut sim = Simulation::new(&scene, model, &particles).unwrap();
        sim.advance_by(200);
        let list = &sim.neighbours;
        let mut shifted = sim.state.kinematics.clone();
        let periodic = across_periodic_sides(&mut shifted, &sim.domain);
        let (mut touching, mut adhesive) = (0, 0);
        for (kin, domain) in [(&sim.state.kinematics, &sim.domain), (&shifted, &periodic)] {
            let mut vector = vec![DVec4::ZERO; list.len()];
            let slots = &mut Slots { block: &mut vector, first_pair: 0 };
            let peak = for_each_pair_force(kin, &sim.model, list, domain, 0..list.len(), slots);
            let mut scalar_peak = 0.0f64;
            for (k, v) in vector.iter().enumerate() {
                let (force, overlap) = pair_force(kin, &sim.model, list, domain, k);
                scalar_peak = scalar_peak.max(overlap);
                let scalar = force.extend(0.0);
                assert_eq!(v.to_array().map(f64::to_bits), scalar.to_array().map(f64::to_bits), "pair {k}");
                let (a, b) = (&kin[list.first[k] as usize], &kin[list.second[k] as usize]);
                let gap = domain.separation(a.position(), b.position()).length() - a.position[3] - b.position[3];
                touching += (gap < 0.0) as usize;
                adhesive += (gap >= 0.0 && gap < list.params.cutoff[k]) as usize;
            }
            assert_eq!(peak.to_bits(), scalar_peak.to_bits());
            assert!(peak > 0.0);
        }
        assert!(touching > 1000 && adhesive > 100, "{touching} pairs touching, {adhesive} within the cutoff");
    }
}
