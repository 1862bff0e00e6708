//! Contact structure: coordination numbers, rattlers, force distributions and agglomerates.

use crate::frame::{Frame, Particles};
use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Structure {
    /// Pairs in contact (gap < 0).
    pub contacts: usize,
    /// Pairs interacting without touching (0 <= gap < adhesion cutoff).
    pub near_contacts: usize,
    /// Mean contacts per particle, over all particles.
    pub mean_coordination: f64,
    /// Mean contacts per particle, over particles with at least one contact.
    pub mean_coordination_without_rattlers: f64,
    /// Particles without any particle contact (wall contacts are not counted).
    pub rattlers: usize,
    /// Number of particles with 0, 1, 2, ... contacts.
    pub coordination_histogram: Vec<usize>,
    pub normal_force_n: Summary,
    pub adhesion_force_n: Summary,
    /// Agglomerates: clusters of particles connected by contacts, single particles included.
    pub clusters: usize,
    pub largest_cluster: usize,
    /// Number of clusters of size 1, 2-3, 4-7, 8-15, ... (powers of two).
    pub cluster_size_histogram: Vec<usize>,
    /// The tangential state of the contacts, in scenes with tangential mechanics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<Mobilisation>,
}

/// How much of their sliding friction the contacts use.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mobilisation {
    /// Contacts whose tangential force is at its Coulomb limit, over all contacts [-].
    pub sliding_fraction: f64,
    /// Contacts by mobilised friction |F_t| / (mu_s F_c) in ten bins of 0.1 from 0 to 1 (1
    /// itself, a sliding contact, in the last).
    pub mobilised_histogram: Vec<usize>,
    /// Mean mobilised friction |F_t| / (mu_s F_c) [-].
    pub mean_mobilised: f64,
}

/// The mobilisation as one line of a report: sliding fraction, mean and histogram.
pub fn mobilisation_line(m: &Mobilisation, indent: &str) -> String {
    let bins: Vec<String> = m.mobilised_histogram.iter().map(|c| c.to_string()).collect();
    format!(
        "{indent}friction         {:.1} % of contacts sliding, mean |F_t| / (mu_s F_c) {:.3}, by tenths 0-1: {}",
        100.0 * m.sliding_fraction,
        m.mean_mobilised,
        bins.join(" ")
    )
}

impl Mobilisation {
    fn of(frame: &Frame) -> Option<Mobilisation> {
        let touching: Vec<_> =
            frame.contacts.iter().zip(&frame.friction).filter(|(c, _)| c.gap < 0.0).map(|(_, f)| f).collect();
        if frame.friction.is_empty() || touching.is_empty() {
            return None;
        }
        let mut mobilised_histogram = vec![0; 10];
        let mut sum = 0.0;
        for f in &touching {
            let t = f.tangential_force;
            let m =
                if f.limit > 0.0 { ((t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt() / f.limit).min(1.0) } else { 0.0 };
            mobilised_histogram[((m * 10.0) as usize).min(9)] += 1;
            sum += m;
        }
        Some(Mobilisation {
            sliding_fraction: touching.iter().filter(|f| f.sliding).count() as f64 / touching.len() as f64,
            mobilised_histogram,
            mean_mobilised: sum / touching.len() as f64,
        })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Summary {
    pub count: usize,
    pub mean: f64,
    pub median: f64,
    pub max: f64,
}

impl Summary {
    fn of(mut values: Vec<f64>) -> Summary {
        if values.is_empty() {
            return Summary::default();
        }
        values.sort_by(f64::total_cmp);
        Summary {
            count: values.len(),
            mean: values.iter().sum::<f64>() / values.len() as f64,
            median: values[values.len() / 2],
            max: *values.last().unwrap(),
        }
    }
}

pub fn analyse(frame: &Frame, particles: &Particles) -> Structure {
    let n = particles.len();
    let mut degree = vec![0usize; n];
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let touching: Vec<_> = frame.contacts.iter().filter(|c| c.gap < 0.0).collect();
    for c in &touching {
        let (a, b) = (c.a as usize, c.b as usize);
        degree[a] += 1;
        degree[b] += 1;
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut size = vec![0usize; n];
    for i in 0..n {
        let r = root(&mut parent, i);
        size[r] += 1;
    }
    let sizes: Vec<usize> = size.into_iter().filter(|&s| s > 0).collect();
    let mut cluster_size_histogram = Vec::new();
    for &s in &sizes {
        let bin = (usize::BITS - 1 - s.leading_zeros()) as usize;
        if cluster_size_histogram.len() <= bin {
            cluster_size_histogram.resize(bin + 1, 0);
        }
        cluster_size_histogram[bin] += 1;
    }
    let max_degree = degree.iter().copied().max().unwrap_or(0);
    let mut coordination_histogram = vec![0; max_degree + 1];
    degree.iter().for_each(|&d| coordination_histogram[d] += 1);
    let rattlers = coordination_histogram.first().copied().unwrap_or(0);
    let ends = 2 * touching.len();
    Structure {
        contacts: touching.len(),
        near_contacts: frame.contacts.len() - touching.len(),
        mean_coordination: if n > 0 { ends as f64 / n as f64 } else { 0.0 },
        mean_coordination_without_rattlers: if n > rattlers { ends as f64 / (n - rattlers) as f64 } else { 0.0 },
        rattlers,
        coordination_histogram,
        normal_force_n: Summary::of(touching.iter().map(|c| c.normal_force).collect()),
        adhesion_force_n: Summary::of(frame.contacts.iter().map(|c| c.adhesion).collect()),
        clusters: sizes.len(),
        largest_cluster: sizes.iter().copied().max().unwrap_or(0),
        cluster_size_histogram,
        friction: Mobilisation::of(frame),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Contact;

    #[test]
    fn chain_and_pair_make_two_clusters_and_a_rattler() {
        let c = |a, b, gap| Contact { a, b, gap, normal_force: 1.0, adhesion: 2.0 };
        let frame = Frame {
            position: vec![[0.0; 3]; 6],
            contacts: vec![c(0, 1, -1.0), c(1, 2, -1.0), c(3, 4, -1.0), c(4, 5, 1.0)],
            ..Default::default()
        };
        let p = Particles { radius: vec![1.0; 6], material: vec![0; 6], mass: vec![1.0; 6] };
        let s = analyse(&frame, &p);
        assert_eq!((s.contacts, s.near_contacts, s.rattlers), (3, 1, 1));
        assert_eq!((s.clusters, s.largest_cluster), (3, 3));
        assert_eq!(s.coordination_histogram, vec![1, 4, 1]);
        assert_eq!(s.cluster_size_histogram, vec![1, 2]);
        assert!((s.mean_coordination - 1.0).abs() < 1e-15);
    }
}
