//! The dimensionless numbers that say which terms of the model matter for a scene's particles:
//! adhesion against weight (Bond), inertia against drag (Stokes), settling against Brownian
//! motion (Peclet), and the adhesion number of the adhesive-packing literature.

use crate::model::Model;
use crate::physics::constants::BOLTZMANN;
use crate::physics::drag::stokes_coefficient;
use serde::Serialize;
use std::f64::consts::PI;

/// The regime of one particle of a scene, alone in the fluid and against one like it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Regime {
    pub material: String,
    /// [m]
    pub radius_m: f64,
    /// Weight less buoyancy where the scene applies it [N].
    pub weight_n: f64,
    /// Adhesion held in contact with a like particle, F_adh(0) (Eq 12) [N]; 0 without adhesion.
    pub adhesion_n: f64,
    /// Bond number F_adh(0) / weight [-].
    pub bond: f64,
    /// Terminal settling speed weight / (6 pi eta R) [m/s].
    pub settling_speed_m_per_s: f64,
    /// Stokes relaxation time of the true mass, m / (6 pi eta R) [s].
    pub stokes_time_s: f64,
    /// Stokes number: Stokes time times settling speed over radius [-].
    pub stokes: f64,
    /// Peclet number: settling speed times radius over the Stokes-Einstein diffusivity
    /// kT / (6 pi eta R) [-].
    pub peclet: f64,
    /// Adhesion number omega / (rho v^2 R) of Liu et al. (Soft Matter 2015; Eq 1 there) with the
    /// settling speed v and the surface energy omega = F_adh(0) / (pi R) that the
    /// Derjaguin-Muller-Toporov pull-off force 2 pi omega R_eff of two like spheres gives [-].
    pub adhesion_number: f64,
}

/// The regime of a particle of material `m` and radius `r` [m] in `model`'s fluid.
pub fn regime(model: &Model, m: usize, r: f64) -> Regime {
    let mass = model.mass(m, r);
    let weight = -model.body_force(m, r);
    let g = if model.gravity > 0.0 { model.gravity } else { 9.81 };
    // Without gravity the numbers are those of the weight the particle would have.
    let weight = if weight > 0.0 { weight } else { mass * g };
    let adhesion = model.contact(m, m, r, r).ok().and_then(|c| c.adhesion).map_or(0.0, |a| a.in_contact());
    let beta = stokes_coefficient(model.fluid.viscosity, r);
    let v = weight / beta;
    let tau = mass / beta;
    let diffusivity = BOLTZMANN * model.fluid.temperature / beta;
    let omega = adhesion / (PI * r);
    Regime {
        material: model.materials[m].name.clone(),
        radius_m: r,
        weight_n: weight,
        adhesion_n: adhesion,
        bond: adhesion / weight,
        settling_speed_m_per_s: v,
        stokes_time_s: tau,
        stokes: tau * v / r,
        peclet: v * r / diffusivity,
        adhesion_number: omega / (model.materials[m].density * v * v * r),
    }
}

/// What the numbers say about the terms of the model, one sentence each, for the scene's finest
/// and coarsest particles.
pub fn verdicts(model: &Model, finest: &Regime, coarsest: &Regime) -> Vec<String> {
    let mut out = Vec::new();
    let terms = model.terms.any();
    out.push(if !terms {
        "adhesion: off in this scene".to_string()
    } else if coarsest.bond > 10.0 {
        format!(
            "adhesion: dominates the weight of every particle (Bond {:.2e} for the coarsest): the packing is set by the adhesive network",
            coarsest.bond
        )
    } else if finest.bond > 10.0 {
        format!(
            "adhesion: dominates the fines' weight (Bond {:.2e}) and not the coarsest particles' ({:.2}): both shape the bed",
            finest.bond, coarsest.bond
        )
    } else if finest.bond < 0.1 {
        format!("adhesion: negligible against the weight (Bond at most {:.2e}): it could be switched off", finest.bond)
    } else {
        format!("adhesion: comparable to the weight (Bond {:.2} to {:.2})", coarsest.bond, finest.bond)
    });
    let st = finest.stokes.max(coarsest.stokes);
    out.push(if st < 0.01 {
        format!(
            "inertia: negligible, the particles are overdamped (largest Stokes number {st:.1e}): the Stokes time floor and the mass scale (time.*) trade it for speed, at the errors BENCHMARKS.md measures"
        )
    } else {
        format!("inertia: matters (largest Stokes number {st:.2}): keep the true masses")
    });
    let pe = finest.peclet.min(coarsest.peclet);
    out.push(if pe > 100.0 {
        format!("Brownian motion: negligible (smallest Peclet number {pe:.1e}); cemdem does not model it")
    } else if pe > 1.0 {
        format!(
            "Brownian motion: weak (smallest Peclet number {pe:.1}: the finest settle {pe:.0} times faster than they diffuse over their radius); cemdem does not model it, and the adhesive energy at contact, far above kT, holds them once they touch"
        )
    } else {
        format!("Brownian motion: dominates the finest particles' settling (Peclet number {pe:.2}) and cemdem does not model it: their results are not to be trusted")
    });
    let ratio = model.fluid.density / model.materials.iter().map(|m| m.density).fold(f64::INFINITY, f64::min);
    out.push(format!(
        "buoyancy: {} (it takes {:.0} % of the lightest material's weight)",
        if model.buoyancy { "on" } else { "off" },
        100.0 * ratio
    ));
    out.push(walls(model, coarsest));
    if model.drag {
        out.push("drag: on; it sets every settling speed above".to_string());
    } else {
        out.push(
            "drag: off, so the particles are not overdamped: the settling speeds above are those drag would give"
                .to_string(),
        );
    }
    out
}

/// Whether the walls attract, and how hard against the coarsest particle's weight.
fn walls(model: &Model, coarsest: &Regime) -> String {
    let Some(w) = model.wall_material else {
        return if model.terms.any() {
            "walls: do not attract the particles, and an adhesive bed parts from them (README, \"The adhesive bed and the walls\"); walls.material makes them attract".to_string()
        } else {
            "walls: do not attract the particles".to_string()
        };
    };
    let m = model.materials.iter().position(|x| x.name == coarsest.material).expect("the coarsest's material");
    match model.wall_adhesion(m, coarsest.radius_m) {
        Some(law) => format!(
            "walls: of {}, attract the particles (sphere-plane Eq 5 and 8), the coarsest with {:.2e} N in contact, {:.2e} times its weight",
            model.materials[w].name,
            law.in_contact(),
            law.in_contact() / coarsest.weight_n
        ),
        None => format!("walls: of {}, but no surface force is on, so they do not attract", model.materials[w].name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use approx::assert_relative_eq;

    /// A 0.8 um clinker grain in the paper scene, against the closed forms: settling speed
    /// 2 rho g R^2 / (9 eta) (no buoyancy), Stokes time 2 rho R^2 / (9 eta), Peclet v R 6 pi
    /// eta R / kT; and its Bond number from the adhesion in contact and the weight.
    #[test]
    fn the_numbers_of_a_fine_clinker_grain_match_their_closed_forms() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml"));
        let model = Model::new(&Scene::load(path).unwrap()).unwrap();
        let (r, rho, eta) = (0.8e-6, 3267.0, 1e-3);
        let g = model.gravity;
        let reg = regime(&model, 0, r);
        let v = 2.0 * rho * g * r * r / (9.0 * eta);
        assert_relative_eq!(reg.settling_speed_m_per_s, v, max_relative = 1e-12);
        assert_relative_eq!(reg.stokes_time_s, 2.0 * rho * r * r / (9.0 * eta), max_relative = 1e-12);
        assert_relative_eq!(reg.stokes, 2.0 * rho * r * v / (9.0 * eta), max_relative = 1e-12);
        let kt = BOLTZMANN * 293.15;
        assert_relative_eq!(reg.peclet, v * r * 6.0 * PI * eta * r / kt, max_relative = 1e-12);
        let weight = 4.0 / 3.0 * PI * r.powi(3) * rho * g;
        let adhesion = model.contact(0, 0, r, r).unwrap().adhesion.unwrap().in_contact();
        assert_relative_eq!(reg.bond, adhesion / weight, max_relative = 1e-12);
        // PHYSICS.md item 18: F_adh(0) is about 2.3e5 times such a grain's weight.
        assert!((1e5..1e6).contains(&reg.bond), "{}", reg.bond);
        assert!(reg.stokes < 1e-3 && reg.peclet > 10.0, "{reg:?}");
    }

    /// The walls' verdict says whether they attract and, where they do, by how much against the
    /// coarsest particle's weight: the sphere-plane adhesion in contact over that weight.
    #[test]
    fn the_walls_verdict_says_whether_they_attract_and_how_hard() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml"));
        let line = |overrides: &[String]| {
            let model = Model::new(&Scene::load_with(path, overrides).unwrap()).unwrap();
            let coarsest = regime(&model, 0, 7.5e-6);
            (walls(&model, &coarsest), model, coarsest)
        };
        assert!(line(&[]).0.starts_with("walls: do not attract"));
        let (text, model, coarsest) = line(&["walls.material=\"quartz\"".to_string()]);
        let pull = model.wall_adhesion(0, 7.5e-6).unwrap().in_contact();
        assert!(text.contains(&format!("{:.2e} times its weight", pull / coarsest.weight_n)), "{text}");
        assert!(text.starts_with("walls: of quartz, attract") && pull > 2.0 * coarsest.adhesion_n, "{text}");
    }
}
