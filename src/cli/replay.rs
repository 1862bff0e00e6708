//! `cemdem replay`: packing and structure recomputed from recorded frames alone.

use anyhow::{Result, bail};
use cemdem::analysis::report::{Options, Report, report};
use cemdem::record::reader;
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
    /// One JSON object per recording (an array for several).
    #[arg(long)]
    json: bool,
    /// The levels as CSV.
    #[arg(long, conflicts_with = "json")]
    csv: bool,
}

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
    let opts = Options { levels: args.levels, z_min: args.zmin.map(|z| z * 1e-6), z_max: args.zmax.map(|z| z * 1e-6) };
    let mut reports: Vec<(PathBuf, Report)> = Vec::new();
    for path in &args.recordings {
        let mut chosen = None;
        let rec = reader::read(path, |rec, frame| {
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
        let Some((index, frame)) = chosen else {
            bail!("{}: no frame matches (it holds {} frames)", path.display(), rec.frames);
        };
        reports
            .push((path.clone(), report(index, &frame, &rec.particles, rec.material_names.len(), rec.box_size, &opts)));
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
            for (k, l) in r.levels.iter().enumerate() {
                println!(
                    "  {:>2}  z {:>9.3} - {:>9.3} um  phi = {:.4}  ({} particles)",
                    k + 1,
                    l.z_min_m * 1e6,
                    l.z_max_m * 1e6,
                    l.packing_density,
                    l.particles
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
