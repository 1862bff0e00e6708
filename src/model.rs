//! A scene's physics resolved into numbers: the pair table (Hamaker constant, Debye
//! parameter, adhesion cutoff per pair of materials), the contact rules and the time step
//! taken over every pair of materials and sizes the scene can produce (Eq 28).
//!
//! Eq 28 looks at the contact spring only. Where the double layer makes a repulsive barrier,
//! a pair can also rest just outside contact, in the well at the barrier's outer edge, whose
//! stiffness exceeds the contact's; the step is then also bounded by that well's half period
//! pi sqrt(m_eff / k_well), divided by the same safety factor. Without this bound the
//! quick scene's pairs oscillate unstably in the well and the run blows up.

use crate::physics::GapLaw;
use crate::physics::adhesion::{Adhesion, SurfaceForces, cutoff_gap, secondary_minimum, steepest_wall};
use crate::physics::contact::{SpringDashpot, effective_mass};
use crate::physics::drag::stokes_coefficient;
use crate::physics::friction::{
    Coefficients, TangentialLaw, effective_radius, rotational_drag_coefficient, sphere_inertia,
};
use crate::physics::material::{Fluid, Material};
use crate::physics::pair::{ContactRules, DampingRule, MaterialPair, NoStiffness, StiffnessRule, SurfaceTerms};
use crate::physics::stability::{cluster_stable_step, max_stable_step, mean_restitution_at_step};
use crate::physics::van_der_waals::{SpherePlane, VanDerWaals};
use crate::scene::schema::DampingVelocity;
use crate::scene::{CutoffRule, Scene};
use std::f64::consts::PI;

/// Gravity used to scale the adhesion cutoff tolerance when gravity is off [m/s^2].
const STANDARD_GRAVITY: f64 = 9.81;
/// Radii sampled per material between its bounds when scanning pairs for dt and cutoff.
const RADIUS_SAMPLES: usize = 9;
/// The wall's time scale over sqrt(m_eff / k_wall) for a pair too slow to cross it within a
/// step, which c divides like t_c: at c = 10 a step is one radian of the wall's oscillation
/// sqrt(k_wall / m_eff). A pair meets a wall (the double layer's repulsion as it climbs
/// towards contact) for a fraction of a period, where it dwells in a well or a contact for
/// many (a well's half period at c = 10 is 0.31 radians per step). Velocity Verlet bouncing
/// off an exponential wall gains 0.2 % of its energy at most (over entrance phases) at one
/// radian per step, 6 % at 1.4 and 50 % at 1.8 (`physics::stability`'s test
/// `verlet_bounces_off_an_exponential_wall_within_two_tenths_of_a_percent_at_one_radian_per_step`),
/// which the fuzz campaign found as two double-layer-only particles rebounding with 1.51
/// times their kinetic energy (BENCHMARKS.md, "Reliability").
pub const WALL_TIME_SCALE: f64 = 10.0;
/// The wall's time scale over sqrt(m_eff / k_wall) for a pair fast enough to cross it within
/// a step: a third of a radian per step at c = 10. A pair crossing a barrier that rises by E_b
/// over a Debye length 1 / kappa, with just the speed to pass its top, sqrt(2 E_b / m_eff),
/// moves sqrt(2) omega dt Debye lengths per step there (omega = sqrt(kappa F_EDL(0) / m_eff),
/// the wall's frequency), so the error of a crossing is set by the radians per step alone.
/// Velocity Verlet over a sech^2 barrier changes the energy by up to 25 % at one radian per
/// step, 1.8 % at half a radian and 0.04 % at a third (`physics::stability`'s test
/// `verlet_crosses_a_barrier_within_a_tenth_of_a_percent_at_a_third_of_a_radian_per_step`);
/// issue 25's pair repulsive at contact (`configs/hard/repulsive-at-contact.toml`, psi = 0.2
/// V), at 1-50 cm/s each and four entrance phases, leaves with up to 1.19 times its kinetic
/// energy at one radian, 1.014 at half a radian and 1.001 at a third (`bench/wall-crossing.py`,
/// BENCHMARKS.md "Reliability").
pub const CROSSING_WALL_TIME_SCALE: f64 = 10.0 / 3.0;
/// The wall's time scale times kappa v for a pair approaching at v [-]: at c = 10 a step that
/// moves the pair sqrt(2) / 3 of a Debye length, the third of a radian of
/// [`CROSSING_WALL_TIME_SCALE`] for a pair at the barrier's top speed sqrt(2) omega / kappa,
/// and longer steps for slower pairs, down to [`WALL_TIME_SCALE`]'s radian for a pair at a
/// third of that speed, which the barrier turns back well inside its steepest part.
pub const CROSSING_DEBYE_LENGTHS: f64 = 10.0 * std::f64::consts::SQRT_2 / 3.0;
/// Largest difference between the restitution the integrator gives the stiffest contact and
/// the one asked for before a run warns [-].
pub const REBOUND_TOLERANCE: f64 = 0.05;
/// Farthest gap searched for the cutoff [m].
const MAX_CUTOFF: f64 = 5e-6;

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    // `reason`, not `source`: as an error source its sentence would be printed twice, once
    // here and once more by the error chain.
    #[error("{file}: contact.stiffness_n_per_m: {reason}")]
    Stiffness { file: String, reason: NoStiffness },
    #[error(
        "{file}: time.dt_s = {dt:e} s exceeds the stable limit {limit:e} s ({scale} = {tc:e} s of {pair} / safety factor {c}); lower dt_s or set time.allow_unstable_dt = true"
    )]
    UnstableDt { file: String, dt: f64, limit: f64, tc: f64, scale: &'static str, pair: String, c: f64 },
    #[error(
        "{file}: {key}: dt = {dt:e} s exceeds {limit:e} s, the integrator's stability limit for the damped contact of {pair} (damping ratio {zeta:.3}); dt = t_c / c needs c >= {c_min:.3} there: raise time.safety_factor or lower time.dt_s"
    )]
    DampedContactUnstable { file: String, key: String, dt: f64, limit: f64, pair: String, zeta: f64, c_min: f64 },
    #[error(
        "{file}: time.dt_s = {dt:e} s exceeds {limit:e} s, where the rotational Stokes drag of the {who} flips sign every step and grows; lower time.dt_s, raise the inertia (time.stokes_time_floor_s) or set forces.rotational_drag = false"
    )]
    RotationalDragUnstable { file: String, dt: f64, limit: f64, who: String },
}

/// The damped contact with the smallest stable step of the integrator: the stiffest for its
/// mass, so, with one restitution for every contact, also the one whose restitution the time
/// step distorts most.
#[derive(Debug, Clone, PartialEq)]
pub struct DampedLimit {
    pub description: String,
    /// Largest stable dt [s] (physics::stability::max_stable_step).
    pub step: f64,
    /// Largest stable dt of the highest mode of a close-packed cluster of such contacts [s]
    /// (physics::stability::cluster_stable_step).
    pub cluster_step: f64,
    /// Natural frequency sqrt(k / m_eff) [1/s].
    pub omega0: f64,
    pub damping_ratio: f64,
    pub collision_time: f64,
    /// The restitution the contact law asks for (Eq 27) [-].
    pub restitution: f64,
}

impl DampedLimit {
    /// The restitution the integrator gives this contact at `dt` [s], averaged over entrance
    /// phases (physics::stability::restitution_at_step), the damping seeing `velocity`.
    pub fn restitution_at(&self, dt: f64, velocity: DampingVelocity) -> f64 {
        mean_restitution_at_step(self.omega0 * dt, self.damping_ratio, velocity.prediction())
    }

    fn offer(
        &mut self,
        description: impl FnOnce() -> String,
        contact: &SpringDashpot,
        m_eff: f64,
        velocity: DampingVelocity,
    ) {
        let (omega0, zeta) = contact.frequency_and_damping_ratio(m_eff);
        let step = max_stable_step(omega0, zeta, velocity.prediction());
        if step < self.step {
            *self = DampedLimit {
                description: description(),
                step,
                cluster_step: cluster_stable_step(omega0, zeta, velocity.prediction()),
                omega0,
                damping_ratio: zeta,
                collision_time: contact.collision_time(m_eff),
                restitution: contact.restitution(m_eff),
            };
        }
    }
}

/// The double layer's steepest wall between contact and cutoff, as the time step sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// Where it is steepest [m].
    pub gap: f64,
    /// Its stiffness there, dF_adh/dd [N/m].
    pub stiffness: f64,
    /// The time scale Eq 28's c divides, as it does t_c [s].
    pub time_scale: f64,
    /// Radians of the wall's oscillation sqrt(k / m_eff) per step at c = 10 [-].
    pub radians: f64,
}

/// The interaction of one pair of particles, or of a particle and a wall that attracts it
/// (`Interaction<SpherePlane>`, the effective mass the particle's own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interaction<V = VanDerWaals> {
    pub adhesion: Option<Adhesion<V>>,
    pub contact: SpringDashpot,
    pub effective_mass: f64,
}

impl<V: GapLaw + Copy> Interaction<V> {
    /// The stiffest well outside contact, if the double layer makes one: (gap [m], stiffness
    /// [N/m], half period pi sqrt(m_eff / k) [s]).
    pub fn well(&self) -> Option<(f64, f64, f64)> {
        let (gap, k) = self.adhesion.and_then(|a| secondary_minimum(&a.bare, a.cutoff))?;
        Some((gap, k, PI * (self.effective_mass / k).sqrt()))
    }

    /// The steepest wall between contact and cutoff, if the double layer makes one, for a pair
    /// approaching at up to `approach` [m/s]. Its time scale is [`WALL_TIME_SCALE`]
    /// sqrt(m_eff / k) for a pair too slow to cross the wall within a step,
    /// [`CROSSING_WALL_TIME_SCALE`] sqrt(m_eff / k) for one fast enough, and in between
    /// [`CROSSING_DEBYE_LENGTHS`] / (kappa v).
    pub fn wall(&self, approach: f64) -> Option<Wall> {
        let law = self.adhesion?;
        let kappa = law.bare.double_layer?.kappa;
        let (gap, stiffness) = steepest_wall(&law.bare, law.cutoff)?;
        let period = (self.effective_mass / stiffness).sqrt();
        let crossing = CROSSING_DEBYE_LENGTHS / (kappa * approach);
        let time_scale = crossing.clamp(CROSSING_WALL_TIME_SCALE * period, WALL_TIME_SCALE * period);
        Some(Wall { gap, stiffness, time_scale, radians: time_scale / (WALL_TIME_SCALE * period) })
    }

    /// The shortest time scale of the pair approaching at up to `approach` [m/s] [s]: the
    /// collision time (Eq 24), the well's half period or the wall's time scale.
    pub fn time_scale(&self, approach: f64) -> f64 {
        let tc = self.contact.collision_time(self.effective_mass);
        let tc = self.well().map_or(tc, |w| tc.min(w.2));
        self.wall(approach).map_or(tc, |w| tc.min(w.time_scale))
    }
}

/// The pair that sets the time step.
#[derive(Debug, Clone, PartialEq)]
pub struct CriticalPair {
    pub description: String,
    /// The shortest time scale, which c divides [s].
    pub collision_time: f64,
    /// What that time scale is: "t_c" (Eq 24, of a contact or a tangential mode), "the well's
    /// half period", "the wall's time scale" or "the rotational drag's time scale".
    pub scale: &'static str,
}

#[derive(Debug, Clone)]
pub struct Model {
    pub materials: Vec<Material>,
    pub fluid: Fluid,
    pub terms: SurfaceTerms,
    pub rules: ContactRules,
    /// Gravitational acceleration along -z [m/s^2]; zero when off.
    pub gravity: f64,
    pub drag: bool,
    pub buoyancy: bool,
    pairs: Vec<MaterialPair>,
    /// Adhesion cutoff gap per pair of materials [m]; zero when adhesion is off.
    cutoffs: Vec<f64>,
    /// The walls' material where they attract the particles (`walls.material`).
    pub wall_material: Option<usize>,
    /// Adhesion cutoff gap of each material with the walls [m]; zero when they do not attract.
    wall_cutoffs: Vec<f64>,
    pub safety_factor: f64,
    /// Factor on every particle's inertia (not its weight): `time.mass_scale`.
    pub mass_scale: f64,
    /// Least Stokes relaxation time the inertia is raised to [s]: `time.stokes_time_floor_s`.
    pub stokes_time_floor: Option<f64>,
    /// The velocity the damping and the drag see: `time.damping_velocity`.
    pub damping_velocity: DampingVelocity,
    /// min t_c / c over the scene's pairs and walls [s].
    pub dt_stable: f64,
    pub critical: CriticalPair,
    /// The contact that bounds dt through the integrator's stability, whatever c.
    pub damped_limit: DampedLimit,
    /// The fastest approach of two particles that the start file's velocities and gravity
    /// give, the adhesion's own pull aside [m/s]: what decides whether a pair can cross the
    /// double layer's wall within a step (`Interaction::wall`).
    pub approach_speed: f64,
    /// The time step used [s].
    pub dt: f64,
    /// What set `dt`: the explicit `time.dt_s`, Eq 28's t_c / c of the critical pair, or the
    /// close-packed cluster bound that caps the automatic step.
    pub dt_rule: String,
    /// Tangential mechanics, where the scene has any.
    pub tangential: Option<TangentialLaw>,
    /// The shortest rotational Stokes time I / (8 pi eta R^3) of the scene's particles [s]
    /// and the particle it belongs to, where rotational drag acts: with the predicted
    /// velocity the drag's flip mode is stable for dt below it, with the half step below twice it.
    pub rotational_relaxation: Option<(f64, String)>,
}

/// The cutoff gap [m] that `rule` gives a pair or a particle and a wall, the lighter body's
/// weight `weight` [N], their bare surface forces `forces` (evaluated only where the rule
/// needs them).
fn rule_cutoff<V: GapLaw + Copy>(rule: CutoffRule, weight: f64, forces: impl FnOnce() -> SurfaceForces<V>) -> f64 {
    match rule {
        CutoffRule::Gap(g) => g,
        CutoffRule::WeightFraction(f) => cutoff_gap(&forces(), f * weight, MAX_CUTOFF),
    }
}

/// The oscillators equivalent to a contact's tangential modes, where its coefficients switch
/// them on: (name, spring-dashpot, mass or moment of inertia [kg or kg m^2]). The sliding mode
/// moves the contact point against 2/7 of the effective mass (centres and spins together,
/// `friction::tangential_mode`); the rolling and twisting modes turn the spheres against each
/// other, the spring k_r R_eff^2 and dashpot gamma_r R_eff^2 against the inertia
/// 1 / (1/I_a + 1/I_b) (`friction::rolling_mode`).
pub fn tangential_oscillators(
    law: &TangentialLaw,
    mu: &Coefficients,
    normal: &SpringDashpot,
    effective_mass: f64,
    effective_inertia: f64,
    r_eff: f64,
) -> Vec<(&'static str, SpringDashpot, f64)> {
    let r = law.resistances(mu, normal.stiffness, normal.damping, r_eff);
    let mut out = Vec::new();
    if mu.sliding > 0.0 {
        let spring = SpringDashpot { stiffness: r.sliding.stiffness, damping: r.sliding.damping };
        out.push(("sliding", spring, 2.0 / 7.0 * effective_mass));
    }
    if mu.rolling > 0.0 || mu.twisting > 0.0 {
        let spring = SpringDashpot { stiffness: r.twisting.stiffness, damping: r.twisting.damping };
        out.push(("rolling and twisting", spring, effective_inertia));
    }
    out
}

impl Model {
    pub fn new(scene: &Scene) -> Result<Model, ModelError> {
        let spec = &scene.spec;
        let n = scene.materials.len();
        // Each unlike pair from its two materials in index order, so that the laws of a pair
        // of particles give the same bits with the two either way round.
        let pairs: Vec<MaterialPair> = (0..n * n)
            .map(|k| {
                let (i, j) = ((k / n).min(k % n), (k / n).max(k % n));
                MaterialPair::new(&scene.materials[i], &scene.materials[j], &scene.fluid)
            })
            .collect();
        let rules = ContactRules {
            stiffness: spec
                .contact
                .stiffness_n_per_m
                .map_or(StiffnessRule::QuarterRadiusOverlap, StiffnessRule::Constant),
            damping: spec
                .contact
                .damping_kg_per_s
                .map_or(DampingRule::Restitution(spec.contact.restitution.unwrap_or(0.01)), DampingRule::Constant),
        };
        let terms = SurfaceTerms { van_der_waals: spec.forces.van_der_waals, double_layer: spec.forces.double_layer };
        let mut model = Model {
            materials: scene.materials.clone(),
            fluid: scene.fluid.clone(),
            terms,
            rules,
            gravity: if spec.forces.gravity { spec.forces.gravity_m_per_s2 } else { 0.0 },
            drag: spec.forces.drag,
            buoyancy: spec.forces.buoyancy,
            pairs,
            cutoffs: vec![0.0; n * n],
            wall_material: scene.wall_material,
            wall_cutoffs: vec![0.0; n],
            safety_factor: spec.time.safety_factor.unwrap_or(10.0),
            mass_scale: spec.time.mass_scale.unwrap_or(1.0),
            stokes_time_floor: spec.time.stokes_time_floor_s,
            damping_velocity: spec.time.damping_velocity,
            dt_stable: f64::INFINITY,
            dt_rule: String::new(),
            critical: CriticalPair { description: String::new(), collision_time: f64::INFINITY, scale: "t_c" },
            damped_limit: DampedLimit {
                description: String::new(),
                step: f64::INFINITY,
                cluster_step: f64::INFINITY,
                omega0: 0.0,
                damping_ratio: 0.0,
                collision_time: f64::INFINITY,
                restitution: 1.0,
            },
            approach_speed: 0.0,
            dt: 0.0,
            tangential: scene.tangential,
            rotational_relaxation: None,
        };
        let file = scene.path.display().to_string();
        let bounds = scene.radius_bounds();
        let samples = |m: usize| -> Vec<f64> {
            bounds[m].map_or(Vec::new(), |(lo, hi)| {
                if lo == hi {
                    vec![lo]
                } else {
                    (0..RADIUS_SAMPLES).map(|k| lo * (hi / lo).powf(k as f64 / (RADIUS_SAMPLES - 1) as f64)).collect()
                }
            })
        };
        model.approach_speed = model.fastest_approach(scene, &bounds);
        let g_ref = if model.gravity > 0.0 { model.gravity } else { STANDARD_GRAVITY };
        // Cutoffs first: the time step depends on them through the wells outside contact.
        for mi in 0..n {
            for mj in mi..n {
                let mut cutoff: f64 = 0.0;
                if terms.any() {
                    for &ri in &samples(mi) {
                        for &rj in &samples(mj) {
                            let weight = g_ref * model.mass(mi, ri).min(model.mass(mj, rj));
                            let forces = || model.pair(mi, mj).surface_forces(ri, rj, terms);
                            cutoff = cutoff.max(rule_cutoff(scene.cutoff, weight, forces));
                        }
                    }
                }
                model.cutoffs[mi * n + mj] = cutoff;
                model.cutoffs[mj * n + mi] = cutoff;
            }
            if let Some(w) = model.wall_material.filter(|_| terms.any()) {
                let mut cutoff: f64 = 0.0;
                for &r in &samples(mi) {
                    let forces = || model.pair(mi, w).plane_forces(r, terms);
                    cutoff = cutoff.max(rule_cutoff(scene.cutoff, g_ref * model.mass(mi, r), forces));
                }
                model.wall_cutoffs[mi] = cutoff;
            }
        }
        for mi in 0..n {
            for mj in mi..n {
                for &ri in &samples(mi) {
                    for &rj in &samples(mj) {
                        let c = model
                            .contact(mi, mj, ri, rj)
                            .map_err(|reason| ModelError::Stiffness { file: file.clone(), reason })?;
                        let pair_name = format!(
                            "{}-{} pair of radii {:.3} um and {:.3} um",
                            model.materials[mi].name,
                            model.materials[mj].name,
                            ri * 1e6,
                            rj * 1e6
                        );
                        let tc = c.contact.collision_time(c.effective_mass);
                        model.offer_scale(format!("{pair_name} in contact"), tc, "t_c");
                        model.damped_limit.offer(
                            || pair_name.clone(),
                            &c.contact,
                            c.effective_mass,
                            model.damping_velocity,
                        );
                        if let Some(law) = model.tangential {
                            let inertia = 1.0 / (1.0 / model.inertia(mi, ri) + 1.0 / model.inertia(mj, rj));
                            let modes = tangential_oscillators(
                                &law,
                                &law.particles,
                                &c.contact,
                                c.effective_mass,
                                inertia,
                                effective_radius(ri, rj),
                            );
                            for (mode, spring, mass) in modes {
                                model.offer_mode(&format!("{pair_name}, {mode} mode"), &spring, mass);
                            }
                        }
                        model.offer_surface_scales(&c, &pair_name);
                    }
                }
            }
            for &r in &samples(mi) {
                let wall =
                    model.wall_contact(mi, r).map_err(|reason| ModelError::Stiffness { file: file.clone(), reason })?;
                let mass = model.inertial_mass(mi, r);
                let tc = wall.collision_time(mass);
                let wall_name = format!("{} particle of radius {:.3} um on a wall", model.materials[mi].name, r * 1e6);
                if tc < model.critical.collision_time {
                    model.critical = CriticalPair { description: wall_name.clone(), collision_time: tc, scale: "t_c" };
                }
                model.damped_limit.offer(|| wall_name.clone(), &wall, mass, model.damping_velocity);
                if let Some(attracting) = model.attracting_wall(mi, r) {
                    model.offer_surface_scales(&attracting, &wall_name);
                }
                if let Some(law) = model.tangential {
                    let modes = tangential_oscillators(&law, &law.walls, &wall, mass, model.inertia(mi, r), r);
                    for (mode, spring, m) in modes {
                        model.offer_mode(&format!("{wall_name}, {mode} mode"), &spring, m);
                    }
                    if law.rotational_drag {
                        let tau = model.inertia(mi, r) / rotational_drag_coefficient(model.fluid.viscosity, r);
                        if model.rotational_relaxation.as_ref().is_none_or(|(t, _)| tau < *t) {
                            let who = format!("{} particle of radius {:.3} um", model.materials[mi].name, r * 1e6);
                            model.rotational_relaxation = Some((tau, who));
                        }
                    }
                }
            }
        }
        model.dt_stable = model.critical.collision_time / model.safety_factor;
        if let Some((limit, who)) = model.rotation_drag_limit() {
            // Half the flip limit: the rotational drag alone damps each step by at most half.
            if 0.5 * limit < model.dt_stable {
                model.dt_stable = 0.5 * limit;
                model.critical = CriticalPair {
                    description: format!("the rotational Stokes drag of the {who}"),
                    collision_time: 0.5 * limit * model.safety_factor,
                    scale: "the rotational drag's time scale",
                };
            }
        }
        model.dt = match spec.time.dt_s {
            Some(dt) if dt > model.dt_stable && !spec.time.allow_unstable_dt => {
                return Err(ModelError::UnstableDt {
                    file,
                    dt,
                    limit: model.dt_stable,
                    tc: model.critical.collision_time,
                    scale: model.critical.scale,
                    pair: model.critical.description.clone(),
                    c: model.safety_factor,
                });
            }
            Some(dt) => {
                model.dt_rule = "time.dt_s, given".into();
                dt
            }
            // The automatic step keeps a close-packed cluster of the stiffest damped contact
            // stable too, with the damping velocity in use: one contact is stable up to Eq 28's
            // step, a dense bed of them can flip below it (300 quartz particles at Eq 28's step
            // ran away at 0.09 s; at this bound they settle). An explicit step past it is only
            // warned of (`Model::cluster_warning`), as a worst case.
            None if model.damped_limit.cluster_step < model.dt_stable => {
                model.dt_rule = format!(
                    "the close-packed cluster bound of the stiffest damped contact ({}), below Eq 28's {:.4e} s",
                    model.damped_limit.description, model.dt_stable
                );
                model.damped_limit.cluster_step
            }
            None => {
                model.dt_rule = format!(
                    "Eq 28: {scale} / c with c = {} for {} ({scale} = {:.4e} s)",
                    model.safety_factor,
                    model.critical.description,
                    model.critical.collision_time,
                    scale = model.critical.scale
                );
                model.dt_stable
            }
        };
        if let Some((limit, who)) = model.rotation_drag_limit()
            && model.dt > limit
            && !spec.time.allow_unstable_dt
        {
            return Err(ModelError::RotationalDragUnstable { file, dt: model.dt, limit, who });
        }
        let limit = &model.damped_limit;
        if model.dt > limit.step && !spec.time.allow_unstable_dt {
            return Err(ModelError::DampedContactUnstable {
                file,
                key: if spec.time.dt_s.is_some() { "time.dt_s" } else { "time.safety_factor" }.into(),
                dt: model.dt,
                limit: limit.step,
                pair: limit.description.clone(),
                zeta: limit.damping_ratio,
                c_min: limit.collision_time / limit.step,
            });
        }
        Ok(model)
    }

    /// A warning when the time step, though stable, makes the stiffest contact rebound with a
    /// restitution more than `REBOUND_TOLERANCE` off the one asked for, with the safety factor
    /// that would bring it within a tenth of that.
    pub fn rebound_warning(&self) -> Option<String> {
        let limit = &self.damped_limit;
        if !limit.step.is_finite() {
            return None;
        }
        let rebound = limit.restitution_at(self.dt, self.damping_velocity);
        if (rebound - limit.restitution).abs() <= REBOUND_TOLERANCE {
            return None;
        }
        let c_good = (10..=1000).map(f64::from).find(|c| {
            (limit.restitution_at(limit.collision_time / c, self.damping_velocity) - limit.restitution).abs()
                < 0.1 * REBOUND_TOLERANCE
        });
        Some(format!(
            "at dt = {:.4e} s the stiffest contact ({}) rebounds with e = {rebound:.3} instead of {:.3}: the step is stable but \
             close to the integrator's limit ({:.4e} s); dt = t_c / c brings e within {:.3} from c = {}",
            self.dt,
            limit.description,
            limit.restitution,
            limit.step,
            0.1 * REBOUND_TOLERANCE,
            c_good.map_or("(none up to 1000)".into(), |c| format!("{c}, dt = {:.4e} s", limit.collision_time / c)),
        ))
    }

    /// A warning when dt exceeds the stable step of a close-packed cluster of the stiffest
    /// damped contact: one contact is stable there, a dense cluster of them can flip (a mode
    /// that changes sign every step and grows until particles are thrown out).
    pub fn cluster_warning(&self) -> Option<String> {
        let limit = &self.damped_limit;
        if !(limit.cluster_step.is_finite() && self.dt > limit.cluster_step) {
            return None;
        }
        let remedy = if self.damping_velocity == DampingVelocity::Predicted {
            let half = cluster_stable_step(limit.omega0, limit.damping_ratio, 0.0);
            format!("time.damping_velocity = \"half_step\" raises that limit to {half:.4e} s")
        } else {
            "lower time.dt_s or raise time.safety_factor".to_string()
        };
        Some(format!(
            "dt = {:.4e} s exceeds {:.4e} s, the stable step of the highest mode of a close-packed cluster with the stiffest \
             damped contact ({}): one such contact is stable, but a dense cluster of them can flip sign every step and \
             throw particles out (a worst case: clusters of unequal spheres hold longer); {remedy}",
            self.dt, limit.cluster_step, limit.description
        ))
    }

    /// Every warning a run gives at its start about its step: past a bound, a distorted
    /// restitution, a close-packed cluster that could flip.
    pub fn step_warnings(&self) -> Vec<String> {
        self.forced_step_warning().into_iter().chain(self.rebound_warning()).chain(self.cluster_warning()).collect()
    }

    /// A warning when dt exceeds Eq 28's bound or the damped contact's stability limit, which
    /// only `time.allow_unstable_dt` (or a resumed recording's own step) lets a run take.
    fn forced_step_warning(&self) -> Option<String> {
        let (eq28, integrator) = (self.dt > self.dt_stable, self.dt > self.damped_limit.step);
        if !(eq28 || integrator) {
            return None;
        }
        let bound = if eq28 {
            format!(
                "{:.4e} s, {} / c with c = {} for {}",
                self.dt_stable, self.critical.scale, self.safety_factor, self.critical.description
            )
        } else {
            format!(
                "{:.4e} s, the stability limit of the damped contact of {}",
                self.damped_limit.step, self.damped_limit.description
            )
        };
        Some(format!("dt = {:.4e} s exceeds the stable step {bound}: the run may blow up or create energy", self.dt))
    }

    /// Offers the time scales of an interaction's surface forces outside contact to Eq 28's
    /// shortest one: the half period of the double layer's well, the time scale of its wall.
    fn offer_surface_scales<V: GapLaw + Copy>(&mut self, c: &Interaction<V>, name: &str) {
        if let Some((gap, k, half_period)) = c.well() {
            let description = format!("{name} in the well at {:.3} nm (k = {k:.3e} N/m)", gap * 1e9);
            self.offer_scale(description, half_period, "the well's half period");
        }
        if let Some(w) = c.wall(self.approach_speed) {
            let description = format!(
                "{name} on the double-layer wall at {:.3} nm (k = {:.3e} N/m, {:.2} radians per step at c = 10 for approaches up to {:.2e} m/s)",
                w.gap * 1e9,
                w.stiffness,
                w.radians,
                self.approach_speed
            );
            self.offer_scale(description, w.time_scale, "the wall's time scale");
        }
    }

    /// Offers a time scale [s] of `scale`'s kind to Eq 28's shortest one.
    fn offer_scale(&mut self, description: String, time_scale: f64, scale: &'static str) {
        if time_scale < self.critical.collision_time {
            self.critical = CriticalPair { description, collision_time: time_scale, scale };
        }
    }

    /// Offers a tangential mode's oscillator to the time-step rules: its half period to Eq 28's
    /// shortest time scale, its stability to the integrator's bound.
    fn offer_mode(&mut self, description: &str, spring: &SpringDashpot, mass: f64) {
        self.offer_scale(description.to_string(), spring.collision_time(mass), "t_c");
        self.damped_limit.offer(|| description.to_string(), spring, mass, self.damping_velocity);
    }

    /// The step [s] above which the rotational drag's flip mode grows, and whose it is.
    pub fn rotation_drag_limit(&self) -> Option<(f64, String)> {
        let (tau, who) = self.rotational_relaxation.clone()?;
        Some((tau * (2.0 - self.damping_velocity.prediction()), who))
    }

    /// Moment of inertia 2/5 m R^2 of a particle of material `m` and radius `r` [kg m^2], from
    /// its inertial mass (so scaled alike by `time.mass_scale` and the Stokes time floor).
    pub fn inertia(&self, m: usize, r: f64) -> f64 {
        sphere_inertia(self.inertial_mass(m, r), r)
    }

    pub fn pair(&self, mi: usize, mj: usize) -> &MaterialPair {
        &self.pairs[mi * self.materials.len() + mj]
    }

    /// Adhesion cutoff gap of a pair of materials [m].
    pub fn cutoff(&self, mi: usize, mj: usize) -> f64 {
        self.cutoffs[mi * self.materials.len() + mj]
    }

    /// The cutoffs of material `mi` with every material [m], by material index.
    pub fn cutoffs_of(&self, mi: usize) -> &[f64] {
        let n = self.materials.len();
        &self.cutoffs[mi * n..(mi + 1) * n]
    }

    /// Largest cutoff of any pair [m].
    pub fn max_cutoff(&self) -> f64 {
        self.cutoffs.iter().copied().fold(0.0, f64::max)
    }

    /// The fastest approach of two particles [m/s]: twice the largest speed of the start file,
    /// plus, under gravity, the largest Stokes settling speed (weight over 6 pi eta R at each
    /// material's largest radius) with drag, or the speed of a fall through the box's height
    /// without it. The adhesion's own pull is left out: it acts over nanometres, where drag or
    /// the contact takes most of what it gives.
    fn fastest_approach(&self, scene: &Scene, bounds: &[Option<(f64, f64)>]) -> f64 {
        let start = match &scene.population {
            crate::scene::Population::Placed(placed) => {
                placed.iter().map(|p| p.velocity.iter().map(|v| v * v).sum::<f64>().sqrt()).fold(0.0, f64::max)
            }
            crate::scene::Population::Random(_) => 0.0,
        };
        let fall = if self.gravity <= 0.0 {
            0.0
        } else if self.drag {
            bounds
                .iter()
                .enumerate()
                .filter_map(|(m, b)| {
                    b.map(|(_, r)| self.body_force(m, r).abs() / stokes_coefficient(self.fluid.viscosity, r))
                })
                .fold(0.0, f64::max)
        } else {
            (2.0 * self.gravity * scene.box_size[2]).sqrt()
        };
        2.0 * start + fall
    }

    /// Inertial mass the integrator uses [kg]: the true mass times `mass_scale`, raised to
    /// 6 pi eta R tau where a Stokes time floor tau is set.
    pub fn inertial_mass(&self, m: usize, r: f64) -> f64 {
        let scaled = self.mass_scale * self.mass(m, r);
        self.stokes_time_floor.map_or(scaled, |tau| scaled.max(stokes_coefficient(self.fluid.viscosity, r) * tau))
    }

    /// Mass of a sphere of material `m` and radius `r` [kg].
    pub fn mass(&self, m: usize, r: f64) -> f64 {
        4.0 / 3.0 * PI * r.powi(3) * self.materials[m].density
    }

    /// Net downward body force on a sphere: weight, less buoyancy when switched on [N].
    pub fn body_force(&self, m: usize, r: f64) -> f64 {
        let rho_f = if self.buoyancy { self.fluid.density } else { 0.0 };
        -self.gravity * 4.0 / 3.0 * PI * r.powi(3) * (self.materials[m].density - rho_f)
    }

    /// The interaction of particles of materials `mi`, `mj` and radii `ri`, `rj` [m]: the
    /// same bits with the two particles either way round (tested).
    pub fn contact(&self, mi: usize, mj: usize, ri: f64, rj: f64) -> Result<Interaction, NoStiffness> {
        let pair = self.pair(mi, mj);
        let m_eff = effective_mass(self.inertial_mass(mi, ri), self.inertial_mass(mj, rj));
        let adhesion =
            self.terms.any().then(|| Adhesion::new(self.surface_forces(mi, mj, ri, rj), self.cutoff(mi, mj)));
        let contact = self.rules.contact(pair, ri, rj, m_eff, self.terms)?;
        Ok(Interaction { adhesion, contact, effective_mass: m_eff })
    }

    /// The bare surface forces the scene applies (Eq 12) between particles of materials `mi`,
    /// `mj` and radii `ri`, `rj` [m].
    pub fn surface_forces(&self, mi: usize, mj: usize, ri: f64, rj: f64) -> SurfaceForces {
        self.pair(mi, mj).surface_forces(ri, rj, self.terms)
    }

    /// The applied adhesion [N], attraction positive, between particles of materials `mi`,
    /// `mj` and radii `ri`, `rj` [m] at a `gap` [m] between contact and their cutoff, given
    /// the pair's `shift` F_adh(d_c) [N]: F_adh(gap) - F_adh(d_c) (Eq 12 shifted, PHYSICS.md
    /// item 8), the bits of [`Model::contact`]'s law there. The force loop builds the law from
    /// the two particles rather than keeping one per pair: a kept law is 80 bytes, and on the
    /// adhesive bench bed its load for the few pairs between contact and cutoff took a tenth
    /// of the force loop's profile samples, a cache miss.
    pub fn adhesion_out_of_contact(&self, mi: usize, mj: usize, ri: f64, rj: f64, shift: f64, gap: f64) -> f64 {
        self.surface_forces(mi, mj, ri, rj).adhesion(gap) - shift
    }

    /// The strongest adhesion at contact [N], |F_adh(0)| of Eq 12 less its cutoff shift, of
    /// the scene's material pairs at each material's largest radius among `particles`; `None`
    /// where no surface force is on. The top of the viewer's colour scale for contacts.
    pub fn strongest_contact_adhesion(&self, particles: &crate::frame::Particles) -> Option<f64> {
        if !self.terms.any() {
            return None;
        }
        let mut largest = vec![0.0f64; self.materials.len()];
        for (r, &m) in particles.radius.iter().zip(&particles.material) {
            largest[m as usize] = largest[m as usize].max(*r);
        }
        let present: Vec<usize> = (0..largest.len()).filter(|&m| largest[m] > 0.0).collect();
        let mut strongest = 0.0f64;
        for &i in &present {
            for &j in &present {
                let law = Adhesion::new(self.surface_forces(i, j, largest[i], largest[j]), self.cutoff(i, j));
                strongest = strongest.max(law.in_contact().abs());
            }
        }
        Some(strongest)
    }

    /// Contact with a wall, damping for the particle's own mass (the wall is infinitely
    /// heavy). Walls that attract (`walls.material`) take Eq 26's stiffness from their own
    /// sphere-plane law; walls that do not, that of a like pair of equal spheres.
    pub fn wall_contact(&self, m: usize, r: f64) -> Result<SpringDashpot, NoStiffness> {
        let mass = self.inertial_mass(m, r);
        match self.wall_material {
            None => self.rules.contact(self.pair(m, m), r, r, mass, self.terms),
            Some(w) => self.rules.wall_contact(self.pair(m, w), r, mass, self.terms),
        }
    }

    /// The adhesion of a particle of material `m` and radius `r` [m] to a wall that attracts
    /// it: the sphere-plane law (Eq 5 and 8 with the second radius infinite) with the in-contact
    /// rule and the shifted cutoff of two particles (PHYSICS.md items 7-8). `None` where the
    /// walls do not attract or no surface force is on.
    pub fn wall_adhesion(&self, m: usize, r: f64) -> Option<Adhesion<SpherePlane>> {
        let w = self.wall_material.filter(|_| self.terms.any())?;
        Some(Adhesion::new(self.pair(m, w).plane_forces(r, self.terms), self.wall_cutoffs[m]))
    }

    /// Adhesion cutoff gap of material `m` with the walls [m]; zero where they do not attract.
    pub fn wall_cutoff(&self, m: usize) -> f64 {
        self.wall_cutoffs[m]
    }

    /// A particle on a wall that attracts it, for the time step: its adhesion and contact.
    fn attracting_wall(&self, m: usize, r: f64) -> Option<Interaction<SpherePlane>> {
        let adhesion = Some(self.wall_adhesion(m, r)?);
        let contact = self.wall_contact(m, r).ok()?;
        Some(Interaction { adhesion, contact, effective_mass: self.inertial_mass(m, r) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::GapLaw;

    /// The wall's step against the approach speed: one radian for a pair too slow to reach the
    /// barrier's top, a third at its top speed sqrt(2) omega / kappa and beyond, and in between
    /// sqrt(2) / 3 Debye lengths per step at c = 10 (the paper's 0.8 um clinker pair).
    #[test]
    fn the_wall_takes_a_third_of_a_radian_from_the_speed_that_crosses_its_top() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml"));
        let model = Model::new(&Scene::load(path).unwrap()).unwrap();
        let pair = model.contact(0, 0, 0.8e-6, 0.8e-6).unwrap();
        let kappa = pair.adhesion.unwrap().bare.double_layer.unwrap().kappa;
        let k = pair.wall(0.0).unwrap().stiffness;
        let top = 2f64.sqrt() * (k / pair.effective_mass).sqrt() / kappa;
        let radians = |v: f64| pair.wall(v).unwrap().radians;
        assert_eq!(radians(0.0), 1.0);
        assert_eq!(radians(top / 4.0), 1.0);
        assert!((radians(top / 2.0) - 2.0 / 3.0).abs() < 1e-12, "{}", radians(top / 2.0));
        assert!((radians(top) - 1.0 / 3.0).abs() < 1e-12, "{}", radians(top));
        assert!((radians(10.0 * top) - 1.0 / 3.0).abs() < 1e-15, "{}", radians(10.0 * top));
        // Settling at the Stokes speed of the largest sphere is far too slow to cross it.
        assert!(model.approach_speed < 1e-3 && model.approach_speed < top / 3.0, "{}", model.approach_speed);
    }

    /// A wall that attracts has a well outside contact as a pair does, as stiff for its mass
    /// (twice the pair's adhesion against the particle's whole mass): in the quick scene, the
    /// finest clinker's well at a clinker wall is a little stiffer than that of two, and sets
    /// the step; with walls that do not attract, the pair's well does.
    #[test]
    fn the_time_step_sees_the_well_of_a_wall_that_attracts() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/quick.toml"));
        let inert = Model::new(&Scene::load(path).unwrap()).unwrap();
        let walls = Scene::load_with(path, &["walls.material=\"clinker\"".to_string()]).unwrap();
        let attracting = Model::new(&walls).unwrap();
        assert!(inert.critical.description.contains("pair"), "{}", inert.critical.description);
        let critical = &attracting.critical;
        assert!(critical.description.contains("on a wall in the well"), "{}", critical.description);
        let r = walls.radius_bounds()[0].unwrap().0;
        let wall = attracting.attracting_wall(0, r).unwrap();
        assert_eq!(critical.collision_time, wall.well().unwrap().2);
        assert!(attracting.dt_stable < inert.dt_stable);
    }

    /// The paper's three materials: unlike pairs and unequal radii, both ways round.
    #[test]
    fn a_pairs_laws_give_the_same_bits_either_way_round() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml"));
        let model = Model::new(&Scene::load(path).unwrap()).unwrap();
        let n = model.materials.len();
        assert!(n >= 3);
        let mut checked = 0;
        for mi in 0..n {
            for mj in 0..n {
                for (ri, rj) in [(0.81e-6, 7.4e-6), (2.3e-6, 1.1e-6), (3.0e-6, 3.0e-6)] {
                    let (one, other) = (model.contact(mi, mj, ri, rj).unwrap(), model.contact(mj, mi, rj, ri).unwrap());
                    assert_eq!(one.contact.stiffness.to_bits(), other.contact.stiffness.to_bits());
                    assert_eq!(one.contact.damping.to_bits(), other.contact.damping.to_bits());
                    let (law, mirrored) = (one.adhesion.unwrap(), other.adhesion.unwrap());
                    assert_eq!(law.in_contact().to_bits(), mirrored.in_contact().to_bits());
                    assert_eq!(law.cutoff.to_bits(), mirrored.cutoff.to_bits());
                    for gap in [0.0, 0.3e-9, 2e-9, 0.5 * law.cutoff, 0.999 * law.cutoff] {
                        let applied = law.adhesion(gap);
                        assert_eq!(applied.to_bits(), mirrored.adhesion(gap).to_bits());
                        // What the force loop evaluates between contact and cutoff.
                        let shift = law.shift();
                        assert_eq!(
                            applied.to_bits(),
                            model.adhesion_out_of_contact(mi, mj, ri, rj, shift, gap).to_bits()
                        );
                        assert_eq!(
                            applied.to_bits(),
                            model.adhesion_out_of_contact(mj, mi, rj, ri, shift, gap).to_bits()
                        );
                        assert!(applied != 0.0 && law.force(gap) == -applied);
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 3 * n * n);
    }
}
