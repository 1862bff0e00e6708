//! Per-contact state of the tangential mechanics: the sliding, rolling and twisting
//! displacements each contact has accumulated since it formed. It is state of the simulation
//! like the positions: it survives neighbour-list rebuilds and the re-sorting of particles
//! (kept across a rebuild under the particles' ids, not their memory indices), goes into every
//! frame, and comes back from a frame to resume bit for bit.

use super::neighbours::NeighbourList;
use super::state::State;
use crate::frame::{ContactFriction, Frame};
use glam::DVec3;

/// The displacements of one contact, seen from one of its two particles (the "first").
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct History {
    /// Tangential spring length [m]: the slip of the first particle's surface against the
    /// second's since first touch, carried in the tangent plane.
    pub tangential: DVec3,
    /// Rolling displacement [m] (Wang et al. 2015, Eq 31).
    pub rolling: DVec3,
    /// Twist angle about the normal [rad].
    pub twist: f64,
}

impl History {
    /// The same history seen from the other particle: the slip changes sign; the rolling
    /// displacement R_eff n x (omega_a - omega_b) and the twist (omega_a - omega_b) . n do not,
    /// since both of their factors change sign.
    pub fn seen_from_other(self) -> History {
        History { tangential: -self.tangential, ..self }
    }

    pub fn is_zero(&self) -> bool {
        *self == History::default()
    }
}

/// A pair's history, seen from the pair's first particle: what each step reads and writes
/// (a cache line; what a frame alone reads is apart, in [`PairOutputs`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairState {
    pub history: History,
    /// Whether the pair touched at the last evaluation: only such a pair has state to clear.
    pub touching: bool,
}

/// What a pair's resistances gave at the last evaluation that a frame may read (the last step
/// of an advance, or a run's first evaluation), seen from the pair's first particle: recorded,
/// never read back by the dynamics.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairOutputs {
    /// Tangential (sliding friction) force on the first particle [N].
    pub tangential_force: DVec3,
    /// Rolling resistance torque on the first particle [N m].
    pub rolling_torque: DVec3,
    /// Twisting torque on the first particle about the normal from it to the second [N m].
    pub twisting_torque: f64,
    /// The Coulomb limit mu_s F_c of the tangential force [N].
    pub limit: f64,
    /// Whether the tangential force is at its Coulomb limit.
    pub sliding: bool,
}

impl PairOutputs {
    /// The same outputs seen from the other particle: the force and the torques change sign.
    pub fn seen_from_other(self) -> PairOutputs {
        PairOutputs {
            tangential_force: -self.tangential_force,
            rolling_torque: -self.rolling_torque,
            twisting_torque: -self.twisting_torque,
            ..self
        }
    }

    /// The outputs a frame recorded for a contact, seen from its lower id (what
    /// [`ContactHistory::recorded`] wrote).
    pub fn recorded(f: &ContactFriction) -> PairOutputs {
        PairOutputs {
            tangential_force: DVec3::from_array(f.tangential_force),
            rolling_torque: DVec3::from_array(f.rolling_torque),
            twisting_torque: f.twisting_torque,
            limit: f.limit,
            sliding: f.sliding,
        }
    }
}

/// Pair `k`'s key, the ids of its particles lower first, and whether its first particle is the
/// lower: how a pair is found across rebuilds and in frames.
fn key(state: &State, list: &NeighbourList, k: usize) -> ((u32, u32), bool) {
    let (ia, ib) = (state.id[list.first[k] as usize], state.id[list.second[k] as usize]);
    ((ia.min(ib), ia.max(ib)), ia < ib)
}

/// The histories of the touching pairs, keyed by the ids of their particles, lower id first,
/// each seen from its lower id: how histories cross a rebuild, and how a frame holds them.
pub type Keyed = Vec<((u32, u32), History)>;

/// One [`PairState`] and one [`PairOutputs`] per pair of the neighbour list, in its order.
#[derive(Debug, Clone, Default)]
pub struct ContactHistory {
    pub pairs: Vec<PairState>,
    pub outputs: Vec<PairOutputs>,
    /// Histories waiting for the next list ([`ContactHistory::restore`]).
    saved: Keyed,
}

impl ContactHistory {
    /// What a frame records of pair `k`: its history and outputs seen from its lower id.
    pub fn recorded(&self, state: &State, list: &NeighbourList, k: usize) -> ContactFriction {
        let (p, o) = (self.pairs[k], self.outputs[k]);
        let (history, o) =
            if key(state, list, k).1 { (p.history, o) } else { (p.history.seen_from_other(), o.seen_from_other()) };
        ContactFriction {
            history,
            tangential_force: o.tangential_force.to_array(),
            rolling_torque: o.rolling_torque.to_array(),
            twisting_torque: o.twisting_torque,
            limit: o.limit,
            sliding: o.sliding,
        }
    }

    /// Every pair's history with a non-zero displacement, keyed by ids (sorted).
    pub fn keyed(&self, state: &State, list: &NeighbourList) -> Keyed {
        let mut out: Keyed = Vec::new();
        for (k, p) in self.pairs.iter().enumerate().filter(|(_, p)| !p.history.is_zero()) {
            let (key, lower_first) = key(state, list, k);
            out.push((key, if lower_first { p.history } else { p.history.seen_from_other() }));
        }
        out.sort_unstable_by_key(|e| e.0);
        out
    }

    /// Keeps the histories of the current list under their ids, before the list is rebuilt;
    /// before the first build, histories handed over by [`ContactHistory::set_saved`] stay.
    pub fn save(&mut self, state: &State, list: &NeighbourList) {
        if list.builds > 0 {
            debug_assert_eq!(self.pairs.len(), list.len());
            self.saved = self.keyed(state, list);
        }
    }

    /// Histories to hand to the next list, keyed by ids (from a recorded frame).
    pub fn set_saved(&mut self, mut keyed: Keyed) {
        keyed.sort_unstable_by_key(|e| e.0);
        self.saved = keyed;
    }

    /// Gives each pair of the (rebuilt) list the history saved under its particles' ids, and
    /// the pairs not saved none.
    pub fn restore(&mut self, state: &State, list: &NeighbourList) {
        self.pairs.clear();
        self.pairs.resize(list.len(), PairState::default());
        self.outputs.clear();
        self.outputs.resize(list.len(), PairOutputs::default());
        if self.saved.is_empty() {
            return;
        }
        for k in 0..list.len() {
            let (key, lower_first) = key(state, list, k);
            if let Ok(j) = self.saved.binary_search_by_key(&key, |e| e.0) {
                let h = self.saved[j].1;
                self.pairs[k].history = if lower_first { h } else { h.seen_from_other() };
                self.pairs[k].touching = true;
            }
        }
        self.saved.clear();
    }

    /// The outputs a frame recorded, for the pairs of the list that it holds: a run resumed
    /// from the frame opens with the frame it resumed from, resistances' forces included.
    pub fn set_outputs(&mut self, state: &State, list: &NeighbourList, frame: &Frame) {
        debug_assert_eq!(self.outputs.len(), list.len());
        for (k, out) in self.outputs.iter_mut().enumerate() {
            let (key, lower_first) = key(state, list, k);
            // The frame's contacts are sorted by their ids, and seen from the lower one.
            if let Ok(j) = frame.contacts.binary_search_by_key(&key, |c| (c.a, c.b))
                && let Some(f) = frame.friction.get(j)
            {
                let o = PairOutputs::recorded(f);
                *out = if lower_first { o } else { o.seen_from_other() };
            }
        }
    }

    pub fn bytes(&self) -> usize {
        self.pairs.capacity() * std::mem::size_of::<PairState>()
            + self.outputs.capacity() * std::mem::size_of::<PairOutputs>()
            + self.saved.capacity() * std::mem::size_of::<((u32, u32), History)>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seen_from_the_other_particle_only_the_slip_changes_sign() {
        let h = History { tangential: DVec3::new(1.0, 2.0, 3.0), rolling: DVec3::new(-1.0, 0.5, 0.0), twist: 0.25 };
        let o = h.seen_from_other();
        assert_eq!(o.tangential, -h.tangential);
        assert_eq!((o.rolling, o.twist), (h.rolling, h.twist));
        assert_eq!(o.seen_from_other(), h);
    }
}
