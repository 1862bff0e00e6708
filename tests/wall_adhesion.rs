//! Walls that attract (`walls.material`): the sphere-plane law, where the pulled particles come
//! to rest, determinism, and the refusal of an unknown material.

mod common;

use cemdem::engine::domain::Domain;
use cemdem::physics::GapLaw;
use common::{csv, run_steps, simulation, write_scene};
use glam::DVec3;

const R: f64 = 2e-6;
const GAP: f64 = 20e-9;

/// Two particles of radius R, gravity off: one 20 nm above the floor, one 20 nm from the side
/// wall at x = 0 at mid-height, far from each other and from the other walls.
fn two_near_walls(tag: &str, walls: &str, periodic: bool) -> common::TempPath {
    let rows = [([20e-6, 20e-6, R + GAP], R, 1), ([R + GAP, 20e-6, 20e-6], R, 1)];
    write_scene(
        tag,
        &format!(
            "[box]\nsize_um = [40.0, 40.0, 40.0]\nperiodic_sides = {periodic}\n[start]\ncsv = \"start.csv\"\n\
             [forces]\ngravity = false\n{walls}\n[time]\nduration_s = 1.0\n"
        ),
        Some(&csv(&rows)),
    )
}

/// A particle near an attracting wall is pulled in and rests where the wall contact's spring
/// holds the adhesion in contact: overlap F_adh(0) - F_adh(d_c) over k_wall, and k_wall from
/// Eq 26 on the sphere-plane law, so the overlap is a quarter radius less the cutoff's shift
/// (Eq 25). Both the floor and a side wall pull; walls that do not attract leave the particles
/// where they are, and periodic sides do not pull.
#[test]
fn a_particle_near_an_attracting_wall_comes_to_rest_at_the_eq_26_overlap() {
    let (_, mut sim) = simulation(&two_near_walls("walls-attract", "[walls]\nmaterial = \"quartz\"", false));
    run_steps(&mut sim, 30_000);
    let law = sim.model.wall_adhesion(0, R).expect("quartz walls attract clinker");
    let k_wall = sim.model.wall_contact(0, R).unwrap().stiffness;
    let expected = law.in_contact() / k_wall;
    let full = sim.model.pair(0, 2).plane_forces(R, sim.model.terms).adhesion(0.0);
    approx::assert_relative_eq!(expected, 0.25 * R * (1.0 - law.shift() / full), max_relative = 1e-12);
    let f = sim.frame();
    let (floor, side) = if f.position[0][2] < f.position[1][2] { (0, 1) } else { (1, 0) };
    approx::assert_relative_eq!(R - f.position[floor][2], expected, max_relative = 1e-6);
    approx::assert_relative_eq!(R - f.position[side][0], expected, max_relative = 1e-6);
    assert!(f.max_speed() < 1e-12, "still moving at {:e} m/s", f.max_speed());

    for (tag, walls, periodic) in
        [("walls-inert", "", false), ("walls-periodic", "[walls]\nmaterial = \"quartz\"", true)]
    {
        let (_, mut sim) = simulation(&two_near_walls(tag, walls, periodic));
        run_steps(&mut sim, 30_000);
        let f = sim.frame();
        let side = f.position.iter().position(|p| p[0] < 10e-6).expect("the particle by the side");
        assert_eq!(f.position[side][0], R + GAP, "{tag}: the side wall pulled");
        let floor = 1 - side;
        if periodic {
            approx::assert_relative_eq!(R - f.position[floor][2], expected, max_relative = 1e-6);
        } else {
            assert_eq!(f.position[floor][2], R + GAP, "{tag}: the floor pulled");
        }
    }
}

/// The walls' pull on a particle is minus the gradient of the sum of its sphere-plane
/// energies with the five walls, at positions in the corner of the box where three walls are
/// within the cutoff, in contact and out.
#[test]
fn the_walls_pull_is_minus_the_gradient_of_their_energy() {
    let (_, sim) = simulation(&two_near_walls("walls-gradient", "[walls]\nmaterial = \"clinker\"", false));
    let law = sim.model.wall_adhesion(0, R).unwrap();
    let domain = Domain { size: DVec3::splat(40e-6), periodic_sides: false };
    let energy = |p: DVec3| {
        let gaps = [p.z - R, p.x - R, 40e-6 - p.x - R, p.y - R, 40e-6 - p.y - R];
        gaps.iter().map(|&d| law.energy(d)).sum::<f64>()
    };
    for (dx, dy, dz) in [(30e-9, 60e-9, 5e-9), (2e-9, 100e-9, 0.7e-9), (-50e-9, 10e-9, 40e-9)] {
        let p = DVec3::new(R + dx, 40e-6 - R - dy, R + dz);
        let pull = domain.wall_pull(p, R, &law);
        for axis in 0..3 {
            let h = 1e-13;
            let mut e = DVec3::ZERO;
            e[axis] = h;
            let numeric = -(energy(p + e) - energy(p - e)) / (2.0 * h);
            let scale = pull.abs().max_element();
            assert!(
                (numeric - pull[axis]).abs() <= 1e-5 * scale,
                "at {p:?} along {axis}: -dU/dx {numeric:e} N against {:e} N",
                pull[axis]
            );
        }
    }
}

/// An adhesive bed in a box whose walls attract, on one, two and three threads: the same bits.
#[test]
fn walls_that_attract_give_the_same_bits_on_any_thread_count() {
    let body = "seed = 5\n[box]\nsize_um = [25.0, 25.0, 40.0]\n[[particles]]\nmaterial = \"clinker\"\ncount = 50\n\
                radius = { distribution = \"uniform\", min_um = 1.5, max_um = 3.0 }\n[walls]\nmaterial = \"limestone\"\n\
                [time]\nduration_s = 1.0\n";
    let path = write_scene("walls-threads", body, None);
    let frames: Vec<_> = [1, 2, 3]
        .into_iter()
        .map(|threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let (_, mut sim) = simulation(&path);
                run_steps(&mut sim, 3000);
                sim.frame()
            })
        })
        .collect();
    let bits = |f: &cemdem::frame::Frame| f.position.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert!(frames[0].position.iter().any(|p| p[0] < 3.5e-6 || p[2] < 3.5e-6), "no particle near a wall");
    assert_eq!(bits(&frames[0]), bits(&frames[1]));
    assert_eq!(bits(&frames[0]), bits(&frames[2]));
}

#[test]
fn an_unknown_wall_material_is_refused_naming_the_key_and_the_choices() {
    let path = two_near_walls("walls-unknown", "[walls]\nmaterial = \"glass\"", false);
    let err = cemdem::scene::Scene::load(&path).unwrap_err().to_string();
    assert!(err.contains("scene.toml"), "{err}");
    assert!(
        err.contains("walls.material: unknown material 'glass'") && err.contains("clinker, limestone, quartz"),
        "{err}"
    );
}
