//! `cemdem forces`: the laws of one pair, as the engine evaluates them.

use anyhow::{Context, Result, bail};
use cemdem::model::Model;
use cemdem::physics::GapLaw;
use cemdem::physics::constants::{NM, UM};
use cemdem::physics::drag::stokes_coefficient;
use cemdem::physics::pair::SurfaceTerms;
use cemdem::physics::stability::{cluster_stable_step, max_stable_step, mean_restitution_at_step};
use cemdem::scene::Scene;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML).
    scene: PathBuf,
    /// The two materials, by name or 1-based index: A,B.
    #[arg(long, value_delimiter = ',', required = true)]
    pair: Vec<String>,
    /// The two radii [um]: R1,R2.
    #[arg(long, value_delimiter = ',', required = true, allow_hyphen_values = true)]
    radii: Vec<f64>,
    /// Surface gaps [nm]; negative is an overlap.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true,
          default_values_t = [-10.0, -1.0, 0.0, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0])]
    distances_nm: Vec<f64>,
    /// CSV for plotting.
    #[arg(long, conflicts_with = "json")]
    csv: bool,
    /// One JSON object.
    #[arg(long)]
    json: bool,
    /// Override a scene value, as `cemdem run --set` does (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

pub fn main(args: Args) -> Result<ExitCode> {
    let scene = Scene::load_with(&args.scene, &args.set)?;
    let model = Model::new(&scene)?;
    let material = |s: &str| {
        scene.material_index(s).with_context(|| {
            let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
            format!("--pair: unknown material '{s}'; the scene has {} (or 1..{})", names.join(", "), names.len())
        })
    };
    if args.pair.len() != 2 || args.radii.len() != 2 {
        bail!("--pair and --radii take two values each, as --pair clinker,limestone --radii 0.8,2.5");
    }
    let (mi, mj) = (material(&args.pair[0])?, material(&args.pair[1])?);
    let (r1, r2) = (args.radii[0] * UM, args.radii[1] * UM);
    if !(r1 > 0.0 && r2 > 0.0 && r1.is_finite() && r2.is_finite()) {
        bail!("--radii: both radii must be > 0 um, got {},{}", args.radii[0], args.radii[1]);
    }
    let pair = model.pair(mi, mj);
    let inter = model.contact(mi, mj, r1, r2)?;
    let bare = pair.surface_forces(r1, r2, SurfaceTerms::ALL);
    let (vdw, edl) = (bare.van_der_waals.unwrap(), bare.double_layer.unwrap());
    let tc = inter.contact.collision_time(inter.effective_mass);
    let cutoff = inter.adhesion.map_or(0.0, |l| l.cutoff);
    let finite = |v: f64| if v.is_finite() { Some(v) } else { None };
    let rows: Vec<(f64, Option<f64>, f64, f64)> = args
        .distances_nm
        .iter()
        .map(|&d_nm| {
            let d = d_nm * NM;
            (d, finite(vdw.attraction(d)), edl.force(d), inter.adhesion.map_or(0.0, |l| l.adhesion(d)))
        })
        .collect();
    let names = [&model.materials[mi].name, &model.materials[mj].name];
    // Each particle's own Stokes time and the one the integrator's inertia gives it.
    let stokes = |m: usize, r: f64| {
        let beta = stokes_coefficient(model.fluid.viscosity, r);
        (model.mass(m, r) / beta, model.inertial_mass(m, r) / beta)
    };
    let taus = [stokes(mi, r1), stokes(mj, r2)];
    let wall = model.wall_adhesion(mi, r1);
    if args.json {
        let out = json!({
            "pair": names,
            "radii_m": [r1, r2],
            "hamaker_j": pair.hamaker,
            "kappa_per_m": pair.kappa,
            "stiffness_n_per_m": inter.contact.stiffness,
            "damping_kg_per_s": inter.contact.damping,
            "collision_time_s": tc,
            "dt_stable_s": inter.time_scale(model.approach_speed) / model.safety_factor,
            "cutoff_m": cutoff,
            "stokes_time_s": [taus[0].0, taus[1].0],
            "inertial_stokes_time_s": [taus[0].1, taus[1].1],
            "wall_adhesion_in_contact_n": wall.map(|l| l.in_contact()),
            "wall_cutoff_m": wall.map(|l| l.cutoff),
            "rows": rows.iter().map(|(d, fv, fe, fa)| json!({"d_m": d, "f_vdw_n": fv, "f_edl_n": fe, "f_adh_n": fa})).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else if args.csv {
        println!("d_m,f_vdw_n,f_edl_n,f_adh_n");
        for (d, fv, fe, fa) in &rows {
            println!("{d:e},{},{fe:e},{fa:e}", fv.map_or("nan".into(), |v| format!("{v:e}")));
        }
    } else {
        println!("pair            {} - {}", names[0], names[1]);
        println!("radii           {:.4} um, {:.4} um (contact radii R/10 for surface forces, Eq 11)", r1 / UM, r2 / UM);
        println!("Hamaker A       {:.4e} J (Eq 3)", pair.hamaker);
        println!("Debye kappa     {:.4e} 1/m (Debye length {:.4} nm)", pair.kappa, 1e9 / pair.kappa);
        println!("stiffness k     {:.4e} N/m", inter.contact.stiffness);
        println!("damping gamma   {:.4e} kg/s", inter.contact.damping);
        println!("m_eff           {:.4e} kg", inter.effective_mass);
        println!("collision t_c   {:.4e} s (Eq 24)", tc);
        println!(
            "Stokes time     {:.4e} s, {:.4e} s (m / 6 pi eta R; the integrator's inertia gives {:.4e} s, {:.4e} s)",
            taus[0].0, taus[1].0, taus[0].1, taus[1].1
        );
        if let Some((gap, k, tw)) = inter.well() {
            println!("well outside    at {:.4} nm, k = {k:.4e} N/m, half period {tw:.4e} s", gap / NM);
        }
        if let Some(w) = inter.wall(model.approach_speed) {
            println!(
                "steepest wall   at {:.4} nm, k = {:.4e} N/m, time scale {:.4e} s ({:.2} radians per step at c = 10: approaches up to {:.3e} m/s)",
                w.gap / NM,
                w.stiffness,
                w.time_scale,
                w.radians,
                model.approach_speed
            );
        }
        println!(
            "dt stable       {:.4e} s (shortest time scale / c, c = {})",
            inter.time_scale(model.approach_speed) / model.safety_factor,
            model.safety_factor
        );
        let (omega0, zeta) = inter.contact.frequency_and_damping_ratio(inter.effective_mass);
        let prediction = model.damping_velocity.prediction();
        println!(
            "dt integrator   {:.4e} s (stability limit of the damped contact, damping ratio {zeta:.4}: no c applies)",
            max_stable_step(omega0, zeta, prediction)
        );
        println!(
            "dt cluster      {:.4e} s (the same for the highest mode of a close-packed cluster of such contacts)",
            cluster_stable_step(omega0, zeta, prediction)
        );
        println!(
            "restitution     {:.5} (Eq 27); the integrator gives {:.5} at dt = {:.4e} s",
            inter.contact.restitution(inter.effective_mass),
            mean_restitution_at_step(omega0 * model.dt, zeta, prediction),
            model.dt
        );
        println!("scene dt        {:.4e} s, set by {}", model.dt, model.dt_rule);
        println!("adhesion cutoff {:.4} nm", cutoff / NM);
        println!("F_adh in contact {:.4e} N", inter.adhesion.map_or(0.0, |l| l.in_contact()));
        if let Some(law) = wall {
            println!(
                "walls attract   the {} particle ({} walls, sphere-plane Eq 5 and 8): F_adh {:.4e} N in contact, cutoff {:.4} nm, contact stiffness {:.4e} N/m",
                names[0],
                model.materials[model.wall_material.expect("walls that attract have a material")].name,
                law.in_contact(),
                law.cutoff / NM,
                model.wall_contact(mi, r1)?.stiffness
            );
        }
        if let Some(law) = &model.tangential {
            print_tangential(&model, law, &inter, (mi, r1), (mj, r2));
        }
        println!();
        println!("{:>12} {:>14} {:>14} {:>14}", "d [nm]", "F_vdW [N]", "F_EDL [N]", "F_adh [N]");
        for (d, fv, fe, fa) in &rows {
            let fv = fv.map_or("undefined".into(), |v| format!("{v:.5e}"));
            println!("{:>12.4} {fv:>14} {fe:>14.5e} {fa:>14.5e}", d / NM);
        }
        println!();
        println!("F_vdW attraction and F_EDL repulsion positive: the bare laws (Eq 6, 8 with Eq 9-11);");
        println!("F_adh: the force applied (held at its d = 0 value in overlap, shifted to zero at the cutoff).");
    }
    Ok(ExitCode::SUCCESS)
}

/// The tangential mechanics of the pair and the scene's step bounds from them.
fn print_tangential(
    model: &Model,
    law: &cemdem::physics::friction::TangentialLaw,
    inter: &cemdem::model::Interaction,
    (mi, r1): (usize, f64),
    (mj, r2): (usize, f64),
) {
    use cemdem::physics::friction::effective_radius;
    let (p, w) = (&law.particles, &law.walls);
    let r_eff = effective_radius(r1, r2);
    let res = law.resistances(p, inter.contact.stiffness, inter.contact.damping, r_eff);
    println!(
        "friction        mu_s {}, mu_r {}, mu_t {} (walls {}, {}, {}); rotational drag {}",
        p.sliding, p.rolling, p.twisting, w.sliding, w.rolling, w.twisting, law.rotational_drag
    );
    println!(
        "sliding         k_t {:.4e} N/m, gamma_t {:.4e} kg/s, limit mu_s F_c",
        res.sliding.stiffness, res.sliding.damping
    );
    println!(
        "rolling         k_r {:.4e} N/m, gamma_r {:.4e} kg/s at R_eff = {:.4} um, limit mu_r F_c R_eff",
        res.rolling.stiffness,
        res.rolling.damping,
        r_eff / UM
    );
    println!(
        "twisting        k {:.4e} N m/rad, gamma {:.4e} N m s/rad, limit mu_t F_c R_eff",
        res.twisting.stiffness, res.twisting.damping
    );
    let inertia = 1.0 / (1.0 / model.inertia(mi, r1) + 1.0 / model.inertia(mj, r2));
    let prediction = model.damping_velocity.prediction();
    for (mode, spring, mass) in
        cemdem::model::tangential_oscillators(law, p, &inter.contact, inter.effective_mass, inertia, r_eff)
    {
        let (omega0, zeta) = spring.frequency_and_damping_ratio(mass);
        println!(
            "{mode} mode   half period {:.4e} s, damping ratio {zeta:.4}, dt integrator {:.4e} s",
            spring.collision_time(mass),
            max_stable_step(omega0, zeta, prediction)
        );
    }
    if let Some((limit, who)) = model.rotation_drag_limit() {
        println!("rotational drag dt below {limit:.4e} s (its flip limit; the {who})");
    }
    println!(
        "scene dt        {:.4e} s; shortest time scale: {} ({:.4e} s); integrator limit {:.4e} s ({})",
        model.dt,
        model.critical.description,
        model.critical.collision_time,
        model.damped_limit.step,
        model.damped_limit.description
    );
}
