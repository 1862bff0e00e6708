//! PNG plots of packing profiles (the paper's Figure 4) and of time series, with plotters.

use super::packing::Level;
use anyhow::{Result, anyhow};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (assets/DejaVuSans.LICENSE), embedded so that plots need no system fonts.
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| ())
            .expect("the embedded font parses");
    });
}

fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plot: {e:?}")
}

/// Packing density against height for several recordings, one polyline each through the
/// level centres, with the level bounds as horizontal bars.
pub fn packing_profiles(path: &Path, profiles: &[(String, Vec<Level>)]) -> Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let z_max = profiles.iter().flat_map(|p| p.1.iter().map(|l| l.z_max_m)).fold(0.0, f64::max) * 1e6;
    let phi_max =
        profiles.iter().flat_map(|p| p.1.iter().map(|l| l.packing_density)).fold(0.0, f64::max).max(0.1) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption("Packing density per height level", ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..phi_max, 0.0..z_max.max(1e-3))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("packing density [-]")
        .y_desc("height z [um]")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(err)?;
    for (k, (label, levels)) in profiles.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let centres: Vec<(f64, f64)> =
            levels.iter().map(|l| (l.packing_density, 0.5e6 * (l.z_min_m + l.z_max_m))).collect();
        chart
            .draw_series(LineSeries::new(centres.clone(), colour.stroke_width(3)))
            .map_err(err)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
        chart.draw_series(centres.iter().map(|&(x, y)| Circle::new((x, y), 5, colour.filled()))).map_err(err)?;
        chart
            .draw_series(levels.iter().map(|l| {
                PathElement::new(
                    vec![(l.packing_density, l.z_min_m * 1e6), (l.packing_density, l.z_max_m * 1e6)],
                    colour.stroke_width(1),
                )
            }))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// One row of a time series: simulated time [s], kinetic energy [J], mean coordination, and
/// the packing density of each level.
pub struct SeriesRow {
    pub time: f64,
    pub kinetic_energy: f64,
    pub mean_coordination: f64,
    pub packing: Vec<f64>,
}

/// Packing per level, mean coordination and kinetic energy against simulated time.
pub fn time_series(path: &Path, title: &str, rows: &[SeriesRow]) -> Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (1000, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let parts = root.split_evenly((3, 1));
    let t_max = rows.last().map_or(1.0, |r| r.time).max(1e-12);
    let levels = rows.first().map_or(0, |r| r.packing.len());
    let draw = |area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
                ylabel: &str,
                lines: Vec<(String, Vec<(f64, f64)>)>|
     -> Result<()> {
        let (lo, hi) = lines
            .iter()
            .flat_map(|l| l.1.iter().map(|p| p.1))
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo > hi {
            (0.0, 1.0)
        } else {
            (lo - 0.05 * (hi - lo).abs() - 1e-12, hi + 0.1 * (hi - lo).abs() + 1e-12)
        };
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..t_max, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("simulated time [s]")
            .y_desc(ylabel)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for (k, (label, pts)) in lines.into_iter().enumerate() {
            let c = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        Ok(())
    };
    let packing = (0..levels)
        .map(|l| (format!("level {}", l + 1), rows.iter().map(|r| (r.time, r.packing[l])).collect()))
        .collect();
    draw(&parts[0], "packing density [-]", packing)?;
    draw(
        &parts[1],
        "mean coordination [-]",
        vec![(title.to_string(), rows.iter().map(|r| (r.time, r.mean_coordination)).collect())],
    )?;
    let log_ke = rows.iter().filter(|r| r.kinetic_energy > 0.0).map(|r| (r.time, r.kinetic_energy.log10())).collect();
    draw(&parts[2], "log10 kinetic energy [J]", vec![(title.to_string(), log_ke)])?;
    root.present().map_err(err)?;
    Ok(())
}

/// One speed option of a speed-against-error study: its mean wall time and its errors against
/// the reference run, each with its standard error where the study has one.
pub struct SpeedOption {
    pub label: String,
    pub wall_time_s: f64,
    /// Packing density error of the worst level, (mean, standard error).
    pub worst_level: (f64, f64),
    /// Packing density error averaged over the lowest three levels, (mean, standard error).
    pub lowest_three: (f64, f64),
    /// Largest overlap-history error against Eq 23 over the final overlap, if measured.
    pub overlap_history: Option<f64>,
}

/// Wall time against error: the packing error (worst level as a filled circle, the lowest three
/// levels as a triangle, each with its standard error) with the 0.01 bound dashed, and beside
/// it the overlap history against Eq 23 when every option has one. Both wall-time axes are
/// logarithmic, one colour per option.
pub fn speed_against_error(path: &Path, title: &str, options: &[SpeedOption]) -> Result<()> {
    register_font();
    let with_eq23 = !options.is_empty() && options.iter().all(|o| o.overlap_history.is_some());
    let root = BitMapBackend::new(path, (if with_eq23 { 1400 } else { 800 }, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let body = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let panels = if with_eq23 { body.split_evenly((1, 2)) } else { vec![body] };
    let (w_lo, w_hi) =
        options.iter().fold((f64::MAX, f64::MIN), |(a, b), o| (a.min(o.wall_time_s), b.max(o.wall_time_s)));
    let wall_range = if w_lo > w_hi { 1.0..10.0 } else { w_lo / 1.6..w_hi * 1.6 };
    let colour = |k: usize| Palette99::pick(k).to_rgba();

    let e_hi = options
        .iter()
        .flat_map(|o| [o.worst_level.0.abs() + o.worst_level.1, o.lowest_three.0.abs() + o.lowest_three.1])
        .fold(0.012, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&panels[0])
        .caption("(b) packing error: \u{25cf} worst level, \u{25b2} lowest three levels", ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(wall_range.clone().log_scale(), 0.0..e_hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("wall time [s]")
        .y_desc("|packing density error|, +- standard error")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(DashedLineSeries::new(
            [(wall_range.start, 0.01), (wall_range.end, 0.01)],
            6,
            4,
            BLACK.mix(0.5).stroke_width(1),
        ))
        .map_err(err)?;
    for (k, o) in options.iter().enumerate() {
        let c = colour(k);
        // The lowest three levels sit a little to the right so that the two bars stay apart.
        let shifted = o.wall_time_s * 1.06;
        let bar = |x: f64, (m, s): (f64, f64), style: ShapeStyle| {
            ErrorBar::new_vertical(x, (m.abs() - s).max(0.0), m.abs(), m.abs() + s, style, 8)
        };
        chart.draw_series([bar(o.wall_time_s, o.worst_level, c.stroke_width(2))]).map_err(err)?;
        chart.draw_series([bar(shifted, o.lowest_three, c.stroke_width(1))]).map_err(err)?;
        chart.draw_series([TriangleMarker::new((shifted, o.lowest_three.0.abs()), 7, c.filled())]).map_err(err)?;
        chart
            .draw_series([Circle::new((o.wall_time_s, o.worst_level.0.abs()), 6, c.filled())])
            .map_err(err)?
            .label(o.label.clone())
            .legend(move |(x, y)| Circle::new((x + 8, y), 5, c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;

    if with_eq23 {
        let values: Vec<f64> = options.iter().filter_map(|o| o.overlap_history).map(|e| e.max(1e-4)).collect();
        let (lo, hi) = values.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let mut chart = ChartBuilder::on(&panels[1])
            .caption("(a) finest adhesive pair against Eq 23", ("sans-serif", 18))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(wall_range.log_scale(), (lo / 2.0..hi * 2.0).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("wall time [s]")
            .y_desc("overlap history error / final overlap")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for (k, (o, v)) in options.iter().zip(values).enumerate() {
            chart.draw_series([Circle::new((o.wall_time_s, v), 6, colour(k).filled())]).map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{} is not a PNG", path.display());
        let word = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
        (word(16), word(20))
    }

    #[test]
    fn the_speed_plot_has_the_eq23_panel_only_when_every_option_has_its_error() {
        let option = |label: &str, wall: f64, eq23: Option<f64>| SpeedOption {
            label: label.to_string(),
            wall_time_s: wall,
            worst_level: (-0.02, 0.005),
            lowest_three: (0.004, 0.0),
            overlap_history: eq23,
        };
        let dir = std::env::temp_dir().join(format!("cemdem-speed-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (both, packing_only) = (dir.join("both.png"), dir.join("packing.png"));
        let options = [option("reference", 400.0, Some(0.007)), option("fast", 5.0, Some(0.9))];
        speed_against_error(&both, "both panels", &options).unwrap();
        let options = [option("reference", 400.0, None), option("fast", 5.0, Some(0.9))];
        speed_against_error(&packing_only, "packing only", &options).unwrap();
        assert_eq!(png_size(&both), (1400, 640));
        assert_eq!(png_size(&packing_only), (800, 640));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
