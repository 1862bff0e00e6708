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
