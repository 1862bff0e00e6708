//! `cemdem bench`: throughput, time per stage and memory of a scene, recording included.

use anyhow::Result;
use cemdem::engine::Simulation;
use cemdem::model::Model;
use cemdem::physics::contact::overlap_history;
use cemdem::record::mcap_writer::McapRecorder;
use cemdem::record::rerun_stream::{self, LiveRate, RerunStream, Sink};
use cemdem::record::rerun_view::ViewedRun;
use cemdem::record::{Observer, RunHeader};
use cemdem::runner;
use cemdem::scene::Scene;
use cemdem::scene::insertion::{Seeded, insert};
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Instant;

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
    /// A second scene to time in the same run, taking turns with the first one frame interval
    /// at a time (each side's warm-up and steps as given), and the ratio of their times per
    /// step: on a busy machine the two then see the same load.
    #[arg(long, value_name = "SCENE", conflicts_with_all = ["laws", "overlap_history", "dump"])]
    against: Option<PathBuf>,
    /// Stream SCENE (not the `--against` scene) live, as `cemdem run --rrd` does, to an .rrd
    /// file in the temporary directory at this many position updates per second of wall time:
    /// with `--against` the same scene, the ratio is what the live stream costs.
    #[arg(long, value_name = "HZ")]
    live_rate: Option<f64>,
    /// Override a value of SCENE (not of the `--against` scene), as for `cemdem run`:
    /// KEY=VALUE, repeatable.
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
    let Some(against) = &args.against else {
        let report = measure(&args, &scene, model, None)?;
        if args.json {
            super::print_out(&(serde_json::to_string_pretty(&report.json)? + "\n"))?;
        } else {
            super::print_out(&report.text)?;
        }
        return Ok(ExitCode::SUCCESS);
    };
    let base = Scene::load_with(against, &[])?;
    let base_model = Model::new(&base)?;
    let baton = Baton::default();
    let (report, base_report) = std::thread::scope(|s| {
        let (args, baton) = (&args, &baton);
        let first = s.spawn(move || measure(args, &scene, model, Some(Turn::new(baton, 0))));
        let second = s.spawn(move || measure(args, &base, base_model, Some(Turn::new(baton, 1))));
        let join = |h: std::thread::ScopedJoinHandle<'_, Result<Report>>| {
            h.join().map_err(|_| anyhow::anyhow!("a benchmark thread panicked"))?
        };
        let (a, b) = (join(first), join(second));
        Ok::<_, anyhow::Error>((a?, b?))
    })?;
    // Slice i of one side ran just before slice i of the other.
    let ratios: Vec<f64> = report.slices.iter().zip(&base_report.slices).map(|(a, b)| a / b).collect();
    let total_ratio = report.us_per_step / base_report.us_per_step;
    let quartiles = quartiles(&ratios);
    if args.json {
        let out = json!({
            "scene": report.json,
            "against": base_report.json,
            "ratio_of_totals": total_ratio,
            "slices": ratios.len(),
            "slice_ratio_quartiles": quartiles,
        });
        super::print_out(&(serde_json::to_string_pretty(&out)? + "\n"))?;
    } else {
        super::print_out(&format!(
            "{}{}{} against {}: {total_ratio:.3} times the time per step; per pair of adjacent slices {:.3} (quartiles {:.3}-{:.3}, {} slices)\n",
            report.text,
            base_report.text,
            report.name,
            base_report.name,
            quartiles[1],
            quartiles[0],
            quartiles[2],
            ratios.len()
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The lower quartile, median and upper quartile of `v` (linear interpolation).
fn quartiles(v: &[f64]) -> [f64; 3] {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        if v.is_empty() {
            return f64::NAN;
        }
        let x = q * (v.len() - 1) as f64;
        let (i, f) = (x.floor() as usize, x.fract());
        v[i] + f * (v.get(i + 1).unwrap_or(&v[i]) - v[i])
    };
    [at(0.25), at(0.5), at(0.75)]
}

/// Whose turn it is to run, when two benchmarks share the machine by taking turns (`--against`).
#[derive(Default)]
struct Baton {
    turn: Mutex<usize>,
    changed: Condvar,
    done: [AtomicBool; 2],
}

/// One side's hold on the [`Baton`] and the wall time it has held it for.
struct Turn<'a> {
    baton: &'a Baton,
    me: usize,
    since: Instant,
    /// The step the slice began at.
    since_step: u64,
    /// Wall time per step of each timed slice [s].
    slices: Vec<f64>,
}

impl<'a> Turn<'a> {
    fn new(baton: &'a Baton, me: usize) -> Self {
        Turn { baton, me, since: Instant::now(), since_step: 0, slices: Vec::new() }
    }

    /// Blocks until this side may run (or the other has finished), then starts the clock at
    /// `step`.
    fn take(&mut self, step: u64) {
        let mut turn = self.baton.turn.lock().unwrap_or_else(|e| e.into_inner());
        while *turn != self.me && !self.baton.done[1 - self.me].load(Ordering::Acquire) {
            turn = self.baton.changed.wait(turn).unwrap_or_else(|e| e.into_inner());
        }
        self.start_clock(step);
    }

    fn start_clock(&mut self, step: u64) {
        (self.since, self.since_step) = (Instant::now(), step);
    }

    /// Ends a timed slice at `step`; returns its wall time [s].
    fn end_slice(&mut self, step: u64) -> f64 {
        let seconds = self.since.elapsed().as_secs_f64();
        self.slices.push(seconds / step.saturating_sub(self.since_step).max(1) as f64);
        seconds
    }

    fn hand_over(&self) {
        *self.baton.turn.lock().unwrap_or_else(|e| e.into_inner()) = 1 - self.me;
        self.baton.changed.notify_all();
    }

    /// Ends a timed slice at `step` and gives the machine to the other side; returns the
    /// slice's wall time [s].
    fn give(&mut self, step: u64) -> f64 {
        let seconds = self.end_slice(step);
        self.hand_over();
        seconds
    }
}

/// A side that ends, by error or panic too, gives the machine to the other for good.
impl Drop for Turn<'_> {
    fn drop(&mut self) {
        self.baton.done[self.me].store(true, Ordering::Release);
        self.hand_over();
    }
}

/// One scene's measurement: the JSON report, its text, the time per step [us] and the wall
/// time per step of each timed slice [s] (with `--against`).
struct Report {
    name: String,
    json: serde_json::Value,
    text: String,
    us_per_step: f64,
    slices: Vec<f64>,
}

/// Runs and times `scene`. With a `turn`, the set-up, the warm-up and the timing run only while
/// this side holds the baton, which it gives up after the warm-up and then just before each
/// recorded frame after the first: the timed slices are one frame interval long, and the
/// writer thread's work on a frame falls in the slice of the side that made it.
fn measure(args: &Args, scene: &Scene, model: Model, mut turn: Option<Turn<'_>>) -> Result<Report> {
    if let Some(t) = turn.as_mut() {
        t.take(0);
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()?;
    let seeded = insert(scene)?;
    let mut sim = pool.install(|| Simulation::new(scene, model, &seeded))?;
    let stop = AtomicBool::new(false);
    if args.warmup > 0 {
        let end = sim.step + args.warmup;
        let warm = pool.install(|| runner::run(&mut sim, scene, end, &mut [], &mut [], &stop, &mut |_| {}))?;
        if let runner::End::Alarm(a) = &warm.end {
            anyhow::bail!("{}: the warm-up stopped early: {a}", scene.name);
        }
        sim.stage_times = Default::default();
    }
    if let Some(t) = turn.as_mut() {
        // Both sides set up and warm up before either is timed.
        t.hand_over();
        t.take(sim.step);
    }
    let builds_before = sim.neighbours.builds;
    let side = turn.as_ref().map_or(String::new(), |t| format!("-{}", t.me));
    let out = std::env::temp_dir().join(format!("cemdem-bench-{}{side}.mcap", std::process::id()));
    let mut archive: Vec<Box<dyn Observer>> = Vec::new();
    if !args.no_record {
        let header = RunHeader::new(scene, sim.particles());
        archive.push(Box::new(McapRecorder::create(&out, &header)?));
    }
    let mut live: Vec<Box<dyn Observer>> = Vec::new();
    let rrd = out.with_extension("rrd");
    if let Some(hz) = args.live_rate.filter(|_| turn.as_ref().is_none_or(|t| t.me == 0)) {
        let h = RunHeader::new(scene, sim.particles());
        let levels = scene.spec.output.levels;
        let mut run = ViewedRun::new(&h.scene_name, &h.particles, &h.material_names, h.box_size, &h.metadata, levels);
        run.adhesion_top = sim.model.strongest_contact_adhesion(&h.particles);
        let rec = rerun_stream::open(&Sink::Rrd(rrd.clone()))?;
        live.push(Box::new(RerunStream::start(rec, run, LiveRate::new(hz)?)?));
    }
    let frame_every = runner::Cadence::of(scene, sim.model.dt).frame_every;
    // The checks just before a frame, or every check where frames come as often.
    let hands_over = |step: u64| {
        let to_frame = frame_every - step % frame_every;
        frame_every <= runner::CHECK_EVERY || (to_frame < frame_every && to_frame <= runner::CHECK_EVERY)
    };
    let end = sim.step + args.steps;
    if let Some(t) = turn.as_mut() {
        t.start_clock(sim.step);
    }
    let mut held = 0.0;
    let outcome = pool.install(|| {
        runner::run(&mut sim, scene, end, &mut archive, &mut live, &stop, &mut |p| {
            if let Some(t) = turn.as_mut().filter(|_| p.step < end && hands_over(p.step)) {
                held += t.give(p.step);
                t.take(p.step);
            }
        })
    })?;
    // The recorder encodes and writes frames on its own thread: the timing ends when it has
    // caught up, and the wait counts as recording.
    let finishing = Instant::now();
    for o in &mut archive {
        o.finish()?;
    }
    let waited = finishing.elapsed().as_secs_f64();
    for o in &mut live {
        o.finish()?;
    }
    let live_bytes = std::fs::metadata(&rrd).map(|m| m.len()).ok();
    let _ = std::fs::remove_file(&rrd);
    let wall_seconds = match turn.as_mut() {
        Some(t) => held + t.end_slice(sim.step),
        None => outcome.wall_seconds + waited,
    };
    let recording_seconds = outcome.recording_seconds + waited;
    if let runner::End::Alarm(a) = &outcome.end {
        anyhow::bail!("{}: the benchmark run stopped early: {a}", scene.name);
    }
    let bytes = std::fs::metadata(&out).map(|m| m.len()).unwrap_or(0);
    let _ = std::fs::remove_file(&out);
    let n = sim.state.len() as f64;
    let steps = outcome.steps as f64;
    let t = sim.stage_times;
    let per_step_us = |s: f64| 1e6 * s / steps;
    let frames = 1 + outcome.steps / frame_every;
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
    let kinetic_energy = final_frame.kinetic_energy(&sim.particles());
    let json = json!({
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
        "live_rate_hz": args.live_rate.filter(|_| live_bytes.is_some()),
        "live_rrd_bytes": live_bytes,
        "kinetic_energy_j": kinetic_energy,
    });
    let mut text = String::new();
    use std::fmt::Write as _;
    writeln!(
        text,
        "bench {}: {} particles, {} steps{} on {} thread(s){}",
        scene.name,
        sim.state.len(),
        outcome.steps,
        if args.warmup > 0 { format!(" after {} untimed", args.warmup) } else { String::new() },
        args.threads,
        if args.no_record { ", no recording" } else { "" }
    )?;
    writeln!(
        text,
        "  throughput        {:.4e} particle-steps/s ({:.1} steps/s)",
        n * steps / wall_seconds,
        steps / wall_seconds
    )?;
    writeln!(
        text,
        "  per step          neighbours {:.2} us, forces {:.2} us, integration {:.2} us, recording {:.2} us; total {:.2} us",
        per_step_us(t.neighbours),
        per_step_us(t.forces),
        per_step_us(t.integration),
        per_step_us(recording_seconds),
        per_step_us(wall_seconds)
    )?;
    writeln!(
        text,
        "  neighbour list    {} builds, {:.2} pairs per particle: {:.2} touching, {:.2} between contact and cutoff",
        sim.neighbours.builds - builds_before,
        sim.neighbours.len() as f64 / n,
        touching as f64 / n,
        within_cutoff as f64 / n
    )?;
    writeln!(
        text,
        "  memory            {:.0} engine bytes per particle; peak RSS {:.0} bytes per particle",
        sim.memory_bytes() as f64 / n,
        peak_rss().map_or(f64::NAN, |b| b as f64 / n)
    )?;
    writeln!(text, "  recording         {} bytes, {:.0} per frame", bytes, bytes as f64 / frames as f64)?;
    if let (Some(hz), Some(b)) = (args.live_rate, live_bytes) {
        writeln!(text, "  live stream       {hz} updates/s to an .rrd of {b} bytes")?;
    }
    writeln!(text, "  kinetic energy    {kinetic_energy:.6e} J")?;
    // Dropping the turn afterwards hands the machine over for good.
    let slices = turn.as_mut().map_or(Vec::new(), |t| std::mem::take(&mut t.slices));
    Ok(Report { name: scene.name.clone(), json, text, us_per_step: per_step_us(wall_seconds), slices })
}
