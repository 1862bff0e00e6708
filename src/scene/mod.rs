//! Scenes: the TOML file, its validation into SI quantities, size distributions and insertion.

pub mod distribution;
pub mod insertion;
pub mod schema;

use crate::physics::constants::{NM, UM};
use crate::physics::friction::{Coefficients, TangentialLaw};
use crate::physics::material::{Fluid, Material};
use distribution::Distribution;
use schema::SceneFile;
use std::path::{Path, PathBuf};

/// A scene error that names the file, the key and what is allowed.
#[derive(Debug, thiserror::Error)]
#[error("{}: {key}: {message}", file.display())]
pub struct SceneError {
    pub file: PathBuf,
    pub key: String,
    pub message: String,
}

/// How far the adhesive force reaches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CutoffRule {
    /// |F_adh| below this fraction of the lighter particle's weight.
    WeightFraction(f64),
    /// A fixed gap [m].
    Gap(f64),
}

/// One particle given explicitly (from a CSV start file).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedParticle {
    pub position: [f64; 3],
    pub radius: f64,
    pub material: usize,
    /// Initial velocity [m/s].
    pub velocity: [f64; 3],
}

/// Where the particles come from.
#[derive(Debug, Clone)]
pub enum Population {
    Random(Vec<ParticleSet>),
    Placed(Vec<PlacedParticle>),
}

#[derive(Debug, Clone)]
pub struct ParticleSet {
    pub material: usize,
    pub count: usize,
    pub radius: Distribution,
}

/// A validated scene in SI units.
#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    pub path: PathBuf,
    /// The scene file exactly as read, for the recording's attachment.
    pub source: String,
    pub spec: SceneFile,
    pub fluid: Fluid,
    pub materials: Vec<Material>,
    /// Box size [m].
    pub box_size: [f64; 3],
    pub population: Population,
    /// Insertion region corners [m].
    pub insertion_min: [f64; 3],
    pub insertion_max: [f64; 3],
    /// Minimum surface gap at insertion [m].
    pub min_separation: f64,
    pub cutoff: CutoffRule,
    /// Verlet skin [m].
    pub skin: f64,
    /// Tangential mechanics; `None` where every friction coefficient is 0, and the contacts
    /// are central as in the paper.
    pub tangential: Option<TangentialLaw>,
    /// The walls' material (`walls.material`), by index: walls that attract. `None`: they do not.
    pub wall_material: Option<usize>,
}

impl Scene {
    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Scene::parse(path, &read_source(path)?)
    }

    /// Reads a scene file with `key=value` overrides applied (`cemdem run --set`): a dotted key
    /// (`time.safety_factor`, `particles.0.count` for the first `[[particles]]`) and a TOML
    /// value (a string that is not valid TOML is taken as a string); `key=` with nothing after
    /// the `=` removes the key, so that its default applies. The scene then holds the
    /// overridden text, so that the recording's attachment is the scene that ran.
    pub fn load_with(path: &Path, overrides: &[String]) -> Result<Scene, SceneError> {
        if overrides.is_empty() {
            return Scene::load(path);
        }
        let source = read_source(path)?;
        let err = |key: &str, message: String| SceneError { file: path.into(), key: key.into(), message };
        let mut doc: toml::Table = toml::from_str(&source).map_err(|e| err("(toml)", e.message().to_string()))?;
        for set in overrides {
            let (key, text) =
                set.split_once('=').ok_or_else(|| err(set, "--set takes key=value, as time.safety_factor=5".into()))?;
            let key = key.trim();
            if text.trim().is_empty() {
                unset_dotted(&mut doc, key).map_err(|m| err(key, format!("--set: {m}")))?;
                continue;
            }
            let value = toml::from_str::<toml::Table>(&format!("v = {text}"))
                .ok()
                .and_then(|mut t| t.remove("v"))
                .unwrap_or_else(|| toml::Value::String(text.trim().to_string()));
            set_dotted(&mut doc, key, value).map_err(|m| err(key, format!("--set: {m}")))?;
        }
        let text = toml::to_string(&doc).map_err(|e| err("(toml)", e.to_string()))?;
        Scene::parse(path, &text)
    }

    /// Parses and validates scene text; `path` names it in errors and anchors relative paths.
    pub fn parse(path: &Path, source: &str) -> Result<Scene, SceneError> {
        let spec: SceneFile = toml::from_str(source).map_err(|e| SceneError {
            file: path.into(),
            key: e.span().map(|s| error_key(source, s, e.message())).unwrap_or_else(|| "(toml)".into()),
            message: e.message().to_string(),
        })?;
        Validator { path }.scene(spec, source)
    }

    /// Index of a material given by name or 1-based index.
    pub fn material_index(&self, name: &str) -> Option<usize> {
        find_material(&self.materials, name)
    }

    /// Smallest and largest radius [m] of each material that this scene can produce.
    pub fn radius_bounds(&self) -> Vec<Option<(f64, f64)>> {
        let mut bounds = vec![None; self.materials.len()];
        let mut widen = |m: usize, lo: f64, hi: f64| {
            let b: &mut Option<(f64, f64)> = &mut bounds[m];
            *b = Some(b.map_or((lo, hi), |(a, c)| (a.min(lo), c.max(hi))));
        };
        match &self.population {
            Population::Random(sets) => {
                for s in sets.iter().filter(|s| s.count > 0) {
                    let (lo, hi) = s.radius.bounds();
                    widen(s.material, lo, hi);
                }
            }
            Population::Placed(ps) => ps.iter().for_each(|p| widen(p.material, p.radius, p.radius)),
        }
        bounds
    }
}

fn find_material(materials: &[Material], name: &str) -> Option<usize> {
    materials
        .iter()
        .position(|m| m.name == name)
        .or_else(|| name.parse::<usize>().ok().filter(|&i| i >= 1 && i <= materials.len()).map(|i| i - 1))
}

/// The key a parse error at `span` of `source` is about. A missing field is reported at the
/// table that lacks it, or at the whole file for the top level, whose first line may be a
/// comment or another table's header: its key is that table's name and the field's.
fn error_key(source: &str, span: std::ops::Range<usize>, message: &str) -> String {
    let Some(field) = message.strip_prefix("missing field `").and_then(|m| m.split('`').next()) else {
        return key_at(source, span.start);
    };
    if span.start == 0 && span.end >= source.trim_end().len() {
        return field.to_string();
    }
    let line = source[span.start.min(source.len())..].lines().next().unwrap_or("").trim();
    match line.strip_prefix('[') {
        Some(header) => format!("{}.{field}", header.trim_matches(|c| c == '[' || c == ']').trim()),
        None => field.to_string(),
    }
}

/// The dotted key of the TOML table or assignment on the line holding byte `offset`.
fn key_at(source: &str, offset: usize) -> String {
    let offset = offset.min(source.len());
    let start = source[..offset].rfind('\n').map_or(0, |i| i + 1);
    let end = source[offset..].find('\n').map_or(source.len(), |i| offset + i);
    let line = source[start..end].trim();
    let header = |l: &str| l.strip_prefix('[').map(|t| t.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    if let Some(table) = header(line) {
        return table;
    }
    let table = source[..start].lines().rev().find_map(|l| header(l.trim()));
    let key = line.split('=').next().map(str::trim).filter(|k| !k.is_empty());
    match (table, key) {
        (Some(t), Some(k)) => format!("{t}.{k}"),
        (Some(t), None) => t,
        (None, Some(k)) => k.to_string(),
        (None, None) => "(top level)".into(),
    }
}

struct Validator<'a> {
    path: &'a Path,
}

impl Validator<'_> {
    fn err(&self, key: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError { file: self.path.into(), key: key.into(), message: message.into() }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, SceneError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be a finite number > 0, got {v}")))
        }
    }

    fn at_least(&self, key: &str, v: f64, min: f64) -> Result<f64, SceneError> {
        if v.is_finite() && v >= min {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be a finite number >= {min}, got {v}")))
        }
    }

    fn scene(&self, spec: SceneFile, source: &str) -> Result<Scene, SceneError> {
        let f = &spec.fluid;
        let fluid = Fluid {
            temperature: self.positive("fluid.temperature_k", f.temperature_k)?,
            ionic_strength: self.at_least("fluid.ionic_strength_mol_per_m3", f.ionic_strength_mol_per_m3, 0.0)?,
            permittivity: self.at_least("fluid.permittivity", f.permittivity, 1.0)?,
            refractive_index: self.at_least("fluid.refractive_index", f.refractive_index, 1.0)?,
            uv_frequency: self.positive("fluid.uv_frequency_hz", f.uv_frequency_hz)?,
            viscosity: self.positive("fluid.viscosity_pa_s", f.viscosity_pa_s)?,
            density: self.at_least("fluid.density_kg_per_m3", f.density_kg_per_m3, 0.0)?,
        };
        if spec.materials.is_empty() {
            return Err(self.err("material", "at least one [[material]] table is required"));
        }
        let mut materials = Vec::new();
        for (i, m) in spec.materials.iter().enumerate() {
            let key = |k: &str| format!("material[{}].{k} ({})", i + 1, m.name);
            if m.name.is_empty() || materials.iter().any(|o: &Material| o.name == m.name) {
                return Err(self.err(key("name"), "names must be non-empty and unique"));
            }
            if !m.surface_potential_v.is_finite() {
                return Err(self.err(key("surface_potential_v"), "must be a finite number [V]"));
            }
            materials.push(Material {
                name: m.name.clone(),
                density: self.positive(&key("density_kg_per_m3"), m.density_kg_per_m3)?,
                surface_potential: m.surface_potential_v,
                permittivity: self.at_least(&key("permittivity"), m.permittivity, 1.0)?,
                refractive_index: self.at_least(&key("refractive_index"), m.refractive_index, 1.0)?,
            });
        }
        let mut box_size = [0.0; 3];
        for (a, (size, given)) in box_size.iter_mut().zip(spec.domain.size_um).enumerate() {
            *size = self.positive(&format!("box.size_um[{a}]"), given)? * UM;
        }
        let population = match &spec.start {
            Some(start) => Population::Placed(self.csv(start, &materials, box_size, &spec)?),
            None => {
                if spec.particles.is_empty() {
                    return Err(self.err("particles", "give [[particles]] sets or start.csv"));
                }
                let mut sets = Vec::new();
                for (i, p) in spec.particles.iter().enumerate() {
                    let key = |k: &str| format!("particles[{}].{k}", i + 1);
                    let material = find_material(&materials, &p.material).ok_or_else(|| {
                        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
                        self.err(
                            key("material"),
                            format!("unknown material '{}'; known: {}", p.material, names.join(", ")),
                        )
                    })?;
                    if p.count < 0 {
                        return Err(self.err(key("count"), format!("must be >= 0, got {}", p.count)));
                    }
                    let radius = Distribution::from_spec(&p.radius).map_err(|m| self.err(key("radius"), m))?;
                    sets.push(ParticleSet { material, count: p.count as usize, radius });
                }
                Population::Random(sets)
            }
        };
        let ins = &spec.insertion;
        let insertion_min = ins.min_um.map_or([0.0; 3], |v| v.map(|x| x * UM));
        let insertion_max = ins.max_um.map_or(box_size, |v| v.map(|x| x * UM));
        for a in 0..3 {
            if !(insertion_min[a] >= 0.0
                && insertion_min[a] < insertion_max[a]
                && insertion_max[a] <= box_size[a] * (1.0 + 1e-12))
            {
                return Err(self.err(
                    "insertion.min_um / insertion.max_um",
                    format!("axis {a}: need 0 <= min < max <= box size ({} um)", box_size[a] / UM),
                ));
            }
        }
        let min_separation =
            self.at_least("insertion.min_separation_nm", ins.min_separation_nm.unwrap_or(10.0), 0.0)? * NM;
        let cutoff = match (spec.adhesion.cutoff_nm, spec.adhesion.cutoff_weight_fraction) {
            (Some(_), Some(_)) => {
                return Err(self.err("adhesion", "give cutoff_nm or cutoff_weight_fraction, not both"));
            }
            (Some(nm), None) => CutoffRule::Gap(self.at_least("adhesion.cutoff_nm", nm, 0.0)? * NM),
            (None, w) => {
                CutoffRule::WeightFraction(self.positive("adhesion.cutoff_weight_fraction", w.unwrap_or(0.01))?)
            }
        };
        if let Some(k) = spec.contact.stiffness_n_per_m {
            self.positive("contact.stiffness_n_per_m", k)?;
        }
        match (spec.contact.restitution, spec.contact.damping_kg_per_s) {
            (Some(_), Some(_)) => {
                return Err(self.err("contact", "give restitution or damping_kg_per_s, not both"));
            }
            (Some(e), None) if !(e > 0.0 && e <= 1.0) => {
                return Err(self.err("contact.restitution", format!("must be in (0, 1], got {e}")));
            }
            (None, Some(g)) => {
                self.at_least("contact.damping_kg_per_s", g, 0.0)?;
            }
            _ => {}
        }
        self.positive("time.duration_s", spec.time.duration_s)?;
        if let Some(c) = spec.time.safety_factor {
            self.at_least("time.safety_factor", c, 1.0)?;
        }
        if let Some(dt) = spec.time.dt_s {
            self.positive("time.dt_s", dt)?;
        }
        if let Some(m) = spec.time.mass_scale {
            self.at_least("time.mass_scale", m, 1.0)?;
        }
        if let Some(t) = spec.time.stokes_time_floor_s {
            self.positive("time.stokes_time_floor_s", t)?;
            if !spec.forces.drag {
                return Err(self.err(
                    "time.stokes_time_floor_s",
                    "needs forces.drag = true: without drag there is no Stokes time",
                ));
            }
        }
        self.positive("output.frame_interval_s", spec.output.frame_interval_s)?;
        if spec.output.levels == 0 {
            return Err(self.err("output.levels", "must be >= 1"));
        }
        if spec.forces.gravity {
            self.positive("forces.gravity_m_per_s2", spec.forces.gravity_m_per_s2)?;
        }
        if let Some(s) = &spec.settle {
            self.positive("settle.kinetic_energy_j", s.kinetic_energy_j)?;
            self.positive("settle.max_speed_m_per_s", s.max_speed_m_per_s)?;
            self.at_least("settle.hold_s", s.hold_s, 0.0)?;
        }
        self.positive("watchdog.max_overlap_over_rmin", spec.watchdog.max_overlap_over_rmin)?;
        self.positive("watchdog.max_speed_m_per_s", spec.watchdog.max_speed_m_per_s)?;
        let skin = self.positive("neighbours.skin_um", spec.neighbours.skin_um.unwrap_or(0.3))? * UM;
        let tangential = self.tangential(&spec)?;
        let wall_material = match &spec.walls.material {
            None => None,
            Some(name) => Some(find_material(&materials, name).ok_or_else(|| {
                let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
                self.err(
                    "walls.material",
                    format!(
                        "unknown material '{name}'; give one of the scene's [[material]] names: {}",
                        names.join(", ")
                    ),
                )
            })?),
        };
        let name = spec.name.clone().unwrap_or_else(|| {
            self.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into())
        });
        Ok(Scene {
            name,
            path: self.path.into(),
            source: source.into(),
            spec,
            fluid,
            materials,
            box_size,
            population,
            insertion_min,
            insertion_max,
            min_separation,
            cutoff,
            skin,
            tangential,
            wall_material,
        })
    }

    /// `[contact]`'s friction keys, `[walls]` and `forces.rotational_drag`, resolved: `None`
    /// where every coefficient is 0, so that such a scene runs the central-force engine.
    fn tangential(&self, spec: &SceneFile) -> Result<Option<TangentialLaw>, SceneError> {
        let (c, w) = (&spec.contact, &spec.walls);
        let ratio = |key: &str, v: Option<f64>, default: f64| -> Result<f64, SceneError> {
            match v {
                None => Ok(default),
                Some(x) => self.at_least(key, x, 0.0),
            }
        };
        let particles = Coefficients {
            sliding: ratio("contact.sliding_friction", c.sliding_friction, 0.0)?,
            rolling: ratio("contact.rolling_friction", c.rolling_friction, 0.0)?,
            twisting: ratio("contact.twisting_friction", c.twisting_friction, 0.0)?,
        };
        let walls = Coefficients {
            sliding: ratio("walls.sliding_friction", w.sliding_friction, particles.sliding)?,
            rolling: ratio("walls.rolling_friction", w.rolling_friction, particles.rolling)?,
            twisting: ratio("walls.twisting_friction", w.twisting_friction, particles.twisting)?,
        };
        let d = TangentialLaw::DEFAULT_RATIO;
        let law = TangentialLaw {
            particles,
            walls,
            tangential_stiffness_ratio: ratio("contact.tangential_stiffness_ratio", c.tangential_stiffness_ratio, d)?,
            tangential_damping_ratio: ratio("contact.tangential_damping_ratio", c.tangential_damping_ratio, d)?,
            rolling_stiffness_ratio: ratio("contact.rolling_stiffness_ratio", c.rolling_stiffness_ratio, d)?,
            rolling_damping_ratio: ratio("contact.rolling_damping_ratio", c.rolling_damping_ratio, d)?,
            rotational_drag: spec.forces.rotational_drag.unwrap_or(spec.forces.drag),
        };
        let springs = [
            ("contact.tangential_stiffness_ratio", law.tangential_stiffness_ratio, particles.sliding + walls.sliding),
            (
                "contact.rolling_stiffness_ratio",
                law.rolling_stiffness_ratio,
                particles.rolling + particles.twisting + walls.rolling + walls.twisting,
            ),
        ];
        for (key, k, used) in springs {
            if used > 0.0 && k == 0.0 {
                return Err(self.err(key, "must be > 0 where its friction coefficient is: a slider needs a spring"));
            }
        }
        Ok((particles.any() || walls.any()).then_some(law))
    }

    fn csv(
        &self,
        start: &schema::StartSpec,
        materials: &[Material],
        box_size: [f64; 3],
        spec: &SceneFile,
    ) -> Result<Vec<PlacedParticle>, SceneError> {
        let file = self.path.parent().unwrap_or(Path::new(".")).join(&start.csv);
        let text = std::fs::read_to_string(&file)
            .map_err(|e| self.err("start.csv", format!("cannot read {}: {e}", file.display())))?;
        let mut lines = text.lines();
        let header = lines.next().unwrap_or("").trim();
        const PLAIN: &str = "x_m,y_m,z_m,radius_m,material";
        const MOVING: &str = "x_m,y_m,z_m,radius_m,material,vx_m_per_s,vy_m_per_s,vz_m_per_s";
        let columns = match header {
            PLAIN => 5,
            MOVING => 8,
            _ => {
                return Err(self.err(
                    "start.csv",
                    format!(
                        "{}: header must be {PLAIN} (or with ,vx_m_per_s,vy_m_per_s,vz_m_per_s), got '{header}'",
                        file.display()
                    ),
                ));
            }
        };
        let names: Vec<&str> = MOVING.split(',').collect();
        let periodic = spec.domain.periodic_sides;
        // A sphere overlapping a wall deeper than the watchdog allows is thrown off it at the
        // first steps (0.8 R into the floor left it at 0.4 m/s): an error of the start file,
        // said as such. Two particles may start overlapping (they are pushed apart, with a
        // warning: configs/hard/inserted-overlap.toml), but not with the centre of one inside
        // the other, where the contact's direction is lost.
        let deepest = spec.watchdog.max_overlap_over_rmin;
        let mut out = Vec::new();
        let mut lines_of = Vec::new();
        for (n, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let bad = |what: &str| self.err("start.csv", format!("{} line {}: {what}", file.display(), n + 2));
            let cols: Vec<&str> = line.split(',').map(str::trim).collect();
            if cols.len() != columns {
                return Err(bad(&format!("expected {columns} columns")));
            }
            let num = |i: usize| match cols[i].parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                Ok(x) => Err(bad(&format!("column {} ({}) is {x}: every value must be finite", i + 1, names[i]))),
                Err(_) => Err(bad(&format!("column {} ({}) is not a number: '{}'", i + 1, names[i], cols[i]))),
            };
            let position = [num(0)?, num(1)?, num(2)?];
            let radius = num(3)?;
            if radius <= 0.0 {
                return Err(bad(&format!("column 4 (radius_m) is {radius}: a radius must be > 0")));
            }
            for a in 0..3 {
                if !(position[a] >= 0.0 && position[a] <= box_size[a]) {
                    return Err(bad(&format!(
                        "column {} ({}) = {:e} m: the centre lies outside the box (0 to {:e} m)",
                        a + 1,
                        names[a],
                        position[a],
                        box_size[a]
                    )));
                }
            }
            let walls = [("the floor", position[2], 3)].into_iter().chain(
                (!periodic)
                    .then_some([
                        ("the wall at x = 0", position[0], 1),
                        ("the wall at x = L", box_size[0] - position[0], 1),
                        ("the wall at y = 0", position[1], 2),
                        ("the wall at y = L", box_size[1] - position[1], 2),
                    ])
                    .into_iter()
                    .flatten(),
            );
            for (wall, distance, column) in walls {
                if radius - distance > deepest * radius {
                    return Err(bad(&format!(
                        "column {column} ({}): the sphere overlaps {wall} by {:.3} of its radius, more than \
                         watchdog.max_overlap_over_rmin = {deepest}: place it at least its radius from the wall",
                        names[column - 1],
                        (radius - distance) / radius
                    )));
                }
            }
            let material =
                find_material(materials, cols[4]).ok_or_else(|| bad(&format!("unknown material '{}'", cols[4])))?;
            let velocity = if columns == 8 { [num(5)?, num(6)?, num(7)?] } else { [0.0; 3] };
            out.push(PlacedParticle { position, radius, material, velocity });
            lines_of.push(n + 2);
        }
        if out.is_empty() {
            return Err(self.err("start.csv", format!("{} holds no particles", file.display())));
        }
        if let Some((i, j, overlap)) = deepest_pair_overlap(&out, 1.0, periodic, box_size) {
            let (a, b) = (&out[i], &out[j]);
            let what = if overlap.is_infinite() {
                "their centres coincide".to_string()
            } else {
                format!("they overlap by {overlap:.3} of the smaller radius: its centre lies inside the other sphere")
            };
            return Err(self.err(
                "start.csv",
                format!(
                    "{} lines {} and {}: {what} (centres {:?} m and {:?} m, radii {:e} m and {:e} m)",
                    file.display(),
                    lines_of[i],
                    lines_of[j],
                    a.position,
                    b.position,
                    a.radius,
                    b.radius
                ),
            ));
        }
        Ok(out)
    }
}

/// The first pair of `particles` (by the order of a sweep along x) whose overlap exceeds
/// `limit` times the smaller radius, with that overlap over the smaller radius (infinite for
/// coincident centres); periodic sides by the minimum image. The sweep compares each particle
/// only with those not farther along x than the largest diameter.
fn deepest_pair_overlap(
    particles: &[PlacedParticle],
    limit: f64,
    periodic: bool,
    box_size: [f64; 3],
) -> Option<(usize, usize, f64)> {
    let r_max = particles.iter().map(|p| p.radius).fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..particles.len()).collect();
    order.sort_by(|&a, &b| particles[a].position[0].total_cmp(&particles[b].position[0]));
    let image = |d: f64, size: f64| if periodic { d - size * (d / size).round() } else { d };
    let check = |i: usize, j: usize| {
        let (a, b) = (&particles[i], &particles[j]);
        let d = [
            image(b.position[0] - a.position[0], box_size[0]),
            image(b.position[1] - a.position[1], box_size[1]),
            b.position[2] - a.position[2],
        ];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let r_min = a.radius.min(b.radius);
        let overlap = if r == 0.0 { f64::INFINITY } else { (a.radius + b.radius - r) / r_min };
        (overlap > limit).then_some((i.min(j), i.max(j), overlap))
    };
    for (s, &i) in order.iter().enumerate() {
        let x = particles[i].position[0];
        for &j in &order[s + 1..] {
            if particles[j].position[0] - x >= particles[i].radius + r_max {
                break;
            }
            if let Some(found) = check(i, j) {
                return Some(found);
            }
        }
        // Across the periodic sides along x: the particles within reach of the other end.
        if periodic && x < 2.0 * r_max {
            for &j in order.iter().rev().take_while(|&&j| particles[j].position[0] > box_size[0] - 2.0 * r_max) {
                if j != i
                    && let Some(found) = check(i, j)
                {
                    return Some(found);
                }
            }
        }
    }
    None
}

fn read_source(path: &Path) -> Result<String, SceneError> {
    std::fs::read_to_string(path).map_err(|e| SceneError {
        file: path.into(),
        key: "(file)".into(),
        message: format!("cannot read the scene file: {e}"),
    })
}

/// Sets `value` at a dotted `key` in a TOML document, creating tables on the way; a numeric
/// segment indexes an array of tables.
fn set_dotted(doc: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("empty segment in the key".into());
    }
    let mut here = doc;
    for (k, part) in parts[..parts.len() - 1].iter().enumerate() {
        let next = parts[k + 1];
        let entry = here.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = match entry {
            toml::Value::Table(t) => t,
            toml::Value::Array(a) => {
                let i: usize = next.parse().map_err(|_| format!("{part} is a list: index it, as {part}.0.{next}"))?;
                let len = a.len();
                match a.get_mut(i) {
                    Some(toml::Value::Table(t)) if k + 2 < parts.len() => {
                        return set_dotted(t, &parts[k + 2..].join("."), value);
                    }
                    Some(_) if k + 2 < parts.len() => return Err(format!("{part}.{i} is not a table")),
                    Some(slot) => {
                        *slot = value;
                        return Ok(());
                    }
                    None => return Err(format!("{part} has {len} entries; index {i} is out of range")),
                }
            }
            _ => return Err(format!("{part} is a value, not a table")),
        };
    }
    here.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Removes a dotted `key` from a TOML document; an absent key is not an error.
fn unset_dotted(doc: &mut toml::Table, key: &str) -> Result<(), String> {
    let (parent, last) = key.rsplit_once('.').unwrap_or(("", key));
    let mut here = doc;
    for part in parent.split('.').filter(|p| !p.is_empty()) {
        here = match here.get_mut(part) {
            Some(toml::Value::Table(t)) => t,
            Some(toml::Value::Array(_)) => {
                return Err(format!("{part} is a list; removing inside it is not supported"));
            }
            Some(_) => return Err(format!("{part} is a value, not a table")),
            None => return Ok(()),
        };
    }
    here.remove(last);
    Ok(())
}
