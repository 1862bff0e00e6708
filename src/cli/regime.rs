//! `cemdem regime`: the dimensionless numbers of a scene's finest, median and coarsest
//! particles, and which terms of the model they say matter.

use anyhow::Result;
use cemdem::analysis::regime::{Regime, regime, verdicts};
use cemdem::model::Model;
use cemdem::scene::Scene;
use cemdem::scene::insertion::insert;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Override a scene value, as `cemdem run --set` does (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// One JSON object.
    #[arg(long)]
    json: bool,
}

pub fn main(args: Args) -> Result<ExitCode> {
    let scene = Scene::load_with(&args.scene, &args.set)?;
    let model = Model::new(&scene)?;
    // The particles the scene inserts (or reads), by radius.
    let mut particles: Vec<(f64, usize)> = insert(&scene)?.iter().map(|p| (p.radius, p.material)).collect();
    particles.sort_by(|a, b| a.0.total_cmp(&b.0));
    let pick = |q: f64| particles[((particles.len() - 1) as f64 * q).round() as usize];
    let rows: Vec<(&str, Regime)> = [("finest", pick(0.0)), ("median", pick(0.5)), ("coarsest", pick(1.0))]
        .into_iter()
        .map(|(name, (r, m))| (name, regime(&model, m, r)))
        .collect();
    let notes = verdicts(&model, &rows[0].1, &rows[2].1);
    if args.json {
        let out = json!({
            "scene": scene.name,
            "particles": rows.iter().map(|(n, r)| json!({"which": n, "regime": r})).collect::<Vec<_>>(),
            "verdicts": notes,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("regime of {} ({} particles)", scene.name, particles.len());
    println!(
        "{:<9} {:<10} {:>9} {:>11} {:>11} {:>10} {:>11} {:>10} {:>10} {:>11}",
        "particle",
        "material",
        "R [um]",
        "weight [N]",
        "F_adh(0)[N]",
        "Bond",
        "v_s [m/s]",
        "Stokes",
        "Peclet",
        "adhesion #"
    );
    for (name, r) in &rows {
        println!(
            "{name:<9} {:<10} {:>9.3} {:>11.3e} {:>11.3e} {:>10.3e} {:>11.3e} {:>10.2e} {:>10.2e} {:>11.2e}",
            r.material,
            r.radius_m * 1e6,
            r.weight_n,
            r.adhesion_n,
            r.bond,
            r.settling_speed_m_per_s,
            r.stokes,
            r.peclet,
            r.adhesion_number
        );
    }
    println!();
    for n in &notes {
        println!("- {n}");
    }
    Ok(ExitCode::SUCCESS)
}
