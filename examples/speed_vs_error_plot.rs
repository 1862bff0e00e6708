//! The speed-against-error plot of `bench/reduced-paper-study.sh`, from the study's summary.
//!
//!     cargo run --release --example speed_vs_error_plot -- recordings/study/study.json docs/speed-vs-error.png "title"

use anyhow::{Context, Result, bail};
use cemdem::analysis::plot::{SpeedOption, speed_against_error};
use serde_json::Value;
use std::path::Path;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [summary, png, title] = args.as_slice() else {
        bail!("usage: speed_vs_error_plot STUDY.json OUT.png TITLE");
    };
    let text = std::fs::read_to_string(summary).with_context(|| format!("reading {summary}"))?;
    let study: Value = serde_json::from_str(&text).with_context(|| format!("{summary}: not JSON"))?;
    let number = |o: &Value, key: &str| -> Result<f64> {
        o[key].as_f64().with_context(|| format!("{summary}: option {}: key `{key}` is not a number", o["option"]))
    };
    // A study of one seed has no standard errors; the script writes them as null.
    let error = |o: &Value, key: &str| -> Result<(f64, f64)> {
        Ok((number(o, key)?, o[format!("{key}_se")].as_f64().unwrap_or(0.0)))
    };
    let options = study["options"]
        .as_array()
        .with_context(|| format!("{summary}: no `options` array"))?
        .iter()
        .map(|o| {
            Ok(SpeedOption {
                label: o["option"].as_str().unwrap_or("?").to_string(),
                wall_time_s: number(o, "wall_time_s")?,
                worst_level: error(o, "max_level_error")?,
                lowest_three: error(o, "lowest_three_error")?,
                overlap_history: o["overlap_history_error"].as_f64(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    speed_against_error(Path::new(png), title, &options)?;
    println!("plot: {png}");
    Ok(())
}
