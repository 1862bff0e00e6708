//! Random sequential insertion on a grid: largest particles first, each tried at random
//! positions until it keeps the minimum separation from every placed particle and the walls.

use super::{Population, Scene};
use rand::{Rng, SeedableRng};
use std::collections::HashMap;

/// Attempts per particle before the region is declared too full.
const ATTEMPTS: usize = 2000;

#[derive(Debug, thiserror::Error)]
#[error(
    "{scene}: insertion: could not place particle {placed_plus_one} of {total} (radius {radius_um:.3} um) after {ATTEMPTS} attempts: the insertion region cannot hold the particles at the minimum separation; enlarge box.size_um or the insertion region, or insert fewer particles"
)]
pub struct InsertionError {
    pub scene: String,
    pub placed_plus_one: usize,
    pub total: usize,
    pub radius_um: f64,
}

/// A particle before simulation: centre [m], radius [m], material index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seeded {
    pub position: [f64; 3],
    pub radius: f64,
    pub material: usize,
    /// Initial velocity [m/s].
    pub velocity: [f64; 3],
}

/// Draws the scene's particles. Deterministic for a given scene and seed.
pub fn insert(scene: &Scene) -> Result<Vec<Seeded>, InsertionError> {
    let sets = match &scene.population {
        Population::Placed(ps) => {
            return Ok(ps
                .iter()
                .map(|p| Seeded { position: p.position, radius: p.radius, material: p.material, velocity: p.velocity })
                .collect());
        }
        Population::Random(sets) => sets,
    };
    let mut rng = rand_pcg::Pcg64::seed_from_u64(scene.spec.seed);
    let mut todo: Vec<(f64, usize)> = Vec::new();
    for set in sets {
        for _ in 0..set.count {
            todo.push((set.radius.sample(&mut rng), set.material));
        }
    }
    // Largest first: big spheres are hard to fit once small ones are scattered about.
    todo.sort_by(|a, b| b.0.total_cmp(&a.0));
    let r_max = todo.first().map_or(0.0, |t| t.0);
    let sep = scene.min_separation;
    let periodic = scene.spec.domain.periodic_sides;
    let size = scene.box_size;
    // Periodic axes get a whole number of cells so that the cell index wraps exactly.
    let wanted = 2.0 * r_max + sep;
    let counts = [0, 1].map(|a| ((size[a] / wanted).floor() as i64).max(1));
    let cell = [0, 1, 2].map(|a| if periodic && a < 2 { size[a] / counts[a] as f64 } else { wanted });
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut placed: Vec<Seeded> = Vec::with_capacity(todo.len());
    let key = |p: [f64; 3]| [0, 1, 2].map(|a| (p[a] / cell[a]).floor() as i64);
    for (n, &(radius, material)) in todo.iter().enumerate() {
        let mut lo = scene.insertion_min;
        let mut hi = scene.insertion_max;
        for a in 0..3 {
            let wall = !(periodic && a < 2);
            if wall {
                lo[a] = lo[a].max(radius + sep);
                hi[a] = hi[a].min(size[a] - radius - sep);
            }
        }
        let fits = (0..3).all(|a| lo[a] <= hi[a]);
        let mut done = false;
        for _ in 0..if fits { ATTEMPTS } else { 0 } {
            let p = [0, 1, 2].map(|a| lo[a] + (hi[a] - lo[a]) * rng.random::<f64>());
            let k = key(p);
            let clear = neighbour_keys(k, periodic, counts).all(|nk| {
                grid.get(&nk).is_none_or(|ids| {
                    ids.iter().all(|&j| {
                        let q = &placed[j];
                        distance(p, q.position, periodic, size) >= radius + q.radius + sep
                    })
                })
            });
            if clear {
                grid.entry(k).or_default().push(placed.len());
                placed.push(Seeded { position: p, radius, material, velocity: [0.0; 3] });
                done = true;
                break;
            }
        }
        if !done {
            return Err(InsertionError {
                scene: scene.name.clone(),
                placed_plus_one: n + 1,
                total: todo.len(),
                radius_um: radius * 1e6,
            });
        }
    }
    Ok(placed)
}

fn neighbour_keys(k: [i64; 3], periodic: bool, n: [i64; 2]) -> impl Iterator<Item = [i64; 3]> {
    (-1..=1).flat_map(move |dx| {
        (-1..=1).flat_map(move |dy| {
            (-1..=1).map(move |dz| {
                let mut c = [k[0] + dx, k[1] + dy, k[2] + dz];
                if periodic {
                    for a in 0..2 {
                        c[a] = c[a].rem_euclid(n[a]);
                    }
                }
                c
            })
        })
    })
}

/// Centre distance, with the minimum image across periodic sides.
pub fn distance(p: [f64; 3], q: [f64; 3], periodic: bool, size: [f64; 3]) -> f64 {
    let mut s = 0.0;
    for a in 0..3 {
        let mut d = p[a] - q[a];
        if periodic && a < 2 {
            d -= size[a] * (d / size[a]).round();
        }
        s += d * d;
    }
    s.sqrt()
}
