//! Tangential contact mechanics integrated by the engine, against analytic solutions: the
//! sliding-to-rolling transition, rolling resistance, a rigid rotation, energy conservation of
//! an elastic frictional impact, and the reset of a history when its contact opens.

mod common;

use approx::assert_relative_eq;
use cemdem::analysis::wall_support::wall_support;
use cemdem::engine::Simulation;
use common::{csv, simulation, write_scene};
use glam::DVec3;

const G: f64 = 9.81;

/// One sphere of radius `r` resting on the floor (at its equilibrium overlap under gravity,
/// stiffness 0.08 N/m), the sides periodic, no drag, no adhesion.
fn sphere_on_floor(tag: &str, r: f64, contact: &str) -> common::TempPath {
    let mass = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * 2600.0;
    let z = r - mass * G / 0.08;
    write_scene(
        tag,
        &format!(
            "[box]\nsize_um = [200.0, 200.0, 100.0]\nperiodic_sides = true\n[start]\ncsv = \"start.csv\"\n\
             [forces]\ndrag = false\nvan_der_waals = false\ndouble_layer = false\n\
             [contact]\nstiffness_n_per_m = 0.08\nrestitution = 0.5\n{contact}\n[time]\nduration_s = 1.0\nsafety_factor = 50.0\n"
        ),
        Some(&csv(&[([100e-6, 100e-6, z], r, 3)])),
    )
}

fn spin(sim: &mut Simulation, i: usize) -> &mut DVec3 {
    &mut sim.state.rotation.as_mut().expect("spins").omega[i]
}

/// A sphere launched sliding without spin decelerates at mu g while friction turns it, and
/// rolls without slipping from t = 2 v0 / (7 mu g) on at 5/7 v0.
#[test]
fn a_sphere_launched_sliding_ends_rolling_at_five_sevenths_of_its_speed() {
    let (r, mu, v0) = (5e-6, 0.5, 1e-2);
    let (_, mut sim) = simulation(&sphere_on_floor("slide-to-roll", r, &format!("sliding_friction = {mu}")));
    sim.state.velocity[0].x = v0;
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    let half = (0.5 * t_roll / sim.model.dt).round() as u64;
    sim.advance_by(half);
    assert_relative_eq!(sim.state.velocity[0].x, v0 - mu * G * sim.time, max_relative = 2e-3);
    sim.advance_by(3 * half);
    let (v, w) = (sim.state.velocity[0].x, sim.state.rotation.as_ref().unwrap().omega[0].y);
    assert_relative_eq!(v, 5.0 / 7.0 * v0, max_relative = 2e-3);
    // Rolling: the contact point is at rest, v = omega R (omega about +y for motion along +x).
    assert_relative_eq!(w * r, v, max_relative = 2e-3);
    // Then the spin holds I omega^2 / 2 = (2/5 m R^2)(v/R)^2 / 2, 2/5 of the translational energy:
    // what a recorded frame and the run's summary report.
    let (frame, particles) = (sim.frame(), sim.particles());
    let spins = frame.rotational_kinetic_energy(&particles).expect("a frictional scene records spins");
    assert_relative_eq!(spins, 0.4 * frame.kinetic_energy(&particles), max_relative = 5e-3);
}

/// A sphere rolling on the floor with rolling resistance at its limit mu_r F_c R decelerates
/// at 5/7 mu_r g (the resisting torque against the inertia of rolling, 7/5 m R^2).
#[test]
fn rolling_resistance_decelerates_a_rolling_sphere_at_five_sevenths_mu_r_g() {
    let (r, mu_r, v0) = (5e-6, 0.1, 1e-2);
    let contact = format!("sliding_friction = 1.0\nrolling_friction = {mu_r}");
    let (_, mut sim) = simulation(&sphere_on_floor("rolling", r, &contact));
    sim.state.velocity[0].x = v0;
    *spin(&mut sim, 0) = DVec3::new(0.0, v0 / r, 0.0);
    // Past the spring's loading (a few collision times), the torque sits at its limit.
    sim.advance_by(2000);
    let (t1, v1) = (sim.time, sim.state.velocity[0].x);
    sim.advance_by(4000);
    let (t2, v2) = (sim.time, sim.state.velocity[0].x);
    let deceleration = (v1 - v2) / (t2 - t1);
    assert!(v2 > 0.0, "still rolling");
    assert_relative_eq!(deceleration, 5.0 / 7.0 * mu_r * G, max_relative = 5e-3);
}

/// A sphere pinched between the side walls x = 0 and x = L, each pressing on it with
/// N = k delta, and gravity along them. Below the Coulomb force of the two walls (m g <
/// 2 mu N) friction holds it: it comes to rest with the weight on the tangential springs,
/// sagging m g / (2 k_t). Above it, it slides down at a = g - 2 mu N / m without turning (the
/// walls' torques cancel).
#[test]
fn a_pinched_sphere_sticks_below_the_coulomb_force_and_slides_at_it_above() {
    let (r, k, delta): (f64, f64, f64) = (2e-6, 1e-4, 0.04e-6);
    let mass = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * 2600.0;
    let critical = mass * G / (2.0 * k * delta);
    let width = 2.0 * (r - delta);
    for (factor, sticks) in [(2.0, true), (0.5, false)] {
        let mu = factor * critical;
        let z0 = 900e-6;
        let path = write_scene(
            if sticks { "pinched-sticks" } else { "pinched-slides" },
            &format!(
                "[box]\nsize_um = [{}, 40.0, 1000.0]\n[start]\ncsv = \"start.csv\"\n\
                 [forces]\ndrag = false\nvan_der_waals = false\ndouble_layer = false\n\
                 [contact]\nstiffness_n_per_m = {k}\nrestitution = 0.5\nsliding_friction = {mu}\n\
                 [time]\nduration_s = 1.0\n",
                width * 1e6
            ),
            Some(&csv(&[([0.5 * width, 20e-6, z0], r, 3)])),
        );
        let (_, mut sim) = simulation(&path);
        let half = (5e-3 / sim.model.dt).round() as u64;
        sim.advance_by(half);
        let (t1, v1) = (sim.time, sim.state.velocity[0].z);
        sim.advance_by(half);
        let (t2, v2, z2) = (sim.time, sim.state.velocity[0].z, sim.state.position(0).z);
        let w = sim.state.rotation.as_ref().unwrap().omega[0];
        if sticks {
            assert!(v2.abs() < 1e-9, "held by friction, yet moving at {v2:e} m/s");
            let sag = mass * G / (2.0 * 2.0 / 7.0 * k);
            assert_relative_eq!(z0 - z2, sag, max_relative = 1e-3);
            // What `cemdem replay` reports: the two walls' springs hold the whole weight.
            let support = wall_support(&sim.frame(), &sim.particles(), &sim.model).expect("friction at the walls");
            assert_eq!(support.side_contacts, 2);
            assert_relative_eq!(support.weight_n, mass * G, max_relative = 1e-12);
            assert_relative_eq!(support.share(), 1.0, max_relative = 1e-6);
        } else {
            assert_relative_eq!((v1 - v2) / (t2 - t1), G - 2.0 * mu * k * delta / mass, max_relative = 1e-3);
            assert!(w.length() * r < 1e-6 * v2.abs(), "the walls' torques cancel: spin {w}");
        }
    }
}

/// Two spheres in contact turning together as one rigid body: no slip, no rolling, no twist,
/// so no tangential force or torque.
#[test]
fn two_spheres_spinning_together_as_a_rigid_body_feel_no_tangential_force() {
    let (r1, r2, overlap) = (2e-6, 3e-6, 2e-9);
    let x1 = [60e-6, 50e-6, 50e-6];
    let x2 = [x1[0] + r1 + r2 - overlap, x1[1], x1[2]];
    let path = write_scene(
        "rigid",
        "[box]\nsize_um = [200.0, 100.0, 100.0]\n[start]\ncsv = \"start.csv\"\n[forces]\ngravity = false\ndrag = false\n\
         van_der_waals = false\ndouble_layer = false\n[contact]\nstiffness_n_per_m = 0.08\nrestitution = 0.5\n\
         sliding_friction = 0.5\nrolling_friction = 0.1\ntwisting_friction = 0.1\n[time]\nduration_s = 1.0\nsafety_factor = 50.0\n",
        Some(&csv(&[(x1, r1, 1), (x2, r2, 1)])),
    );
    let (_, mut sim) = simulation(&path);
    let omega = DVec3::new(3.0, -2.0, 5.0);
    let centre = (DVec3::from_array(x1) + DVec3::from_array(x2)) / 2.0;
    for i in 0..2 {
        let x = sim.state.position(i);
        sim.state.velocity[i] = omega.cross(x - centre);
        *spin(&mut sim, i) = omega;
    }
    sim.advance_by(10);
    let (contacts, friction) = sim.contacts_with_friction();
    assert_eq!(contacts.len(), 1);
    assert!(contacts[0].gap < 0.0, "still in contact");
    let normal = contacts[0].normal_force.abs();
    let f = &friction[0];
    let t = DVec3::from_array(f.tangential_force).length();
    let roll = DVec3::from_array(f.rolling_torque).length();
    // Relative to what a slip of the step's rotation would give: k_t |omega| R dt per step.
    assert!(
        t < 1e-6 * normal && roll < 1e-6 * normal * r1 && f.twisting_torque.abs() < 1e-6 * normal * r1,
        "{f:?} at F_n {normal:e}"
    );
}

/// An oblique impact of two spheres with elastic normal and tangential springs (no damping,
/// friction far above what the impact mobilises): while they touch, the energy (translational
/// and rotational kinetic energy plus both springs' energies) stays at its value before the
/// impact, to the integrator's second order. The history is reset when the contact opens.
#[test]
fn an_elastic_frictional_impact_conserves_energy_and_the_history_resets_when_it_opens() {
    let (r, v, k) = (2e-6, 1e-2, 0.08);
    let mut errors = Vec::new();
    for c in [50.0, 100.0] {
        let x1 = [60e-6, 50e-6, 50e-6];
        let x2 = [x1[0] + 1.6 * r + 5e-9, x1[1] + 1.2 * r, x1[2]];
        let path = write_scene(
            "elastic-oblique",
            &format!(
                "[box]\nsize_um = [200.0, 100.0, 100.0]\n[start]\ncsv = \"start.csv\"\n[forces]\ngravity = false\ndrag = false\n\
                 van_der_waals = false\ndouble_layer = false\n[contact]\nstiffness_n_per_m = {k}\ndamping_kg_per_s = 0.0\n\
                 sliding_friction = 1.0e6\ntangential_damping_ratio = 0.0\n[time]\nduration_s = 1.0\nsafety_factor = {c}\n"
            ),
            Some(&csv(&[(x1, r, 1), (x2, r, 1)])),
        );
        let (_, mut sim) = simulation(&path);
        let i1 = sim.state.id.iter().position(|&i| i == 1).unwrap();
        sim.state.velocity[i1] = DVec3::new(-v, 0.0, 0.0);
        let kinetic = |s: &Simulation| s.state.kinetic_energy() + s.state.rotation.as_ref().unwrap().kinetic_energy();
        let before = kinetic(&sim);
        let (mut touched, mut worst, mut loaded) = (false, 0.0f64, 0.0f64);
        for _ in 0..200_000 {
            sim.advance();
            let (contacts, friction) = sim.contacts_with_friction();
            let touching = contacts.iter().any(|c| c.gap < 0.0);
            if touching {
                touched = true;
                let xi = friction[0].history.tangential;
                let springs = 0.5 * k * contacts[0].gap.powi(2) + 0.5 * (2.0 / 7.0) * k * xi.length_squared();
                worst = worst.max((kinetic(&sim) + springs - before).abs() / before);
                loaded = loaded.max(0.5 * (2.0 / 7.0) * k * xi.length_squared() / before);
            } else if touched {
                // Open: the pair may stay listed, its history is gone.
                assert!(friction.iter().all(|f| f.history.is_zero()), "{friction:?}");
                break;
            }
        }
        assert!(touched && loaded > 1e-3, "the impact loaded the tangential spring ({loaded:e} of the energy)");
        let w = sim.state.rotation.as_ref().unwrap().omega[0].length();
        assert!(w > 1e-3 * v / r, "the impact made the spheres spin ({w} rad/s)");
        errors.push(worst);
    }
    eprintln!("largest relative energy error in contact at c = 50, 100: {errors:?}");
    assert!(errors[1] < 1e-3, "{errors:?}");
    assert!(errors[1] < errors[0] / 3.0, "second order: halving dt quarters the error, {errors:?}");
}

/// The adhesive bench bed (7,200 particles, enough pairs for the parallel path) with sliding,
/// rolling and twisting resistance on: the same bits on 1, 2 and 3 threads, over list rebuilds.
#[test]
fn frictional_adhesive_trajectories_are_bit_identical_for_one_two_and_three_threads() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/bench-lammps-bed-adhesive.toml"));
    let sets = ["contact.sliding_friction=0.5", "contact.rolling_friction=0.1", "contact.twisting_friction=0.05"]
        .map(String::from);
    let scene = cemdem::scene::Scene::load_with(path, &sets).unwrap();
    let model = cemdem::model::Model::new(&scene).unwrap();
    let particles = cemdem::scene::insertion::insert(&scene).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(&scene, model.clone(), &particles).unwrap();
            sim.advance_by(300);
            assert!(sim.neighbours.builds > 1 && sim.neighbours.len() > 16_384, "rebuilds and the parallel path");
            sim.frame()
        })
    };
    let one = run(1);
    assert!(one.friction.iter().filter(|f| !f.history.is_zero()).count() > 1000, "live histories");
    assert!(one.contacts.iter().any(|c| c.adhesion > 0.0));
    for threads in [2, 3] {
        assert!(one == run(threads), "{threads} threads differ from 1");
    }
}

/// Runs `cemdem` with `args`, asserting that it succeeds.
fn cemdem(args: &[&str]) {
    common::ok(&common::cemdem(args));
}

fn last_frame(path: &std::path::Path) -> cemdem::frame::Frame {
    let (_, frame, _) = cemdem::record::reader::frame_at(path, None).unwrap_or_else(|e| panic!("{e}"));
    frame.expect("a frame")
}

/// A frictional adhesive run (the dense adhesive pile, gravity raised so that the floor and
/// the walls take contacts early) resumed from a recorded frame, its contacts' and walls'
/// histories live, ends in the bits of the uninterrupted run.
#[test]
fn a_frictional_run_resumes_bit_for_bit_with_live_histories() {
    let pile = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/hard/dense-adhesive-pile.toml");
    let sets = [
        "contact.sliding_friction=0.5",
        "contact.rolling_friction=0.1",
        "contact.twisting_friction=0.05",
        "forces.gravity_m_per_s2=1.0e4",
    ];
    let scene = cemdem::scene::Scene::load_with(std::path::Path::new(pile), &sets.map(String::from)).unwrap();
    let model = cemdem::model::Model::new(&scene).unwrap();
    let frame_every = cemdem::runner::Cadence::of(&scene, model.dt).frame_every;
    let n = (2000 / frame_every + 1) * frame_every;
    let dir = common::temp_dir("friction-resume");
    let (full, half, rest) = (dir.join("full.mcap"), dir.join("half.mcap"), dir.join("rest.mcap"));
    let with_sets = |mut args: Vec<String>| {
        for s in sets {
            args.extend(["--set".to_string(), s.to_string()]);
        }
        args
    };
    let run = |args: Vec<String>| cemdem(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let base = |out: &std::path::Path, steps: u64| {
        with_sets(vec![
            "run".into(),
            pile.into(),
            "--out".into(),
            out.display().to_string(),
            "--steps".into(),
            steps.to_string(),
            "--quiet".into(),
        ])
    };
    run(base(&full, 2 * n));
    run([base(&half, n), vec!["--threads".into(), "1".into()]].concat());
    run([
        "run",
        "--resume",
        half.to_str().unwrap(),
        "--out",
        rest.to_str().unwrap(),
        "--steps",
        &n.to_string(),
        "--quiet",
    ]
    .map(String::from)
    .to_vec());
    let middle = last_frame(&half);
    assert!(
        middle.friction.iter().filter(|f| !f.history.is_zero()).count() > 20,
        "live pair histories at the resume point"
    );
    assert!(middle.wall_histories.len() > 5, "live wall histories at the resume point");
    assert!(middle.angular_velocity.iter().any(|w| w.iter().any(|&x| x != 0.0)));
    let (a, b) = (last_frame(&full), last_frame(&rest));
    assert_eq!(a.step, 2 * n);
    assert!(a == b, "the resumed run differs from the uninterrupted one");
    // The resumed recording opens with the frame it resumed from, its resistances' forces too.
    let (_, opening, _) = cemdem::record::reader::frame_at(&rest, Some(0)).unwrap();
    let opening = opening.expect("a first frame");
    assert!(opening.friction.iter().any(|f| f.tangential_force != [0.0; 3]));
    assert!(opening == middle, "the resumed run's first frame differs from the one it resumed from");
    // `cemdem replay` rebuilds the scene's model from the recording for the walls' support.
    let replayed: serde_json::Value =
        serde_json::from_str(&common::ok(&common::cemdem(&["replay", full.to_str().unwrap(), "--json"]))).unwrap();
    let (recording, _, _) = cemdem::record::reader::frame_at(&full, None).unwrap();
    let support = wall_support(&a, &recording.particles, &model).expect("friction at the walls");
    assert!(support.side_contacts > 0 && support.side_walls_n != 0.0);
    assert_eq!(replayed["wall_support"], serde_json::to_value(support).unwrap());
}

/// The rebound of an elastic oblique impact with a linear tangential spring of k_t = 2/7 k_n,
/// no damping and Coulomb friction mu, as in Chung and Ooi's benchmark tests 6 and 7 (Granular
/// Matter 13, 2011): the tangential mode then has the normal one's period, the tangential and
/// normal forces keep the ratio 2/7 tan(theta), and the impact either sticks throughout
/// (tan theta <= 7/2 mu: the slip of the contact point reverses, v_t' = 3/7 v_t and
/// omega' R = 10/7 v_t) or slides throughout (v_t' = v_t - 2 mu v_n, omega' R = 5 mu v_n),
/// theta the incidence angle from the normal. Returns (v_t' / v_t, omega' R / v_t) against
/// the incidence angle, measured and analytic.
fn oblique_rebounds(pair: bool, mu: f64) -> Vec<(f64, [f64; 2], [f64; 2])> {
    // Slow enough that the overlap, and with it the shortening of the lever arms, stays
    // below 1e-3 R.
    let (r, v) = (3e-6, 1e-3);
    let mut rows = Vec::new();
    for degrees in [5.0f64, 15.0, 30.0, 40.0, 50.0, 60.0, 75.0] {
        let theta = degrees.to_radians();
        let (vn, vt) = (v * theta.cos(), v * theta.sin());
        let base = format!(
            "[box]\nsize_um = [200.0, 200.0, 100.0]\nperiodic_sides = true\n[start]\ncsv = \"start.csv\"\n[forces]\ngravity = false\n\
             drag = false\nvan_der_waals = false\ndouble_layer = false\n[contact]\nstiffness_n_per_m = 0.08\n\
             damping_kg_per_s = 0.0\nsliding_friction = {mu}\ntangential_damping_ratio = 0.0\n[time]\nduration_s = 1.0\n\
             safety_factor = 400.0\n"
        );
        let rows_csv = if pair {
            csv(&[([100e-6, 100e-6, 50e-6], r, 3), ([100e-6 + 2.0 * r + 2e-9, 100e-6, 50e-6], r, 3)])
        } else {
            csv(&[([100e-6, 100e-6, r + 2e-9], r, 3)])
        };
        let (_, mut sim) = simulation(&write_scene("chung-ooi", &base, Some(&rows_csv)));
        let a = sim.state.id.iter().position(|&i| i == 0).unwrap();
        if pair {
            let b = 1 - a;
            sim.state.velocity[a] = DVec3::new(vn, vt, 0.0);
            sim.state.velocity[b] = DVec3::new(-vn, -vt, 0.0);
        } else {
            sim.state.velocity[a] = DVec3::new(vt, 0.0, -vn);
        }
        let mut touched = false;
        for _ in 0..100_000 {
            sim.advance();
            let touching = if pair { sim.contacts().iter().any(|c| c.gap < 0.0) } else { sim.state.position(a).z < r };
            touched |= touching;
            if touched && !touching {
                break;
            }
        }
        assert!(touched, "{degrees} degrees: the impact happened");
        let w = sim.state.rotation.as_ref().unwrap().omega[a];
        // Tangential velocity and the spin that the friction turns it into (for the wall, about
        // +y for motion along +x; for the pair, about -z for motion along +y).
        let (vt_after, spin) =
            if pair { (sim.state.velocity[a].y, -w.z * r) } else { (sim.state.velocity[a].x, w.y * r) };
        let sticks = theta.tan() <= 3.5 * mu;
        let exact =
            if sticks { [3.0 / 7.0, 10.0 / 7.0] } else { [1.0 - 2.0 * mu / theta.tan(), 5.0 * mu / theta.tan()] };
        rows.push((degrees, [vt_after / vt, spin / vt], exact));
    }
    rows
}

#[test]
fn chung_and_ooi_oblique_impacts_of_a_sphere_on_a_wall_and_on_a_sphere_match_the_analytic_rebounds() {
    for (pair, what) in [(false, "sphere on wall"), (true, "sphere on sphere")] {
        eprintln!("{what}, mu = 0.3: angle, v_t'/v_t and omega' R / v_t measured | analytic");
        for (degrees, measured, exact) in oblique_rebounds(pair, 0.3) {
            eprintln!(
                "  {degrees:>4.0}  {:>8.4} {:>8.4} | {:>8.4} {:>8.4}",
                measured[0], measured[1], exact[0], exact[1]
            );
            for k in 0..2 {
                assert!(
                    (measured[k] - exact[k]).abs() < 0.01,
                    "{what} at {degrees} degrees: {measured:?} against {exact:?}"
                );
            }
        }
    }
}

/// Negative, non-finite and unusable friction values are refused with the key named, never a
/// panic; a scene whose coefficients are all zero has no tangential mechanics at all.
#[test]
fn bad_friction_values_are_refused_with_the_key_named() {
    let scene = |contact: &str, walls: &str| {
        write_scene(
            "bad-friction",
            &format!(
                "[box]\nsize_um = [30.0, 30.0, 30.0]\n[[particles]]\nmaterial = \"clinker\"\ncount = 5\n\
                 radius = {{ distribution = \"uniform\", min_um = 1.0, max_um = 2.0 }}\n[contact]\n{contact}\n[walls]\n{walls}\n\
                 [time]\nduration_s = 1.0\n"
            ),
            None,
        )
    };
    let cases = [
        ("sliding_friction = -0.1", "", "contact.sliding_friction"),
        ("rolling_friction = nan", "", "contact.rolling_friction"),
        ("twisting_friction = inf", "", "contact.twisting_friction"),
        ("sliding_friction = 0.5\ntangential_damping_ratio = -1.0", "", "contact.tangential_damping_ratio"),
        ("sliding_friction = 0.5\ntangential_stiffness_ratio = 0.0", "", "contact.tangential_stiffness_ratio"),
        ("rolling_friction = 0.1\nrolling_stiffness_ratio = 0.0", "", "contact.rolling_stiffness_ratio"),
        ("", "sliding_friction = -2.0", "walls.sliding_friction"),
        ("", "rolling_friction = nan", "walls.rolling_friction"),
    ];
    for (contact, walls, key) in cases {
        let err = cemdem::scene::Scene::load(&scene(contact, walls)).expect_err(key).to_string();
        assert!(err.contains(key) && err.contains("scene.toml"), "{key}: {err}");
    }
    let zero = cemdem::scene::Scene::load(&scene("sliding_friction = 0.0\nrolling_friction = 0.0", "")).unwrap();
    assert!(zero.tangential.is_none());
    let walls_only = cemdem::scene::Scene::load(&scene("", "sliding_friction = 0.3")).unwrap();
    let law = walls_only.tangential.expect("wall friction alone switches the mechanics on");
    assert_eq!((law.particles.sliding, law.walls.sliding), (0.0, 0.3));
}
