//! `cemdem replay`: packing and structure recomputed from recorded frames alone.

use super::recorded_scene::recorded_scene;
use anyhow::{Context, Result, bail};
use cemdem::analysis::packing::{Footprint, Measure};
use cemdem::analysis::plot::{self, SeriesRow};
use cemdem::analysis::report::{Options, Report, levels_table, report};
use cemdem::frame::Frame;
use cemdem::model::Model;
use cemdem::record::reader::{self, Recording};
use cemdem::record::rerun_stream::{self, DEFAULT_CONNECT_URL, Sink};
use cemdem::record::rerun_view::{self, ViewedRun};
use rayon::prelude::*;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// One or more recordings.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Frame index, or `last`.
    #[arg(long, default_value = "last", conflicts_with = "time")]
    frame: String,
    /// The last frame at or before this simulated time [s].
    #[arg(long)]
    time: Option<f64>,
    /// Height levels.
    #[arg(long, default_value_t = 7)]
    levels: usize,
    /// Lower end of the profile [um]; default the floor.
    #[arg(long, allow_negative_numbers = true)]
    zmin: Option<f64>,
    /// Upper end of the profile [um]; default the top of the highest particle.
    #[arg(long)]
    zmax: Option<f64>,
    /// How a level's solid is counted: the exact volume of the spheres' union in it, or each
    /// sphere's whole volume in the level of its centre (MercuryDPM's coarse-graining with a
    /// bin kernel).
    #[arg(long, value_enum, default_value_t = Measure::Exact)]
    measure: Measure,
    /// One JSON object per recording (an array for several).
    #[arg(long)]
    json: bool,
    /// The levels as CSV.
    #[arg(long, conflicts_with = "json")]
    csv: bool,
    /// Analyse every n-th frame as a time series, in parallel.
    #[arg(long)]
    every: Option<u64>,
    /// Draw packing density against height for every recording (PNG).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// With --every: draw packing per level, coordination and kinetic energy against time (PNG).
    #[arg(long, requires = "every")]
    plot_series: Option<PathBuf>,
    /// Write the chosen frame as a start CSV (positions, radii, materials, velocities) that a
    /// scene's `[start] csv` loads: to start another run from a recorded bed. One recording.
    #[arg(long, value_name = "CSV", conflicts_with = "every")]
    export_start: Option<PathBuf>,
    /// Re-log the recording to a Rerun file, as a live run would.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Re-log to a new local Rerun viewer.
    #[arg(long)]
    spawn: bool,
    /// Re-log to a running Rerun viewer.
    #[arg(long, num_args = 0..=1, default_missing_value = DEFAULT_CONNECT_URL)]
    connect: Option<String>,
}

/// Frames analysed together when streaming a time series: memory stays at a few frames.
const BATCH: usize = 8;

enum Pick {
    Last,
    Index(u64),
    Time(f64),
}

pub fn main(args: Args) -> Result<ExitCode> {
    if args.levels == 0 {
        bail!("--levels must be >= 1");
    }
    let pick = match (args.time, args.frame.as_str()) {
        (Some(t), _) => Pick::Time(t),
        (None, "last") => Pick::Last,
        (None, s) => {
            Pick::Index(s.parse().map_err(|_| anyhow::anyhow!("--frame: expected a frame index or 'last', got '{s}'"))?)
        }
    };
    let opts = Options {
        levels: args.levels,
        z_min: args.zmin.map(|z| z * 1e-6),
        z_max: args.zmax.map(|z| z * 1e-6),
        measure: args.measure,
    };
    let sink = match (&args.rrd, args.spawn, &args.connect) {
        (Some(p), false, None) => Some(Sink::Rrd(p.clone())),
        (None, true, None) => Some(Sink::Spawn),
        (None, false, Some(url)) => Some(Sink::Connect(url.clone())),
        (None, false, None) => None,
        _ => bail!("choose one of --rrd, --spawn and --connect"),
    };
    if let Some(sink) = sink {
        return relog(&args, &sink, args.every.unwrap_or(1));
    }
    if let Some(every) = args.every {
        return series(&args, &opts, every.max(1));
    }
    let mut reports: Vec<(PathBuf, Report)> = Vec::new();
    for path in &args.recordings {
        let mut chosen = None;
        let (rec, lost) = reader::read_salvaging(path, |rec, frame| {
            let index = rec.frames - 1;
            let take = match pick {
                Pick::Last => true,
                Pick::Index(i) => i == index,
                Pick::Time(t) => frame.time <= t,
            };
            if take {
                chosen = Some((index, frame));
            }
            match pick {
                Pick::Index(i) if i == index => ControlFlow::Break(()),
                _ => ControlFlow::Continue(()),
            }
        })?;
        warn_lost(lost);
        let Some((index, frame)) = chosen else {
            bail!("{}: no frame matches (it holds {} frames)", path.display(), rec.frames);
        };
        if let Some(csv) = &args.export_start {
            if args.recordings.len() != 1 {
                bail!("--export-start takes one recording, got {}", args.recordings.len());
            }
            export_start(csv, &frame, &rec)?;
            eprintln!("wrote {} ({} particles, frame {index})", csv.display(), rec.particles.len());
            if !frame.angular_velocity.is_empty() {
                // A start file is positions and velocities: a frictional bed started from it
                // loses what holds it, and settles anew.
                eprintln!(
                    "note: a start CSV holds no spins and no contact histories (this frame's {} contacts \
                     and {} wall contacts have them): a run from it starts them at zero; `cemdem run --resume {}` \
                     continues with them",
                    frame.friction.len(),
                    frame.wall_histories.len(),
                    path.display()
                );
            }
        }
        // Only a bed with friction at its walls needs the scene's model (the walls' stiffness).
        let model = if frame.wall_histories.is_empty() { None } else { recorded_model(&rec, path) };
        let footprint = Footprint::of_run(rec.box_size, &rec.metadata);
        let r = report(index, &frame, &rec.particles, rec.material_names.len(), footprint, &opts, model.as_ref());
        reports.push((path.clone(), r));
    }
    if let Some(path) = &args.plot {
        let profiles: Vec<(String, _)> = reports.iter().map(|(p, r)| (label(p), r.levels.clone())).collect();
        plot::packing_profiles(path, &profiles)?;
        eprintln!("wrote {}", path.display());
    }
    if args.json {
        let values: Vec<serde_json::Value> = reports
            .iter()
            .map(|(p, r)| {
                let mut v = serde_json::to_value(r).expect("reports serialise");
                v["recording"] = p.display().to_string().into();
                v
            })
            .collect();
        let out = if values.len() == 1 { values[0].clone() } else { serde_json::Value::Array(values) };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else if args.csv {
        println!("recording,frame,sim_time_s,level,z_min_m,z_max_m,packing_density,particles");
        for (p, r) in &reports {
            for (k, l) in r.levels.iter().enumerate() {
                println!(
                    "{},{},{:e},{},{:e},{:e},{:.6},{}",
                    p.display(),
                    r.frame,
                    r.sim_time_s,
                    k + 1,
                    l.z_min_m,
                    l.z_max_m,
                    l.packing_density,
                    l.particles
                );
            }
        }
    } else {
        for (p, r) in &reports {
            println!(
                "{}: frame {} (step {}, t = {:.6e} s), {} particles",
                p.display(),
                r.frame,
                r.step,
                r.sim_time_s,
                r.particles
            );
            println!(
                "  mean coordination {:.3} ({:.3} without {} rattlers), {} contacts",
                r.mean_coordination,
                r.structure.mean_coordination_without_rattlers,
                r.structure.rattlers,
                r.structure.contacts
            );
            println!("  clusters {} (largest {})", r.clusters, r.structure.largest_cluster);
            if let Some(m) = &r.structure.friction {
                println!("{}", cemdem::analysis::structure::mobilisation_line(m, "  "));
            }
            if let Some(w) = &r.wall_support {
                println!("{}", w.line("  "));
            }
            print!("{}", levels_table(&r.levels, "  "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A frame as a start CSV, materials by name; never overwrites a file.
fn export_start(path: &std::path::Path, frame: &Frame, rec: &Recording) -> Result<()> {
    use std::io::Write;
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .with_context(|| format!("{}: cannot create it (an existing file is never overwritten)", path.display()))?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "x_m,y_m,z_m,radius_m,material,vx_m_per_s,vy_m_per_s,vz_m_per_s")?;
    for (i, (x, v)) in frame.position.iter().zip(&frame.velocity).enumerate() {
        let material = &rec.material_names[rec.particles.material[i] as usize];
        writeln!(
            out,
            "{:e},{:e},{:e},{:e},{material},{:e},{:e},{:e}",
            x[0], x[1], x[2], rec.particles.radius[i], v[0], v[1], v[2]
        )?;
    }
    out.flush()?;
    Ok(())
}

/// The model of the scene a recording ran, or `None` with a warning where it cannot be rebuilt
/// (a recording without its scene).
fn recorded_model(rec: &Recording, path: &std::path::Path) -> Option<Model> {
    let model = recorded_scene(rec, path).and_then(|(scene, _dir)| Ok(Model::new(&scene)?));
    model.map_err(|e| eprintln!("warning: {}: no wall support without the scene's model: {e:#}", path.display())).ok()
}

fn label(path: &std::path::Path) -> String {
    path.file_stem().map_or_else(|| path.display().to_string(), |s| s.to_string_lossy().into_owned())
}

fn analyse_batch(batch: &mut Vec<(u64, Frame)>, rec: &Recording, opts: &Options, out: &mut Vec<Report>) {
    let reports: Vec<Report> = batch
        .par_iter()
        .map(|(i, f)| {
            let footprint = Footprint::of_run(rec.box_size, &rec.metadata);
            report(*i, f, &rec.particles, rec.material_names.len(), footprint, opts, None)
        })
        .collect();
    out.extend(reports);
    batch.clear();
}

/// `--every n`: the analysis of every n-th frame, against simulated time.
fn series(args: &Args, opts: &Options, every: u64) -> Result<ExitCode> {
    let mut all = Vec::new();
    for path in &args.recordings {
        let mut reports = Vec::new();
        let mut batch = Vec::new();
        let (rec, lost) = reader::read_salvaging(path, |rec, frame| {
            let index = rec.frames - 1;
            if index % every == 0 {
                batch.push((index, frame));
                if batch.len() == BATCH {
                    analyse_batch(&mut batch, rec, opts, &mut reports);
                }
            }
            ControlFlow::Continue(())
        })?;
        warn_lost(lost);
        analyse_batch(&mut batch, &rec, opts, &mut reports);
        all.push((path.clone(), reports));
    }
    if let Some(out) = &args.plot_series {
        let (path, reports) = &all[0];
        let rows: Vec<SeriesRow> = reports
            .iter()
            .map(|r| SeriesRow {
                time: r.sim_time_s,
                kinetic_energy: r.kinetic_energy_j,
                mean_coordination: r.mean_coordination,
                packing: r.levels.iter().map(|l| l.packing_density).collect(),
            })
            .collect();
        plot::time_series(out, &label(path), &rows)?;
        eprintln!("wrote {}", out.display());
    }
    if let Some(out) = &args.plot {
        let profiles: Vec<(String, _)> =
            all.iter().filter_map(|(p, r)| r.last().map(|r| (label(p), r.levels.clone()))).collect();
        plot::packing_profiles(out, &profiles)?;
        eprintln!("wrote {}", out.display());
    }
    if args.csv {
        println!("recording,frame,sim_time_s,kinetic_energy_j,mean_coordination,clusters,level,packing_density");
        for (p, reports) in &all {
            for r in reports {
                for (k, l) in r.levels.iter().enumerate() {
                    println!(
                        "{},{},{:e},{:e},{:.4},{},{},{:.6}",
                        p.display(),
                        r.frame,
                        r.sim_time_s,
                        r.kinetic_energy_j,
                        r.mean_coordination,
                        r.clusters,
                        k + 1,
                        l.packing_density
                    );
                }
            }
        }
    } else if args.json {
        let out: Vec<_> =
            all.iter().map(|(p, r)| serde_json::json!({"recording": p.display().to_string(), "series": r})).collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&if out.len() == 1 { out[0].clone() } else { serde_json::Value::Array(out) })?
        );
    } else {
        for (p, reports) in &all {
            println!("{}: {} frames analysed", p.display(), reports.len());
            println!("  {:>14} {:>12} {:>8}  packing per level", "t [s]", "KE [J]", "Z");
            for r in reports {
                let phi: Vec<String> = r.levels.iter().map(|l| format!("{:.3}", l.packing_density)).collect();
                println!(
                    "  {:>14.6e} {:>12.4e} {:>8.3}  {}",
                    r.sim_time_s,
                    r.kinetic_energy_j,
                    r.mean_coordination,
                    phi.join(" ")
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Says on standard error what a recording that ends early lost; its frames are analysed.
fn warn_lost(lost: Option<String>) {
    if let Some(lost) = lost {
        eprintln!("warning: {lost}");
    }
}

/// Re-logs recordings to Rerun exactly as a live run logs them, with the analysis of each frame.
fn relog(args: &Args, sink: &Sink, every: u64) -> Result<ExitCode> {
    let rec_stream = rerun_stream::open(sink)?;
    for path in &args.recordings {
        let mut viewed: Option<ViewedRun> = None;
        let mut failure = None;
        let (_, lost) = reader::read_salvaging(path, |rec, frame| {
            if viewed.is_none() {
                let name = rec.metadata.get("scene_name").cloned().unwrap_or_else(|| path.display().to_string());
                let run = ViewedRun::new(
                    &name,
                    &rec.particles,
                    &rec.material_names,
                    rec.box_size,
                    &rec.metadata,
                    args.levels,
                );
                if let Err(e) = rerun_view::log_static(&rec_stream, &run) {
                    failure = Some(e);
                    return ControlFlow::Break(());
                }
                viewed = Some(run);
            }
            let Some(run) = &viewed else { return ControlFlow::Break(()) };
            if (rec.frames - 1) % every == 0 {
                let stats = run.stats(&frame);
                if let Err(e) = rerun_view::log_frame(&rec_stream, run, &frame, &stats) {
                    failure = Some(e);
                    return ControlFlow::Break(());
                }
            }
            ControlFlow::Continue(())
        })?;
        warn_lost(lost);
        if let Some(e) = failure {
            return Err(e);
        }
    }
    rec_stream
        .flush_with_timeout(std::time::Duration::from_secs(10))
        .map_err(|e| anyhow::anyhow!("flushing the Rerun stream: {e}"))?;
    Ok(ExitCode::SUCCESS)
}
