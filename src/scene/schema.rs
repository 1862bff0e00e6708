//! The scene file (TOML) as serde types. Every dimensional key names its unit; unknown keys
//! are errors. Validation that needs more than a type lives in [`super::validate`].

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name, used in recording names; defaults to the file stem.
    pub name: Option<String>,
    /// Seed of the random insertion.
    #[serde(default)]
    pub seed: u64,
    pub fluid: FluidSpec,
    #[serde(rename = "material")]
    pub materials: Vec<MaterialSpec>,
    #[serde(rename = "box")]
    pub domain: BoxSpec,
    /// Particle sets to insert at random; ignored when `start.csv` is given.
    #[serde(default)]
    pub particles: Vec<ParticleSetSpec>,
    pub start: Option<StartSpec>,
    #[serde(default)]
    pub insertion: InsertionSpec,
    #[serde(default)]
    pub forces: ForcesSpec,
    #[serde(default)]
    pub adhesion: AdhesionSpec,
    #[serde(default)]
    pub contact: ContactSpec,
    #[serde(default)]
    pub walls: WallsSpec,
    pub time: TimeSpec,
    #[serde(default)]
    pub neighbours: NeighbourSpec,
    #[serde(default)]
    pub output: OutputSpec,
    pub settle: Option<SettleSpec>,
    #[serde(default)]
    pub watchdog: WatchdogSpec,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FluidSpec {
    pub temperature_k: f64,
    pub ionic_strength_mol_per_m3: f64,
    /// Static relative permittivity eps_3 [-].
    pub permittivity: f64,
    /// Refractive index n_3 [-].
    pub refractive_index: f64,
    pub uv_frequency_hz: f64,
    pub viscosity_pa_s: f64,
    /// Used only with `forces.buoyancy = true`.
    #[serde(default = "default_fluid_density")]
    pub density_kg_per_m3: f64,
}

fn default_fluid_density() -> f64 {
    1000.0
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    pub name: String,
    pub density_kg_per_m3: f64,
    pub surface_potential_v: f64,
    /// Static relative permittivity [-], at least 1.
    pub permittivity: f64,
    /// Refractive index in the visible [-], at least 1.
    pub refractive_index: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Box edge lengths [um]; the floor is z = 0, the box spans [0, size] on each axis.
    pub size_um: [f64; 3],
    /// Periodic x and y boundaries instead of side walls.
    #[serde(default)]
    pub periodic_sides: bool,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSetSpec {
    /// Material name, or its 1-based index as a string.
    pub material: String,
    pub count: i64,
    pub radius: RadiusDistribution,
}

/// Size distributions by number.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "distribution", rename_all = "lowercase", deny_unknown_fields)]
pub enum RadiusDistribution {
    /// Uniform in radius between `min_um` and `max_um`.
    Uniform { min_um: f64, max_um: f64 },
    /// Log-normal in radius: ln R is normal with mean ln(median) and standard deviation
    /// `sigma`, truncated to [min_um, max_um].
    Lognormal { median_um: f64, sigma: f64, min_um: f64, max_um: f64 },
    /// Tabulated cumulative number fraction against radius, interpolated linearly.
    Table { radius_um: Vec<f64>, cumulative_fraction: Vec<f64> },
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    /// CSV with header `x_m,y_m,z_m,radius_m,material` (material by 1-based index or name),
    /// relative to the scene file.
    pub csv: String,
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct InsertionSpec {
    /// Lower corner of the insertion region [um]; default the box's.
    pub min_um: Option<[f64; 3]>,
    /// Upper corner [um]; default the box's.
    pub max_um: Option<[f64; 3]>,
    /// Minimum surface gap between inserted particles and to the walls [nm] (paper: 10 nm).
    pub min_separation_nm: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForcesSpec {
    pub gravity: bool,
    pub gravity_m_per_s2: f64,
    /// Stokes drag (Eq 13).
    pub drag: bool,
    /// Van der Waals attraction (Eq 6).
    pub van_der_waals: bool,
    /// Double-layer repulsion (Eq 8).
    pub double_layer: bool,
    /// Buoyancy (the paper does not mention it).
    pub buoyancy: bool,
    /// Rotational Stokes drag, torque -8 pi eta R^3 omega, in scenes with tangential
    /// mechanics; default: as `drag`.
    pub rotational_drag: Option<bool>,
}

impl Default for ForcesSpec {
    fn default() -> Self {
        ForcesSpec {
            gravity: true,
            gravity_m_per_s2: 9.81,
            drag: true,
            van_der_waals: true,
            double_layer: true,
            buoyancy: false,
            rotational_drag: None,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AdhesionSpec {
    /// The cutoff gap is where |F_adh| falls below this fraction of the lighter particle's
    /// weight, for every pair of radii the scene holds [-]. Default 0.01.
    pub cutoff_weight_fraction: Option<f64>,
    /// An explicit cutoff gap [nm], instead of the tolerance.
    pub cutoff_nm: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// One stiffness for all contacts [N/m]; default Eq 26 per interaction.
    pub stiffness_n_per_m: Option<f64>,
    /// Normal coefficient of restitution (0, 1]; default 0.01 (the paper).
    pub restitution: Option<f64>,
    /// One damping coefficient for all contacts [kg/s], instead of `restitution`.
    pub damping_kg_per_s: Option<f64>,
    /// Sliding friction coefficient mu_s [ratio]: the tangential force is limited to mu_s F_c,
    /// F_c the contact's spring-plus-dashpot force. Default 0 (no tangential force).
    pub sliding_friction: Option<f64>,
    /// Rolling friction coefficient mu_r [ratio]: the rolling resistance force is limited to
    /// mu_r F_c (a torque of at most mu_r F_c R_eff). Default 0.
    pub rolling_friction: Option<f64>,
    /// Twisting friction coefficient mu_t [ratio]: the twisting torque is limited to
    /// mu_t F_c R_eff. Default 0.
    pub twisting_friction: Option<f64>,
    /// Tangential stiffness over normal stiffness k_t / k_n [ratio]; default 2/7, which gives
    /// the tangential mode the normal mode's frequency.
    pub tangential_stiffness_ratio: Option<f64>,
    /// Tangential damping over normal damping gamma_t / gamma_n [ratio]; default 2/7, which
    /// with the default stiffness ratio gives the tangential mode the normal damping ratio.
    pub tangential_damping_ratio: Option<f64>,
    /// Rolling (and twisting) stiffness over normal stiffness k_r / k_n [ratio]; default 2/7.
    pub rolling_stiffness_ratio: Option<f64>,
    /// Rolling (and twisting) damping over normal damping gamma_r / gamma_n [ratio]; default 2/7.
    pub rolling_damping_ratio: Option<f64>,
}

/// The floor and side walls: their friction, each key defaulting to its `[contact]` value,
/// and whether they attract the particles.
#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct WallsSpec {
    /// The walls' material, one of the scene's `[[material]]` names: the walls then attract
    /// the particles with the scene's surface forces (`forces.van_der_waals`,
    /// `forces.double_layer`) between a sphere and a plane (Eq 5 and 8 with the second radius
    /// infinite), and a wall contact's stiffness follows Eq 26 from that law. Unset (the
    /// default), the walls do not attract and a wall contact has the stiffness of a like pair
    /// of equal spheres.
    pub material: Option<String>,
    /// Sliding friction coefficient of particle-wall contacts [ratio].
    pub sliding_friction: Option<f64>,
    /// Rolling friction coefficient of particle-wall contacts [ratio].
    pub rolling_friction: Option<f64>,
    /// Twisting friction coefficient of particle-wall contacts [ratio].
    pub twisting_friction: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    pub duration_s: f64,
    /// dt = min t_c / c over the pairs the scene can produce (Eq 28). Default 10.
    pub safety_factor: Option<f64>,
    /// Explicit time step [s]; refused above the stable limit unless `allow_unstable_dt`.
    pub dt_s: Option<f64>,
    #[serde(default)]
    pub allow_unstable_dt: bool,
    /// Regime option: multiply every particle's inertia (not its weight or drag) by this factor
    /// [-], default 1. The collision times, and so the stable dt, grow as its square root; the
    /// Stokes relaxation time 2 rho R^2 / (9 eta) grows in proportion, and stays negligible
    /// while it is short against the settling (4.6e-7 s at R = 0.8 um unscaled). Terminal
    /// settling speeds are unchanged; impacts carry more momentum, so contact and barrier
    /// crossing statistics change: measure the packing error before relying on it.
    pub mass_scale: Option<f64>,
    /// Regime option: raise each particle's inertia (not its weight or drag) until its Stokes
    /// relaxation time m / (6 pi eta R) is at least this [s]. Set to the largest particle's own
    /// relaxation time (`cemdem forces` prints it), no particle's Stokes number exceeds that of
    /// the largest, while the finest, which set dt, gain most: for the paper mix their inertia
    /// grows about 90-fold and dt 9-fold. Needs `forces.drag`.
    pub stokes_time_floor_s: Option<f64>,
    /// The velocity the contact damping, the wall damping and the drag see: `"predicted"`
    /// (default), the end-of-step velocity predicted from the last force, or `"half_step"`, the
    /// velocity of the half kick itself, as MercuryDPM and LAMMPS. The prediction gives the
    /// free collision its restitution to 1 % at small steps; the half step lags the damping by
    /// dt / 2 but doubles the damping the step can take (engine::integrate), which decides
    /// the stability of dense clusters of damped contacts (BENCHMARKS.md, "Flip mode").
    #[serde(default)]
    pub damping_velocity: DampingVelocity,
}

/// `time.damping_velocity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingVelocity {
    #[default]
    Predicted,
    HalfStep,
}

impl DampingVelocity {
    /// The weight of the last force's half kick in the velocity the damping sees [-].
    pub fn prediction(self) -> f64 {
        match self {
            DampingVelocity::Predicted => 1.0,
            DampingVelocity::HalfStep => 0.0,
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct NeighbourSpec {
    /// Verlet skin [um]: the list holds pairs within cutoff + skin and is rebuilt once the two
    /// particles that moved most have together moved the skin. Default 0.3 um.
    pub skin_um: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Simulated time between recorded frames [s].
    pub frame_interval_s: f64,
    /// Height levels of the packing profile (paper: 7).
    pub levels: usize,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec { frame_interval_s: 0.01, levels: 7 }
    }
}

/// Stop once the system has come to rest.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SettleSpec {
    pub kinetic_energy_j: f64,
    pub max_speed_m_per_s: f64,
    /// How long both must stay below their thresholds [s].
    pub hold_s: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct WatchdogSpec {
    /// Stop when an overlap exceeds this fraction of the pair's smaller radius [ratio],
    /// checked at every step. Default 0.75: the model's own resting states pass 0.5 where a
    /// small sphere is wedged between two large ones that attract each other (the fuzz
    /// campaign's scene 732 of seed 4 crept to 0.60 over a thousand steps, whatever the step),
    /// while a contact blown up by too large a step is stopped by the speed limit (the
    /// close-packed block of `configs/hard/close-packed-fines.toml` at c = 10 with the
    /// predicted damping velocity throws spheres out at 1 m/s within 100 steps; README). Dense
    /// adhesive beds reach 0.9 (configs/paper.toml's command in the README sets it).
    pub max_overlap_over_rmin: f64,
    /// Stop when any particle moves faster than this [m/s].
    pub max_speed_m_per_s: f64,
}

impl Default for WatchdogSpec {
    fn default() -> Self {
        WatchdogSpec { max_overlap_over_rmin: 0.75, max_speed_m_per_s: 1.0 }
    }
}
