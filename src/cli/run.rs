//! `cemdem run`: a scene (or a recording to resume) to a new MCAP recording, optionally
//! streamed live to Rerun.

use super::recorded_scene::{TemporaryDir, recorded_scene};
use anyhow::{Context, Result, bail};
use cemdem::analysis::packing::Footprint;
use cemdem::analysis::report::{Options, levels_table, report};
use cemdem::engine::Simulation;
use cemdem::model::Model;
use cemdem::record::mcap_writer::McapRecorder;
use cemdem::record::reader;
use cemdem::record::rerun_stream::{self, DEFAULT_CONNECT_URL, LiveRate, RerunStream, Sink};
use cemdem::record::rerun_view::{STRONGEST_ADHESION, ViewedRun};
use cemdem::record::{Observer, RunHeader};
use cemdem::runner::{self, End, Progress};
use cemdem::scene::insertion::{self, Seeded};
use cemdem::scene::{Population, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML); omit with --resume.
    scene: Option<PathBuf>,
    /// Continue from the last frame of this recording, into a new recording.
    #[arg(long, conflicts_with = "scene")]
    resume: Option<PathBuf>,
    /// Recording to write [default: recordings/<scene>-<timestamp>.mcap]; never overwritten.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads [default: all cores from 5,000 particles, one below, where sharing the
    /// work costs more than it gains]; the result does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Stop at this simulated time [s] instead of the scene's duration.
    #[arg(long)]
    until: Option<f64>,
    /// Run this many steps.
    #[arg(long, conflicts_with = "until")]
    steps: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Start a local Rerun viewer and stream to it.
    #[arg(long)]
    spawn: bool,
    /// Stream to a running Rerun viewer.
    #[arg(long, num_args = 0..=1, default_missing_value = DEFAULT_CONNECT_URL)]
    connect: Option<String>,
    /// Host a gRPC server that Rerun viewers join (rerun --connect rerun+http://HOST:PORT/proxy).
    #[arg(long, num_args = 0..=1, default_missing_value = "9876")]
    serve: Option<u16>,
    /// Address --serve and --web bind to; loopback unless given.
    #[arg(long, default_value = "127.0.0.1")]
    bind: String,
    /// Also serve the Rerun web viewer over HTTP on this port (implies --serve).
    #[arg(long, num_args = 0..=1, default_missing_value = "9090")]
    web: Option<u16>,
    /// Save a Rerun recording (.rrd).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Position updates per second of wall time sent to the live stream (--spawn, --connect,
    /// --serve, --web, --rrd), apart from the archive's frames; contacts and plots follow at
    /// most once a second, and at every archived frame. Updates a slow viewer cannot take are
    /// dropped, never queued.
    #[arg(long, value_name = "HZ", default_value_t = rerun_stream::DEFAULT_LIVE_RATE_HZ)]
    live_rate: f64,
    /// Override a scene value: KEY=VALUE with a dotted key, as time.safety_factor=5 or
    /// particles.0.count=100; repeatable. The recording holds the scene as overridden.
    #[arg(long = "set", value_name = "KEY=VALUE", conflicts_with = "resume")]
    overrides: Vec<String>,
}

static STOP: AtomicBool = AtomicBool::new(false);

/// Below this many particles a run uses one thread unless told otherwise: the quick scene
/// (200 particles) took 15 s with `--threads 1` and 22 s with `--threads 2` on the 2-vCPU VM.
const SMALL_SCENE: usize = 5000;

pub fn main(args: Args) -> Result<ExitCode> {
    // A resumed scene's files live in a directory of their own while the run lasts.
    let (scene, seeded, resume_from, _resume_dir) = match (&args.scene, &args.resume) {
        (Some(path), None) => {
            let scene = Scene::load_with(path, &args.overrides)?;
            let seeded = insertion::insert(&scene)?;
            (scene, seeded, None, None)
        }
        (None, Some(rec)) => {
            let (scene, seeded, frame, dir) = load_resume(rec)?;
            (scene, seeded, Some((rec.clone(), frame)), Some(dir))
        }
        _ => bail!("give a scene file, or --resume <recording.mcap>"),
    };
    let model = Model::new(&scene)?;
    // A resumed scene is named by its recording: its file is a copy that the run removes.
    let origin = args.resume.as_ref().unwrap_or(&scene.path);
    for warning in model.step_warnings() {
        eprintln!("{}: warning: {warning}", origin.display());
    }
    let threads = args.threads.unwrap_or_else(|| {
        if seeded.len() < SMALL_SCENE { 1 } else { std::thread::available_parallelism().map_or(1, |n| n.get()) }
    });
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let dt = model.dt;
    let mut sim = pool.install(|| match &resume_from {
        Some((_, frame)) => Simulation::resume(&scene, model.clone(), &seeded, frame),
        None => Simulation::new(&scene, model.clone(), &seeded),
    })?;
    let end_step = match (args.steps, args.until) {
        (Some(n), _) => sim.step + n,
        (None, Some(t)) => (t / dt).round() as u64,
        (None, None) => (scene.spec.time.duration_s / dt).round() as u64,
    };

    let out = match &args.out {
        Some(p) => p.clone(),
        None => default_recording_path(&scene.name),
    };
    let header = run_header(&scene, &sim, threads, resume_from.as_ref().map(|r| r.0.as_path()));
    let mut archive: Vec<Box<dyn Observer>> = vec![Box::new(McapRecorder::create(&out, &header)?)];
    let mut live: Vec<Box<dyn Observer>> = Vec::new();
    let _web = start_live(&args, &header, scene.spec.output.levels, &mut live)?;

    // SIGTERM and SIGHUP too: a batch scheduler's time limit or a closed terminal ends the
    // recording as Ctrl-C does, finished and readable by any MCAP reader.
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(end_step.saturating_sub(sim.step));
        bar.set_style(ProgressStyle::with_template("{bar:30} {percent:>3}% {msg} ETA {eta}").expect("valid template"));
        bar
    };
    let mut on_progress = |p: &Progress| {
        let rate = (p.step - p.first_step) as f64 / p.started.elapsed().as_secs_f64().max(1e-9);
        bar.set_position(p.step - (end_step - bar.length().unwrap_or(0)));
        bar.set_message(format!(
            "t = {:.4e} s | {:.0} steps/s | {} contacts | KE {:.3e} J",
            p.time, rate, p.contacts, p.kinetic_energy
        ));
    };
    let outcome =
        pool.install(|| runner::run(&mut sim, &scene, end_step, &mut archive, &mut live, &STOP, &mut on_progress));
    bar.finish_and_clear();
    // The recorder encodes and writes frames on its own thread: the run's wall time ends when
    // it has caught up.
    let finishing = std::time::Instant::now();
    for o in archive.iter_mut() {
        o.finish()?;
    }
    let wall_seconds = outcome.as_ref().map_or(0.0, |o| o.wall_seconds) + finishing.elapsed().as_secs_f64();
    // The archive is the record of truth; a live view that failed at the end is only reported.
    for o in live.iter_mut() {
        if let Err(e) = o.finish() {
            eprintln!("warning: live stream: {e:#}");
        }
    }
    let outcome = outcome?;

    let particles = sim.particles();
    let r = report(
        0,
        &outcome.final_frame,
        &particles,
        scene.materials.len(),
        Footprint::of_box(scene.box_size, scene.spec.domain.periodic_sides),
        &Options { levels: scene.spec.output.levels, z_min: None, z_max: None, measure: Default::default() },
        Some(&sim.model),
    );
    let pps = outcome.steps as f64 * particles.len() as f64 / wall_seconds.max(1e-12);
    let end = match &outcome.end {
        End::Finished => "finished".to_string(),
        End::Settled => "settled".to_string(),
        End::Interrupted => "interrupted".to_string(),
        End::Alarm(a) => format!("aborted: {a}"),
    };
    if args.json {
        let mut summary = json!({
            "scene": scene.name,
            "end": end,
            "steps": outcome.steps,
            "final_step": sim.step,
            "dt_s": dt,
            "sim_time_s": sim.time,
            "wall_time_s": wall_seconds,
            "particle_steps_per_s": pps,
            "threads": threads,
            "particles": particles.len(),
            "contacts": r.structure.contacts,
            "mean_coordination": r.mean_coordination,
            "kinetic_energy_j": r.kinetic_energy_j,
            "max_overlap_over_rmin": outcome.largest_overlap_over_rmin,
            "neighbour_builds": sim.neighbours.builds,
            "recording": out.display().to_string(),
            "packing": r.levels.iter().map(|l| json!({"z_min_m": l.z_min_m, "z_max_m": l.z_max_m, "packing_density": l.packing_density})).collect::<Vec<_>>(),
            "clusters": r.clusters,
        });
        if let Some(spins) = r.rotational_kinetic_energy_j {
            summary["rotational_kinetic_energy_j"] = json!(spins);
        }
        if let Some(w) = r.wall_support {
            summary["wall_support"] = json!(w);
        }
        super::print_out(&(serde_json::to_string_pretty(&summary)? + "\n"))?;
    } else {
        use std::fmt::Write as _;
        let mut text = String::new();
        writeln!(text, "run {end}: {}", scene.name)?;
        writeln!(text, "  steps            {} (to step {}), dt = {:.4e} s", outcome.steps, sim.step, dt)?;
        writeln!(text, "  simulated time   {:.6e} s", sim.time)?;
        writeln!(text, "  wall time        {:.3} s on {threads} thread(s)", wall_seconds)?;
        writeln!(text, "  throughput       {:.3e} particle-steps/s", pps)?;
        writeln!(text, "  particles        {}", particles.len())?;
        writeln!(
            text,
            "  contacts         {} (mean coordination {:.3}, {} rattlers)",
            r.structure.contacts, r.mean_coordination, r.structure.rattlers
        )?;
        writeln!(text, "  clusters         {} (largest {})", r.clusters, r.structure.largest_cluster)?;
        if let Some(m) = &r.structure.friction {
            writeln!(text, "{}", cemdem::analysis::structure::mobilisation_line(m, "  "))?;
        }
        if let Some(w) = &r.wall_support {
            writeln!(text, "{}", w.line("  "))?;
        }
        writeln!(text, "  kinetic energy   {:.4e} J", r.kinetic_energy_j)?;
        if let Some(spins) = r.rotational_kinetic_energy_j {
            writeln!(text, "  of the spins     {spins:.4e} J")?;
        }
        writeln!(text, "  largest overlap  {:.4} R_min", outcome.largest_overlap_over_rmin)?;
        writeln!(text, "  recording        {}", out.display())?;
        writeln!(text, "  packing density per height level:")?;
        text.push_str(&levels_table(&r.levels, "    "));
        super::print_out(&text)?;
    }
    Ok(match outcome.end {
        End::Alarm(_) => ExitCode::from(2),
        End::Interrupted => ExitCode::from(130),
        _ => ExitCode::SUCCESS,
    })
}

/// `recordings/<scene>-<timestamp>.mcap`, with a counter if that name is taken.
fn default_recording_path(scene: &str) -> PathBuf {
    let stamp = chrono::Local::now().format("%Y%m%d-%H%M%S");
    let base = format!("recordings/{scene}-{stamp}");
    let mut path = PathBuf::from(format!("{base}.mcap"));
    let mut k = 1;
    while path.exists() {
        path = PathBuf::from(format!("{base}-{k}.mcap"));
        k += 1;
    }
    path
}

/// The scene, particles and last frame of a recording, the scene read from its attachment,
/// and the directory its files were re-created in (the run's header reads its start file).
fn load_resume(rec: &Path) -> Result<(Scene, Vec<Seeded>, cemdem::frame::Frame, TemporaryDir)> {
    let (recording, frame, lost) = reader::frame_at(rec, None)?;
    if let Some(lost) = lost {
        eprintln!("warning: {lost}; resuming from the last complete frame");
    }
    let frame = frame.with_context(|| format!("{}: holds no complete frame to resume from", rec.display()))?;
    let (scene, dir) = recorded_scene(&recording, rec)?;
    let p = &recording.particles;
    let seeded = (0..p.len())
        .map(|i| Seeded {
            position: frame.position[i],
            radius: p.radius[i],
            material: p.material[i] as usize,
            velocity: frame.velocity[i],
        })
        .collect();
    Ok((scene, seeded, frame, dir))
}

fn run_header(scene: &Scene, sim: &Simulation, threads: usize, resumed: Option<&Path>) -> RunHeader {
    let m = &sim.model;
    let mut meta = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        meta.insert(k.to_string(), v);
    };
    put("cemdem_version", env!("CARGO_PKG_VERSION").into());
    put("git_commit", env!("CEMDEM_GIT_COMMIT").into());
    put("scene_name", scene.name.clone());
    put("scene_file", scene.path.display().to_string());
    put("seed", scene.spec.seed.to_string());
    put("threads", threads.to_string());
    put("particles", sim.state.len().to_string());
    put("dt_s", format!("{:e}", m.dt));
    put("dt_stable_s", format!("{:e}", m.dt_stable));
    put("safety_factor", m.safety_factor.to_string());
    put("mass_scale", m.mass_scale.to_string());
    put("stokes_time_floor_s", m.stokes_time_floor.map_or("none".into(), |t| format!("{t:e}")));
    put(
        "critical_pair",
        format!("{} ({} = {:e} s)", m.critical.description, m.critical.scale, m.critical.collision_time),
    );
    put("dt_rule", m.dt_rule.clone());
    put(
        "damped_contact_limit",
        format!(
            "{:e} s, {} (damping ratio {:.4})",
            m.damped_limit.step, m.damped_limit.description, m.damped_limit.damping_ratio
        ),
    );
    put(
        "damped_cluster_limit",
        format!("{:e} s (a close-packed cluster of that contact)", m.damped_limit.cluster_step),
    );
    put("damping_velocity", format!("{:?}", m.damping_velocity));
    put(
        "damped_contact_restitution_at_dt",
        format!(
            "{:.5} (asked for {:.5})",
            m.damped_limit.restitution_at(m.dt, m.damping_velocity),
            m.damped_limit.restitution
        ),
    );
    put("stiffness_rule", format!("{:?}", m.rules.stiffness));
    put("damping_rule", format!("{:?}", m.rules.damping));
    put("gravity_m_per_s2", m.gravity.to_string());
    put("drag", m.drag.to_string());
    put("buoyancy", m.buoyancy.to_string());
    put("van_der_waals", m.terms.van_der_waals.to_string());
    put("double_layer", m.terms.double_layer.to_string());
    put("box_size_m", format!("{:?}", scene.box_size));
    put("periodic_sides", scene.spec.domain.periodic_sides.to_string());
    put("skin_m", format!("{:e}", scene.skin));
    put("fluid", format!("{:?}", m.fluid));
    put("debye_parameter_per_m", format!("{:e}", m.fluid.debye_parameter()));
    if let Some(t) = &m.tangential {
        put("tangential", format!("{t:?}"));
        if let Some((tau, who)) = &m.rotational_relaxation {
            put("rotational_relaxation_s", format!("{tau:e} ({who})"));
        }
    }
    if let Some(f) = m.strongest_contact_adhesion(&sim.particles()) {
        put(STRONGEST_ADHESION, format!("{f:e}"));
    }
    if let Some(r) = resumed {
        put("resumed_from", r.display().to_string());
    }
    for (i, mat) in m.materials.iter().enumerate() {
        put(&format!("material.{}", i + 1), format!("{mat:?}"));
        for (j, other) in m.materials.iter().enumerate().skip(i) {
            let p = m.pair(i, j);
            put(&format!("pair.{}-{}.hamaker_j", mat.name, other.name), format!("{:e}", p.hamaker));
            put(&format!("pair.{}-{}.cutoff_m", mat.name, other.name), format!("{:e}", m.cutoff(i, j)));
        }
    }
    let mut attachments = Vec::new();
    if let (Population::Placed(_), Some(start)) = (&scene.population, &scene.spec.start) {
        let csv = scene.path.parent().unwrap_or(Path::new(".")).join(&start.csv);
        if let Ok(data) = std::fs::read(&csv) {
            attachments.push((start.csv.clone(), data));
        }
    }
    let mut header = RunHeader::new(scene, sim.particles());
    header.attachments = attachments;
    header.metadata = meta;
    header
}

/// Opens the live Rerun stream the arguments ask for; returns the web server to keep alive.
fn start_live(
    args: &Args,
    header: &RunHeader,
    levels: usize,
    live: &mut Vec<Box<dyn Observer>>,
) -> Result<Option<Box<dyn std::any::Any>>> {
    let serve = args.serve.or(args.web.map(|_| 9876));
    let mut sinks = Vec::new();
    if args.spawn {
        sinks.push(Sink::Spawn);
    }
    if let Some(url) = &args.connect {
        sinks.push(Sink::Connect(url.clone()));
    }
    if let Some(port) = serve {
        sinks.push(Sink::Serve { bind: args.bind.clone(), port });
    }
    if let Some(p) = &args.rrd {
        sinks.push(Sink::Rrd(p.clone()));
    }
    if sinks.len() > 1 {
        bail!("choose one of --spawn, --connect, --serve/--web and --rrd");
    }
    let Some(sink) = sinks.pop() else {
        return Ok(None);
    };
    let rec = rerun_stream::open(&sink)?;
    let h = header;
    let run = ViewedRun::new(&h.scene_name, &h.particles, &h.material_names, h.box_size, &h.metadata, levels);
    live.push(Box::new(RerunStream::start(rec, run, LiveRate::new(args.live_rate)?)?));
    if let Sink::Serve { bind, port } = &sink {
        let host = if bind == "0.0.0.0" { "HOST".to_string() } else { bind.clone() };
        eprintln!("Rerun gRPC server: rerun --connect rerun+http://{host}:{port}/proxy");
        if let Some(web_port) = args.web {
            let grpc = format!("rerun+http://{host}:{port}/proxy");
            let server = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
                bind_ip: bind.clone(),
                web_port: web_port.into(),
                connect_to: vec![grpc.clone()],
                open_browser: false,
                ..Default::default()
            })
            .context("--web: cannot serve the web viewer")?;
            let encoded: String = grpc
                .bytes()
                .map(|b| {
                    if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
                        (b as char).to_string()
                    } else {
                        format!("%{b:02X}")
                    }
                })
                .collect();
            eprintln!("Rerun web viewer: http://{host}:{web_port}/?url={encoded}");
            return Ok(Some(Box::new(server)));
        }
    }
    Ok(None)
}
