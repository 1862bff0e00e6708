//! What a Rerun viewer shows of a run: the layout (a blueprint sent with every stream), the
//! colours, the legend, and the logging of frames, the same for a live run and a replay.
//!
//! Lengths in the 3-D view are logged in micrometres, under `world_um`: at 1e-4 m the viewer's
//! camera, grid and clipping planes do not work (a 100 um box in metres rendered as a dot and
//! two lines), and at 100 units they do. Every other number keeps its SI unit, named in its
//! entity path or series name.

use super::FrameStats;
use crate::analysis::packing::Footprint;
use crate::frame::{Frame, Particles};
use anyhow::{Context, Result};
use rerun::RecordingStream;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, Horizontal, SelectionPanel, Spatial3DView, Tabs, TextDocumentView,
    TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use std::collections::BTreeMap;

/// Metres to the 3-D view's micrometres.
const UM: f64 = 1e6;
pub const WORLD: &str = "world_um";

/// The colour-blind-safe palette of Okabe and Ito (2008), "Color Universal Design", as RGB.
pub mod okabe_ito {
    pub const ORANGE: [u8; 3] = [230, 159, 0];
    pub const SKY_BLUE: [u8; 3] = [86, 180, 233];
    pub const BLUISH_GREEN: [u8; 3] = [0, 158, 115];
    pub const YELLOW: [u8; 3] = [240, 228, 66];
    pub const BLUE: [u8; 3] = [0, 114, 178];
    pub const VERMILLION: [u8; 3] = [213, 94, 0];
    pub const REDDISH_PURPLE: [u8; 3] = [204, 121, 167];
}

/// Material colours, by material index: the Okabe-Ito hues less vermillion, kept for sliding
/// contacts, and yellow, the top of the contacts' scale.
pub const MATERIAL_COLOURS: [[u8; 3]; 5] =
    [okabe_ito::ORANGE, okabe_ito::SKY_BLUE, okabe_ito::BLUISH_GREEN, okabe_ito::REDDISH_PURPLE, okabe_ito::BLUE];
pub const SLIDING_COLOUR: [u8; 3] = okabe_ito::VERMILLION;

/// Decades of adhesion force the contacts' colour scale spans below its top.
const DECADES: f64 = 3.0;

/// Viridis (van der Walt and Smith, matplotlib 2015) at nine even stops: perceptually uniform,
/// readable in grey and with every common colour-vision deficiency.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Viridis at `t` in [0, 1], linear between its stops.
pub fn viridis(t: f64) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let (k, f) = ((x.floor() as usize).min(VIRIDIS.len() - 2), x - x.floor().min((VIRIDIS.len() - 2) as f64));
    std::array::from_fn(|c| {
        (VIRIDIS[k][c] as f64 + f * (VIRIDIS[k + 1][c] as f64 - VIRIDIS[k][c] as f64)).round() as u8
    })
}

/// Where |F_adh| [N] falls on the contacts' scale: log10, from `top` / 10^3 (0) to `top` (1).
pub fn adhesion_scale_position(adhesion: f64, top: f64) -> f64 {
    if adhesion == 0.0 || top <= 0.0 {
        return 0.0;
    }
    ((adhesion.abs() / top).log10() / DECADES + 1.0).clamp(0.0, 1.0)
}

/// What does not change during a run, for the viewer.
pub struct ViewedRun {
    pub particles: Particles,
    pub material_names: Vec<String>,
    /// Box size [m].
    pub box_size: [f64; 3],
    /// The top of the contacts' colour scale [N]: the strongest adhesion at contact of the
    /// scene's material pairs at their largest radii (metadata `strongest_contact_adhesion_n`).
    pub adhesion_top: Option<f64>,
    /// The run's resolved parameters (a run's metadata).
    pub metadata: BTreeMap<String, String>,
    pub name: String,
    /// Height levels of the packing plot.
    pub levels: usize,
}

/// The metadata key of [`ViewedRun::adhesion_top`].
pub const STRONGEST_ADHESION: &str = "strongest_contact_adhesion_n";

impl ViewedRun {
    /// A run as its metadata and particles describe it (a live run's header, or a recording's).
    pub fn new(
        name: &str,
        particles: &Particles,
        material_names: &[String],
        box_size: [f64; 3],
        metadata: &BTreeMap<String, String>,
        levels: usize,
    ) -> ViewedRun {
        ViewedRun {
            particles: particles.clone(),
            material_names: material_names.to_vec(),
            box_size,
            adhesion_top: metadata.get(STRONGEST_ADHESION).and_then(|v| v.parse().ok()),
            metadata: metadata.clone(),
            name: name.to_string(),
            levels,
        }
    }

    /// The statistics of `frame`, as the runner computes them for an archived frame.
    pub fn stats(&self, frame: &Frame) -> FrameStats {
        let footprint = Footprint::of_run(self.box_size, &self.metadata);
        crate::runner::frame_stats(frame, &self.particles, self.material_names.len(), footprint, self.levels)
    }

    /// The scale's top: the scene's, else the first frame's strongest adhesion (a recording
    /// written before the scene's was kept), else 1 nN.
    fn top(&self, frame: &Frame) -> f64 {
        self.adhesion_top
            .filter(|t| *t > 0.0)
            .unwrap_or_else(|| frame.contacts.iter().map(|c| c.adhesion.abs()).fold(0.0, f64::max))
            .max(1e-18)
    }
}

/// The layout: one large 3-D view of the box beside a column of plots (packing per level; kinetic
/// energy and largest speed; contacts and coordination) over the run's description and events.
/// The side panels start collapsed so that the view gets the window. Returns the blueprint and
/// the 3-D view's blueprint path, for its camera.
pub fn blueprint() -> (Blueprint, String) {
    let plots = Vertical::new([
        TimeSeriesView::new("Packing per level").with_origin("plots/packing").into(),
        TimeSeriesView::new("log10 KE [J], max speed [m/s]").with_origin("plots/log10").into(),
        TimeSeriesView::new("Contacts").with_origin("plots/contacts").into(),
        TimeSeriesView::new("Mean coordination").with_origin("plots/coordination").into(),
        Tabs::new([
            TextDocumentView::new("Run and legend").with_origin("run").into(),
            TextLogView::new("Events").with_origin("events").into(),
        ])
        .into(),
    ])
    .with_row_shares([1.0, 1.0, 0.6, 0.6, 1.0]);
    let view: rerun::blueprint::ContainerLike =
        Spatial3DView::new("Particles and contacts (lengths in um, world_um)").with_origin(WORLD).into();
    let rerun::blueprint::ContainerLike::View(v) = &view else { unreachable!("a view converts to a view") };
    let path = v.blueprint_path().to_string();
    let collapsed = || rerun::blueprint::components::PanelState::Collapsed;
    let layout = Blueprint::new(Horizontal::new([view, plots.into()]).with_column_shares([3.0, 1.0]))
        .with_blueprint_panel(BlueprintPanel::new().with_state(collapsed()))
        .with_selection_panel(SelectionPanel::new().with_state(collapsed()))
        .with_time_panel(TimePanel::new().with_state(collapsed()).with_timeline("sim_time"));
    (layout, path)
}

/// An oblique camera from the front right, a little above, that frames the whole box and the
/// legend beside it [um]. The SDK's blueprint API sets no camera; the viewer's own default sat
/// so close to a tall box that its top and the legend were out of the picture.
fn camera(box_size: [f64; 3]) -> rerun::external::re_sdk_types::blueprint::archetypes::EyeControls3D {
    let [lx, ly, lz] = box_size.map(|x| (x * UM) as f32);
    let target = [0.65 * lx, 0.5 * ly, 0.45 * lz];
    let distance = 1.3 * lz.max(1.6 * lx.max(ly));
    let dir = glam::Vec3::new(0.3, -1.0, 0.4).normalize() * distance;
    rerun::external::re_sdk_types::blueprint::archetypes::EyeControls3D::new()
        .with_position([target[0] + dir.x, target[1] + dir.y, target[2] + dir.z])
        .with_look_target(target)
        .with_eye_up([0.0, 0.0, 1.0])
}

/// Sends the layout, with the camera that the SDK's blueprint API cannot express added as the
/// 3-D view's `EyeControls3D` property in the same blueprint store, before its activation.
fn send_layout(rec: &RecordingStream, box_size: [f64; 3]) -> Result<()> {
    use rerun::log::LogMsg;
    let (layout, view_path) = blueprint();
    let (staging, staged) = rerun::RecordingStreamBuilder::new("cemdem").memory()?;
    layout.send(&staging, BlueprintActivation { make_active: true, make_default: true })?;
    let mut messages = Vec::new();
    let mut activation = None;
    for m in staged.take() {
        match m {
            LogMsg::BlueprintActivationCommand(c) => activation = Some(c),
            m if m.store_id().kind() == rerun::StoreKind::Blueprint => messages.push(m),
            _ => {}
        }
    }
    let activation = activation.context("the blueprint API sent no activation")?;
    let (eye, eye_staged) = rerun::RecordingStreamBuilder::new("cemdem")
        .blueprint()
        .recording_id(activation.blueprint_id.recording_id().clone())
        .memory()?;
    eye.set_time_sequence("blueprint", 0);
    eye.log(format!("{view_path}/EyeControls3D"), &camera(box_size))?;
    messages.extend(eye_staged.take().into_iter().filter(|m| matches!(m, LogMsg::ArrowMsg(..))));
    rec.send_blueprint(messages, activation);
    Ok(())
}

fn rgb(c: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(c[0], c[1], c[2])
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

/// The run's description in markdown: name, key parameters and the legend.
fn description(run: &ViewedRun) -> String {
    let top = run.adhesion_top;
    let m = &run.metadata;
    let get = |k: &str| m.get(k).map_or("-", String::as_str);
    let mut s = format!("# {}\n\n", run.name);
    s += &format!("Scene `{}`, seed {}, cemdem {} ({})\n\n", get("scene_file"), get("seed"), get("cemdem_version"), {
        let c = get("git_commit");
        &c[..c.len().min(10)]
    });
    let [lx, ly, lz] = run.box_size.map(|x| x * UM);
    s += &format!("- particles: {}\n", run.particles.len());
    s += &format!("- box: {lx:.0} x {ly:.0} x {lz:.0} um, periodic sides: {}\n", get("periodic_sides"));
    s += &format!("- time step: {} s (stable limit {} s)\n", get("dt_s"), get("dt_stable_s"));
    s += &format!("- gravity: {} m/s^2\n", get("gravity_m_per_s2"));
    s += &format!("- drag, buoyancy: {}, {}\n", get("drag"), get("buoyancy"));
    s += &format!("- van der Waals, double layer: {}, {}\n", get("van_der_waals"), get("double_layer"));
    s += &format!("- tangential mechanics: {}\n", m.get("tangential").map_or("off (central contacts)", String::as_str));
    s +=
        "\n## Legend\n\nParticles are spheres of their radii, coloured by material (Okabe-Ito, colour-blind safe):\n\n";
    for (i, name) in run.material_names.iter().enumerate() {
        let n = run.particles.material.iter().filter(|&&k| k as usize == i).count();
        s += &format!("- **{name}** ({n} particles): {}\n", hex(MATERIAL_COLOURS[i % MATERIAL_COLOURS.len()]));
    }
    s += &format!(
        "\nContacts and pairs within the adhesion cutoff are lines coloured by |F_adh| on a log scale \
         (viridis, {}): dark purple {}, yellow {}.",
        format_args!("{DECADES} decades"),
        top.map_or("at 1e-3 of the top".into(), |t| format!("{:.3e} N and below", t * 10f64.powf(-DECADES))),
        top.map_or("at the strongest adhesion of the first frame".into(), |t| format!(
            "{t:.3e} N, the strongest adhesion at contact of the scene's material pairs"
        )),
    );
    if m.contains_key("tangential") {
        s += &format!(" Sliding contacts (at their Coulomb limit) are drawn again, wider, in {}.", hex(SLIDING_COLOUR));
    }
    s += "\n\nLengths in the 3-D view are in micrometres; every plot names its unit. \
          The timeline `sim_time` is simulated time in seconds.\n";
    s
}

/// Logs what does not change: the layout's static parts, the run's description, the
/// material classes, the box, the legend beside it, and the particles' radii and classes.
pub fn log_static(rec: &RecordingStream, run: &ViewedRun) -> Result<()> {
    send_layout(rec, run.box_size)?;
    rec.send_recording_name(format!("cemdem: {}", run.name))?;
    rec.log_static("run", &rerun::TextDocument::from_markdown(description(run)))?;
    let classes = run.material_names.iter().enumerate().map(|(i, n)| {
        let [r, g, b] = MATERIAL_COLOURS[i % MATERIAL_COLOURS.len()];
        (i as u16, n.as_str(), rerun::Rgba32::from_rgb(r, g, b))
    });
    rec.log_static(WORLD, &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    rec.log_static(WORLD, &rerun::AnnotationContext::new(classes))?;
    let [lx, ly, lz] = run.box_size.map(|x| (x * UM) as f32);
    let line = 0.002 * lx.max(ly).max(lz);
    rec.log_static(
        format!("{WORLD}/box"),
        &rerun::Boxes3D::from_mins_and_sizes([[0.0, 0.0, 0.0]], [[lx, ly, lz]])
            .with_colors([rerun::Color::from_rgb(150, 150, 150)])
            .with_radii([line]),
    )?;
    // The legend stands beside the box, in the scene, so that a screenshot carries it.
    let size = 0.04 * lx.max(ly);
    let x = 1.3 * lx;
    rec.log_static(
        format!("{WORLD}/legend/materials"),
        &rerun::Points3D::new((0..run.material_names.len()).map(|i| [x, 0.0, lz - 3.0 * size * i as f32]))
            .with_radii([size])
            .with_class_ids((0..run.material_names.len()).map(|i| i as u16))
            .with_labels(run.material_names.iter().cloned())
            .with_show_labels(true),
    )?;
    let bar: Vec<[f32; 3]> =
        (0..=VIRIDIS.len()).map(|k| [x, 0.0, 0.5 * lz * k as f32 / VIRIDIS.len() as f32]).collect();
    rec.log_static(
        format!("{WORLD}/legend/adhesion_scale"),
        &rerun::LineStrips3D::new(bar.windows(2).map(|w| [w[0], w[1]]))
            .with_colors((0..VIRIDIS.len()).map(|k| rgb(viridis((k as f64 + 0.5) / VIRIDIS.len() as f64))))
            .with_radii([0.5 * size]),
    )?;
    let top_label = run.adhesion_top.map_or("|F_adh| top".into(), |t| format!("|F_adh| {t:.2e} N"));
    let bottom_label = run.adhesion_top.map_or("1e-3 of top".into(), |t| format!("{:.2e} N", t * 10f64.powf(-DECADES)));
    rec.log_static(
        format!("{WORLD}/legend/adhesion_scale_ends"),
        &rerun::Points3D::new([[x, 0.0, 0.0], [x, 0.0, 0.5 * lz]])
            .with_radii([0.1 * size])
            .with_labels([bottom_label, top_label])
            .with_show_labels(true),
    )?;
    let radii = run.particles.radius.iter().map(|&r| (r * UM) as f32);
    rec.log_static(
        format!("{WORLD}/particles"),
        &rerun::Points3D::update_fields().with_radii(radii).with_class_ids(run.particles.material.iter().copied()),
    )?;
    let levels = run.levels;
    for k in 0..levels {
        let t = if levels > 1 { k as f64 / (levels - 1) as f64 } else { 0.0 };
        rec.log_static(
            format!("plots/packing/level_{}", k + 1),
            &rerun::SeriesLines::new().with_names([format!("level {}", k + 1)]).with_colors([rgb(viridis(t))]),
        )?;
    }
    for (path, name, colour) in [
        ("plots/log10/kinetic_energy_j", "log10 KE [J]", okabe_ito::BLUE),
        ("plots/log10/max_speed_m_per_s", "log10 max speed [m/s]", okabe_ito::ORANGE),
        ("plots/contacts/touching", "touching pairs", okabe_ito::BLUISH_GREEN),
        ("plots/coordination/mean", "contacts per particle", okabe_ito::REDDISH_PURPLE),
    ] {
        rec.log_static(path, &rerun::SeriesLines::new().with_names([name]).with_colors([rgb(colour)]))?;
    }
    Ok(())
}

fn set_time(rec: &RecordingStream, frame: &Frame) {
    rec.set_time_sequence("step", frame.step as i64);
    rec.set_duration_secs("sim_time", frame.time);
}

/// Positions in micrometres, as f32 (the viewer's precision).
fn positions_um(frame: &Frame) -> Vec<[f32; 3]> {
    frame.position.iter().map(|p| p.map(|x| (x * UM) as f32)).collect()
}

/// Logs a frame's particle positions.
pub fn log_positions(rec: &RecordingStream, frame: &Frame) -> Result<()> {
    set_time(rec, frame);
    rec.log(format!("{WORLD}/particles"), &rerun::Points3D::update_fields().with_positions(positions_um(frame)))?;
    Ok(())
}

/// Logs a whole frame: positions, the contact network, sliding contacts and the statistics.
pub fn log_frame(rec: &RecordingStream, run: &ViewedRun, frame: &Frame, stats: &FrameStats) -> Result<()> {
    set_time(rec, frame);
    let positions = positions_um(frame);
    rec.log(format!("{WORLD}/particles"), &rerun::Points3D::update_fields().with_positions(positions.iter().copied()))?;
    let top = run.top(frame);
    let radius = |a: u32, b: u32, f: f64| {
        (f * UM * run.particles.radius[a as usize].min(run.particles.radius[b as usize])) as f32
    };
    let c = &frame.contacts;
    rec.log(
        format!("{WORLD}/contacts"),
        &rerun::LineStrips3D::new(c.iter().map(|c| [positions[c.a as usize], positions[c.b as usize]]))
            .with_colors(c.iter().map(|c| rgb(viridis(adhesion_scale_position(c.adhesion, top)))))
            .with_radii(c.iter().map(|c| radius(c.a, c.b, 0.25))),
    )?;
    if !frame.friction.is_empty() {
        let sliding: Vec<&crate::frame::Contact> =
            c.iter().zip(&frame.friction).filter(|(_, f)| f.sliding).map(|(c, _)| c).collect();
        rec.log(
            format!("{WORLD}/sliding_contacts"),
            &rerun::LineStrips3D::new(sliding.iter().map(|c| [positions[c.a as usize], positions[c.b as usize]]))
                .with_colors([rgb(SLIDING_COLOUR)])
                .with_radii(sliding.iter().map(|c| radius(c.a, c.b, 0.4))),
        )?;
    }
    // A state at rest has no logarithm: its point is left out, not drawn at -300.
    for (path, value) in
        [("plots/log10/kinetic_energy_j", stats.kinetic_energy), ("plots/log10/max_speed_m_per_s", stats.max_speed)]
    {
        if value > 0.0 {
            rec.log(path, &rerun::Scalars::new([value.log10()]))?;
        }
    }
    rec.log("plots/contacts/touching", &rerun::Scalars::new([stats.contacts as f64]))?;
    rec.log("plots/coordination/mean", &rerun::Scalars::new([stats.mean_coordination]))?;
    for (k, l) in stats.levels.iter().enumerate() {
        rec.log(format!("plots/packing/level_{}", k + 1), &rerun::Scalars::new([l.packing_density]))?;
    }
    Ok(())
}

/// Logs an event of the run in the text log, warnings and aborts at their level.
pub fn log_event(rec: &RecordingStream, event: &super::RunEvent) -> Result<()> {
    use super::EventKind;
    rec.set_time_sequence("step", event.step as i64);
    rec.set_duration_secs("sim_time", event.time);
    let level = match event.kind {
        EventKind::Warning => rerun::TextLogLevel::WARN,
        EventKind::Aborted => rerun::TextLogLevel::ERROR,
        _ => rerun::TextLogLevel::INFO,
    };
    rec.log("events", &rerun::TextLog::new(format!("{}: {}", event.kind.as_str(), event.message)).with_level(level))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_runs_from_dark_purple_to_yellow_and_hits_its_stops() {
        assert_eq!(viridis(0.0), VIRIDIS[0]);
        assert_eq!(viridis(1.0), VIRIDIS[8]);
        assert_eq!(viridis(0.5), VIRIDIS[4]);
        assert_eq!(viridis(-1.0), VIRIDIS[0]);
        let lightness = |c: [u8; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
        let mut last = -1.0;
        for k in 0..=100 {
            let l = lightness(viridis(k as f64 / 100.0));
            assert!(l >= last - 1.0, "viridis must brighten monotonically (at {k}: {l} after {last})");
            last = l;
        }
    }

    #[test]
    fn the_adhesion_scale_is_logarithmic_over_three_decades() {
        assert_eq!(adhesion_scale_position(1e-9, 1e-9), 1.0);
        assert!((adhesion_scale_position(1e-10, 1e-9) - 2.0 / 3.0).abs() < 1e-12);
        assert!((adhesion_scale_position(-1e-11, 1e-9) - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(adhesion_scale_position(1e-13, 1e-9), 0.0);
        assert_eq!(adhesion_scale_position(5e-9, 1e-9), 1.0);
        assert_eq!(adhesion_scale_position(0.0, 1e-9), 0.0);
    }
}
