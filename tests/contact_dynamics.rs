//! Two-particle contact histories integrated by the engine, against the analytic solutions.

mod common;

use approx::assert_relative_eq;
use cemdem::physics::contact::overlap_history;
use common::{csv, run_steps, simulation, write_scene};

/// Two particles on the x axis with surface gap `gap` [m], `time` extra lines of the [time] table.
fn pair_scene(tag: &str, r1: f64, r2: f64, gap: f64, forces: &str, extra: &str, time: &str) -> common::TempPath {
    let (x1, z) = (50e-6, 50e-6);
    let rows = [([x1, 50e-6, z], r1, 1), ([x1 + r1 + r2 + gap, 50e-6, z], r2, 1)];
    write_scene(
        tag,
        &format!(
            "[box]\nsize_um = [200.0, 100.0, 100.0]\n[start]\ncsv = \"start.csv\"\n[forces]\n{forces}\n{extra}\n[time]\nduration_s = 1.0\n{time}\n[watchdog]\nmax_overlap_over_rmin = 0.9\nmax_speed_m_per_s = 10.0\n"
        ),
        Some(&csv(&rows)),
    )
}

const NO_BODY_FORCES: &str = "gravity = false\ndrag = false";

/// Overlap history under the constant in-contact adhesion against Eq 23, at three time steps.
#[test]
fn adhesive_overlap_follows_eq_23_and_settles_at_a_quarter_radius() {
    let r = 0.8e-6;
    let mut errors = Vec::new();
    for c in [20.0, 40.0, 80.0] {
        let path = pair_scene("eq23", r, r, 0.0, NO_BODY_FORCES, "", &format!("safety_factor = {c}"));
        let (_, mut sim) = simulation(&path);
        let inter = sim.model.contact(0, 0, r, r).unwrap();
        let law = inter.adhesion.unwrap();
        let tc = inter.contact.collision_time(inter.effective_mass);
        let dt = sim.model.dt;
        let mut worst: f64 = 0.0;
        let horizon = (3.0 * tc / dt).round() as u64;
        for _ in 0..horizon {
            sim.advance();
            let p = sim.frame().position;
            let overlap = 2.0 * r - (p[1][0] - p[0][0]);
            let exact = overlap_history(&inter.contact, inter.effective_mass, law.in_contact(), 0.0, sim.time);
            worst = worst.max((overlap - exact).abs());
        }
        errors.push(worst);
        // Long after: the equilibrium overlap delta_eq = F_adh / k = R_min / 4 (Eq 19, 25).
        run_steps(&mut sim, (40.0 * tc / dt) as u64);
        let p = sim.frame().position;
        let overlap = 2.0 * r - (p[1][0] - p[0][0]);
        assert_relative_eq!(overlap, law.in_contact() / inter.contact.stiffness, max_relative = 1e-6);
        assert_relative_eq!(overlap, r / 4.0, max_relative = 1e-4);
    }
    // Velocity Verlet with the predicted velocity in the damping is second order: halving dt
    // quarters the error.
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        eprintln!("max overlap error {:.3e} m -> {:.3e} m: observed order {order:.3}", w[0], w[1]);
        assert!(order > 1.8, "errors {errors:?}: observed order {order}");
    }
    assert!(errors[2] < 0.01 * r / 4.0, "errors {errors:?}");
}

/// Without adhesion, the rebound speed and the contact duration match e and t_c (Eq 24, 27).
#[test]
fn restitution_and_contact_time_match_for_mass_ratios_1_8_1000() {
    for (ratio, e) in [(1.0, 0.5), (2.0, 0.5), (10.0, 0.5), (1.0, 0.01), (10.0, 0.01)] {
        let (r1, r2) = (1e-6, 1e-6 * ratio);
        let v = 1e-3;
        let forces = format!("{NO_BODY_FORCES}\nvan_der_waals = false\ndouble_layer = false");
        let contact = format!("[contact]\nrestitution = {e}");
        let path = pair_scene("restitution", r1, r2, 1e-9, &forces, &contact, "safety_factor = 400.0");
        let (_, mut sim) = simulation(&path);
        let inter = sim.model.contact(0, 0, r1, r2).unwrap();
        let tc = inter.contact.collision_time(inter.effective_mass);
        let idx = |sim: &cemdem::engine::Simulation, id: u32| sim.state.id.iter().position(|&i| i == id).unwrap();
        let i1 = idx(&sim, 1);
        sim.state.velocity[i1].x = -v;
        let (mut start, mut end, mut v_after) = (None, None, 0.0);
        let mut was_touching = false;
        for _ in 0..(3.0 * tc / sim.model.dt) as u64 + 1000 {
            sim.advance();
            let (a, b) = (idx(&sim, 0), idx(&sim, 1));
            let gap = sim.state.position(b).x - sim.state.position(a).x - r1 - r2;
            let touching = gap < 0.0;
            if touching && !was_touching {
                start = Some(sim.time);
            }
            if !touching && was_touching {
                end = Some(sim.time);
                v_after = sim.state.velocity[b].x - sim.state.velocity[a].x;
                break;
            }
            was_touching = touching;
        }
        let duration = end.unwrap() - start.unwrap();
        let dt = sim.model.dt;
        eprintln!(
            "radius ratio {ratio}, e {e}: duration / t_c = {:.5}, measured e = {:.5}",
            duration / tc,
            v_after / v
        );
        assert!(
            (duration - tc).abs() <= 0.001 * tc + dt,
            "ratio {ratio}, e {e}: contact lasted {duration:e} s, t_c = {tc:e} s"
        );
        assert_relative_eq!(v_after / v, e, max_relative = 0.01);
    }
}

/// Stable is not accurate: near the integrator's stability limit the engine's rebound is the
/// scheme's own (physics::stability::restitution_at_step, to rounding), far from e = 0.01, and a
/// run at such a step is warned; at c = 50 it is within 5 % of e and no warning is given. With
/// the half-step damping velocity the engine's rebound is that scheme's too: more damped, 0.004
/// at c = 50.
#[test]
fn rebound_near_the_stability_limit_is_the_schemes_and_is_warned_of() {
    let (r, v, gap, e) = (1e-6, 1e-3, 1e-9, 0.01);
    for (c, damping_velocity) in [(10.0, "predicted"), (12.0, "predicted"), (50.0, "predicted"), (50.0, "half_step")] {
        let forces = format!("{NO_BODY_FORCES}\nvan_der_waals = false\ndouble_layer = false");
        let contact = format!("[contact]\nrestitution = {e}");
        let time = format!("safety_factor = {c}\ndamping_velocity = \"{damping_velocity}\"");
        // Eq 28's step t_c / c itself: the automatic step would be capped at the close-packed
        // cluster bound, below the steps this test is about.
        let eq28 = simulation(&pair_scene("rebound", r, r, gap, &forces, &contact, &time)).1.model.dt_stable;
        let path = pair_scene("rebound", r, r, gap, &forces, &contact, &format!("{time}\ndt_s = {eq28:e}"));
        let (_, mut sim) = simulation(&path);
        let inter = sim.model.contact(0, 0, r, r).unwrap();
        let (omega0, zeta) = inter.contact.frequency_and_damping_ratio(inter.effective_mass);
        let dt = sim.model.dt;
        let steps_before = gap / (v * dt);
        let phase = match steps_before - steps_before.floor() {
            0.0 => 1.0,
            p => p,
        };
        let idx = |sim: &cemdem::engine::Simulation, id: u32| sim.state.id.iter().position(|&i| i == id).unwrap();
        let i1 = idx(&sim, 1);
        sim.state.velocity[i1].x = -v;
        let mut touched = false;
        let mut rebound = f64::NAN;
        for _ in 0..10_000 {
            sim.advance();
            let (a, b) = (idx(&sim, 0), idx(&sim, 1));
            let g = sim.state.position(b).x - sim.state.position(a).x - 2.0 * r;
            if g < 0.0 {
                touched = true;
            } else if touched {
                rebound = (sim.state.velocity[b].x - sim.state.velocity[a].x) / v;
                break;
            }
        }
        let prediction = sim.model.damping_velocity.prediction();
        let scheme = cemdem::physics::stability::restitution_at_step(omega0 * dt, zeta, phase, prediction);
        eprintln!("c = {c}, {damping_velocity}: rebound {rebound:.5}, the scheme's {scheme:.5}, e = {e}");
        assert_relative_eq!(rebound, scheme, max_relative = 1e-6);
        let warning = sim.model.rebound_warning();
        if damping_velocity == "half_step" {
            assert!((0.003..0.005).contains(&rebound), "half step, c = {c}: rebound {rebound}");
        } else if c < 11.0 {
            assert!(rebound > 0.1, "c = {c}: rebound {rebound}");
            let text = warning.expect("a warning at c = 10");
            assert!(text.contains("instead of 0.010") && text.contains("from c = "), "{text}");
        } else if c > 20.0 {
            assert_relative_eq!(rebound, e, max_relative = 0.05);
            assert!(warning.is_none(), "{warning:?}");
        }
    }
}

/// Mass scaling: dt grows as sqrt(M), the restitution and the terminal settling speed stay.
#[test]
fn mass_scaling_keeps_restitution_and_settling_speed_and_lengthens_dt() {
    let r = 2e-6;
    let settle = |mass_scale: f64| {
        let rows = [([20e-6, 20e-6, 60e-6], r, 1)];
        let path = common::write_scene(
            "mass-scale",
            &format!(
                "[box]\nsize_um = [40.0, 40.0, 80.0]\n[start]\ncsv = \"start.csv\"\n[time]\nduration_s = 1.0\nmass_scale = {mass_scale}\n"
            ),
            Some(&csv(&rows)),
        );
        let (_, mut sim) = simulation(&path);
        let tau = mass_scale * cemdem::physics::drag::relaxation_time(3267.0, r, 1e-3);
        let steps = (20.0 * tau / sim.model.dt) as u64;
        run_steps(&mut sim, steps);
        (sim.model.dt, sim.frame().velocity[0][2])
    };
    let (dt1, v1) = settle(1.0);
    let (dt100, v100) = settle(100.0);
    let stokes = cemdem::physics::drag::settling_speed(3267.0, 0.0, r, 1e-3, 9.81);
    assert_relative_eq!(dt100 / dt1, 10.0, max_relative = 1e-9);
    assert_relative_eq!(-v1, stokes, max_relative = 1e-6);
    assert_relative_eq!(-v100, stokes, max_relative = 1e-6);

    let (r1, r2, v, e) = (1e-6, 2e-6, 1e-3, 0.3);
    let forces = format!("{NO_BODY_FORCES}\nvan_der_waals = false\ndouble_layer = false");
    let contact = format!("[contact]\nrestitution = {e}");
    let time = "safety_factor = 400.0\nmass_scale = 100.0";
    let path = pair_scene("mass-scale-e", r1, r2, 1e-9, &forces, &contact, time);
    let (_, mut sim) = simulation(&path);
    let i1 = sim.state.id.iter().position(|&i| i == 1).unwrap();
    sim.state.velocity[i1].x = -v;
    run_steps(&mut sim, 3000);
    let f = sim.frame();
    assert!(f.contacts.is_empty(), "the pair has separated");
    assert_relative_eq!((f.velocity[1][0] - f.velocity[0][0]) / v, e, max_relative = 0.01);
}

/// The Stokes time floor: the finest particle's inertia is raised to 6 pi eta R tau, the
/// coarsest keeps its own; dt grows as the square root of the finest pair's mass gain, and
/// every terminal settling speed stays.
#[test]
fn stokes_time_floor_raises_only_the_fine_inertia_and_keeps_settling_speeds() {
    use cemdem::physics::drag::{relaxation_time, settling_speed, stokes_coefficient};
    let (fine, coarse) = (0.8e-6, 7.5e-6);
    let tau_coarse = relaxation_time(3267.0, coarse, 1e-3);
    let run = |floor: Option<f64>| {
        let rows = [([30e-6, 40e-6, 60e-6], fine, 1), ([60e-6, 40e-6, 60e-6], coarse, 1)];
        let floor = floor.map_or(String::new(), |t| format!("stokes_time_floor_s = {t:e}\n"));
        let path = common::write_scene(
            "stokes-floor",
            &format!(
                "[box]\nsize_um = [90.0, 80.0, 120.0]\n[start]\ncsv = \"start.csv\"\n[time]\nduration_s = 1.0\n{floor}"
            ),
            Some(&csv(&rows)),
        );
        let (_, mut sim) = simulation(&path);
        let inertia: Vec<f64> =
            (0..2).map(|id| 1.0 / sim.state.inv_mass[sim.state.id.iter().position(|&i| i == id).unwrap()]).collect();
        let steps = (20.0 * tau_coarse / sim.model.dt) as u64;
        run_steps(&mut sim, steps);
        let f = sim.frame();
        (sim.model.dt, inertia, [f.velocity[0][2], f.velocity[1][2]], sim.model.mass(0, fine))
    };
    let (dt0, m0, v0, m_fine) = run(None);
    let (dt1, m1, v1, _) = run(Some(tau_coarse));
    let raised = stokes_coefficient(1e-3, fine) * tau_coarse;
    assert_relative_eq!(m0[0], m_fine, max_relative = 1e-12);
    assert_relative_eq!(m1[0], raised, max_relative = 1e-12);
    assert_relative_eq!(m1[1], m0[1], max_relative = 1e-12);
    // Every time scale grows at most as the square root of the largest gain in mass; the
    // fine pairs that set dt gain nearly that much, until a mixed pair takes over.
    let gain = dt1 / dt0;
    assert!(gain > 9.0 && gain <= (raised / m_fine).sqrt() * (1.0 + 1e-9), "dt gain {gain}");
    for (k, r) in [(0, fine), (1, coarse)] {
        let stokes = settling_speed(3267.0, 0.0, r, 1e-3, 9.81);
        assert_relative_eq!(-v0[k], stokes, max_relative = 1e-6);
        assert_relative_eq!(-v1[k], stokes, max_relative = 1e-6);
    }
}

/// `cemdem bench --overlap-history`, the (a) column of the speed study: at the paper's dt the
/// finest pair follows Eq 23 to 1 %, and an inertia option shows its stretched transient.
#[test]
fn bench_overlap_history_measures_the_error_against_eq_23() {
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper-reduced.toml");
    let error = |sets: &[&str]| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_cemdem"));
        cmd.arg("bench").arg(&scene).args(["--overlap-history", "--json"]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["max_overlap_error_relative"].as_f64().unwrap()
    };
    let paper = error(&[]);
    let finer = error(&["time.dt_s=2e-8"]);
    assert!(paper < 0.01 && finer < paper / 3.0, "paper dt {paper}, half of it {finer}");
    assert!(error(&["time.stokes_time_floor_s=4.08e-5", "time.dt_s="]) > 0.5);
}
