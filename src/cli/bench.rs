//! `cemdem bench`: throughput, time per stage and memory of a scene, recording included.

use anyhow::Result;
use cemdem::engine::Simulation;
use cemdem::model::Model;
use cemdem::physics::contact::overlap_history;
use cemdem::record::mcap_writer::McapRecorder;
use cemdem::record::{Observer, RunHeader};
use cemdem::runner;
use cemdem::scene::Scene;
use cemdem::scene::insertion::{Seeded, insert};
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Steps to time.
    #[arg(long, default_value_t = 5000)]
    steps: u64,
    /// Steps to run first, untimed and unrecorded, so that the timing starts from the state
    /// they reach: a bed settled without adhesion takes thousands of steps to settle into its
    /// adhesive contacts, and rebuilds its list several times as often meanwhile.
    #[arg(long, default_value_t = 0)]
    warmup: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Time without the MCAP recording.
    #[arg(long)]
    no_record: bool,
    /// Write the final positions as CSV (id,x_m,y_m,z_m), for comparing with another code.
    #[arg(long)]
    dump: Option<PathBuf>,
    /// One JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Time the force laws of the scene's first material pair instead of a run.
    #[arg(long)]
    laws: bool,
    /// Instead of a run, the error of the finest pair's overlap history against Eq 23 under
    /// the scene's time options (safety factor, mass scale, Stokes time floor).
    #[arg(long, conflicts_with = "laws")]
    overlap_history: bool,
    /// Override a scene value, as for `cemdem run`: KEY=VALUE, repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

/// The finest like pair of the scene's first material, at rest and touching, pulled together by
/// its in-contact adhesion and integrated by the engine with the scene's time step and inertia
/// options, against Eq 23 with the true masses (and the damping those give e). The error is
/// the largest difference of the overlaps over three true collision times, relative to the
/// final overlap F_adh / k.
fn overlap_history_error(scene: &Scene, model: &Model, json: bool) -> Result<ExitCode> {
    let r = scene.radius_bounds()[0].map_or(1e-6, |b| b.0);
    let mut physical = model.clone();
    physical.mass_scale = 1.0;
    physical.stokes_time_floor = None;
    let truth = physical.contact(0, 0, r, r)?;
    let Some(law) = truth.adhesion else { anyhow::bail!("--overlap-history needs adhesion switched on") };
    let force = law.in_contact();
    let final_overlap = force / truth.contact.stiffness;
    let tc = truth.contact.collision_time(truth.effective_mass);
    let mut isolated = model.clone();
    isolated.gravity = 0.0;
    isolated.drag = false;
    let [lx, ly, lz] = scene.box_size;
    let at = |x: f64| Seeded { position: [x, 0.5 * ly, 0.5 * lz], radius: r, material: 0, velocity: [0.0; 3] };
    let mut sim = Simulation::new(scene, isolated, &[at(0.5 * lx - r), at(0.5 * lx + r)])?;
    let steps = (3.0 * tc / sim.model.dt).ceil() as u64;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        sim.advance();
        let p = sim.frame().position;
        let overlap = 2.0 * r - (p[1][0] - p[0][0]);
        let exact = overlap_history(&truth.contact, truth.effective_mass, force, 0.0, sim.time);
        worst = worst.max((overlap - exact).abs());
    }
    let relative = worst / final_overlap;
    if json {
        let out = json!({
            "radius_m": r,
            "dt_s": sim.model.dt,
            "collision_time_s": tc,
            "steps": steps,
            "final_overlap_m": final_overlap,
            "max_overlap_error_m": worst,
            "max_overlap_error_relative": relative,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "overlap history of two {} particles of R = {:.3} um against Eq 23 (true masses), over 3 t_c = {:.4e} s",
            model.materials[0].name,
            r * 1e6,
            3.0 * tc
        );
        println!("  dt {:.4e} s, {steps} steps", sim.model.dt);
        println!(
            "  largest error {worst:.4e} m, {relative:.4e} of the final overlap F_adh / k = {final_overlap:.4e} m"
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Nanoseconds per call of `f` over `gaps`, best of five rounds.
fn time_ns(gaps: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = std::time::Instant::now();
        let mut sink = 0.0;
        for _ in 0..200 {
            for &d in gaps {
                sink += f(std::hint::black_box(d));
            }
        }
        std::hint::black_box(sink);
        best = best.min(start.elapsed().as_secs_f64() * 1e9 / (200 * gaps.len()) as f64);
    }
    best
}

/// Cost of one evaluation of each law for the smallest radius of the scene's first material.
fn laws(scene: &Scene, model: &Model, json: bool) -> Result<ExitCode> {
    let r = scene.radius_bounds()[0].map_or(1e-6, |b| b.0);
    let inter = model.contact(0, 0, r, r)?;
    let Some(adhesion) = inter.adhesion else { anyhow::bail!("the scene has adhesion switched off") };
    let cutoff = adhesion.cutoff;
    let gaps: Vec<f64> = (0..1000).map(|i| cutoff * (i as f64 + 0.5) / 1000.0).collect();
    let Some(vdw) = adhesion.bare.van_der_waals else { anyhow::bail!("--laws needs van der Waals switched on") };
    let applied = time_ns(&gaps, |d| adhesion.adhesion(d));
    let vdw_ns = time_ns(&gaps, |d| vdw.attraction(d));
    let setup = time_ns(&gaps[..50], |d| model.contact(0, 0, r, r + d).map_or(0.0, |c| c.contact.stiffness));
    let out = json!({
        "radius_m": r,
        "cutoff_m": cutoff,
        "ns_per_adhesion_between_contact_and_cutoff": applied,
        "ns_per_van_der_waals": vdw_ns,
        "ns_per_pair_setup": setup,
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "force laws of {}-{} at R = {:.3} um, gaps uniform in (0, {:.1} nm)",
            model.materials[0].name,
            model.materials[0].name,
            r * 1e6,
            cutoff * 1e9
        );
        println!("  applied adhesion (vdW - EDL, shifted)  {applied:.1} ns per evaluation");
        println!("  van der Waals alone                    {vdw_ns:.1} ns per evaluation");
        println!("  pair setup on entering the list        {setup:.1} ns (stiffness, damping, in-contact force)");
        println!("  in contact the force is a cached constant: no law is evaluated");
    }
    Ok(ExitCode::SUCCESS)
}

/// Peak resident memory of this process [bytes], from /proc.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|kb| kb * 1024)
}

pub fn main(args: Args) -> Result<ExitCode> {
    let scene = Scene::load_with(&args.scene, &args.overrides)?;
    let model = Model::new(&scene)?;
    if args.laws {
        return laws(&scene, &model, args.json);
    }
    if args.overlap_history {
        return overlap_history_error(&scene, &model, args.json);
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()?;
    let seeded = insert(&scene)?;
    let mut sim = pool.install(|| Simulation::new(&scene, model, &seeded))?;
    let stop = AtomicBool::new(false);
    if args.warmup > 0 {
        let end = sim.step + args.warmup;
        let warm = pool.install(|| runner::run(&mut sim, &scene, end, &mut [], &mut [], &stop, &mut |_| {}))?;
        if let runner::End::Alarm(a) = &warm.end {
            anyhow::bail!("the warm-up stopped early: {a}");
        }
        sim.stage_times = Default::default();
    }
    let builds_before = sim.neighbours.builds;
    let out = std::env::temp_dir().join(format!("cemdem-bench-{}.mcap", std::process::id()));
    let mut archive: Vec<Box<dyn Observer>> = Vec::new();
    if !args.no_record {
        let header = RunHeader::new(&scene, sim.particles());
        archive.push(Box::new(McapRecorder::create(&out, &header)?));
    }
    let end = sim.step + args.steps;
    let outcome = pool.install(|| runner::run(&mut sim, &scene, end, &mut archive, &mut [], &stop, &mut |_| {}))?;
    // The recorder encodes and writes frames on its own thread: the timing ends when it has
    // caught up, and the wait counts as recording.
    let finishing = std::time::Instant::now();
    for o in &mut archive {
        o.finish()?;
    }
    let waited = finishing.elapsed().as_secs_f64();
    let wall_seconds = outcome.wall_seconds + waited;
    let recording_seconds = outcome.recording_seconds + waited;
    if let runner::End::Alarm(a) = &outcome.end {
        anyhow::bail!("the benchmark run stopped early: {a}");
    }
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    let _ = std::fs::remove_file(&out);
    let n = sim.state.len() as f64;
    let steps = outcome.steps as f64;
    let t = sim.stage_times;
    let per_step_us = |s: f64| 1e6 * s / steps;
    let frames = 1 + outcome.steps / runner::Cadence::of(&scene, sim.model.dt).frame_every;
    let final_frame = &outcome.final_frame;
    if let Some(path) = &args.dump {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(f, "id,x_m,y_m,z_m")?;
        for (i, p) in final_frame.position.iter().enumerate() {
            writeln!(f, "{i},{:.17e},{:.17e},{:.17e}", p[0], p[1], p[2])?;
        }
    }
    // Pairs the force loop finds touching, and between contact and cutoff (where it evaluates
    // the adhesion law), at the end.
    let contacts = sim.contacts();
    let touching = contacts.iter().filter(|c| c.gap < 0.0).count();
    let within_cutoff = contacts.len() - touching;
    let report = json!({
        "scene": scene.name,
        "particles": sim.state.len(),
        "steps": outcome.steps,
        "threads": args.threads,
        "recording": !args.no_record,
        "wall_time_s": wall_seconds,
        "particle_steps_per_s": n * steps / wall_seconds,
        "us_per_step": {
            "neighbours": per_step_us(t.neighbours),
            "forces": per_step_us(t.forces),
            "integration": per_step_us(t.integration),
            "recording": per_step_us(recording_seconds),
            "total": per_step_us(wall_seconds),
        },
        "warmup_steps": args.warmup,
        "neighbour_builds": sim.neighbours.builds - builds_before,
        "pairs_per_particle": sim.neighbours.len() as f64 / n,
        "touching_pairs_per_particle": touching as f64 / n,
        "pairs_within_cutoff_per_particle": within_cutoff as f64 / n,
        "engine_bytes_per_particle": sim.memory_bytes() as f64 / n,
        "peak_rss_bytes_per_particle": peak_rss().map(|b| b as f64 / n),
        "recording_bytes": bytes,
        "recording_bytes_per_frame": bytes as f64 / frames as f64,
        "kinetic_energy_j": final_frame.kinetic_energy(&sim.particles()),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "bench {}: {} particles, {} steps{} on {} thread(s){}",
            scene.name,
            sim.state.len(),
            outcome.steps,
            if args.warmup > 0 { format!(" after {} untimed", args.warmup) } else { String::new() },
            args.threads,
            if args.no_record { ", no recording" } else { "" }
        );
        println!(
            "  throughput        {:.4e} particle-steps/s ({:.1} steps/s)",
            n * steps / wall_seconds,
            steps / wall_seconds
        );
        println!(
            "  per step          neighbours {:.2} us, forces {:.2} us, integration {:.2} us, recording {:.2} us; total {:.2} us",
            per_step_us(t.neighbours),
            per_step_us(t.forces),
            per_step_us(t.integration),
            per_step_us(recording_seconds),
            per_step_us(wall_seconds)
        );
        println!(
            "  neighbour list    {} builds, {:.2} pairs per particle: {:.2} touching, {:.2} between contact and cutoff",
            sim.neighbours.builds - builds_before,
            sim.neighbours.len() as f64 / n,
            touching as f64 / n,
            within_cutoff as f64 / n
        );
        println!(
            "  memory            {:.0} engine bytes per particle; peak RSS {:.0} bytes per particle",
            sim.memory_bytes() as f64 / n,
            peak_rss().map_or(f64::NAN, |b| b as f64 / n)
        );
        println!("  recording         {} bytes, {:.0} per frame", bytes, bytes as f64 / frames as f64);
        println!("  kinetic energy    {:.6e} J", final_frame.kinetic_energy(&sim.particles()));
    }
    Ok(ExitCode::SUCCESS)
}
