//! `cemdem info`: what a recording holds.

use anyhow::Result;
use cemdem::record::reader;
use serde_json::json;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    recording: PathBuf,
    /// One JSON object.
    #[arg(long)]
    json: bool,
}

pub fn main(args: Args) -> Result<ExitCode> {
    let (rec, lost) = reader::read_salvaging(&args.recording, |_, _| ControlFlow::Continue(()))?;
    if let Some(lost) = &lost {
        eprintln!("warning: {lost}");
    }
    let meta = |k: &str| rec.metadata.get(k).cloned().unwrap_or_else(|| "?".into());
    let end =
        rec.end().map(|e| format!("{}: {}", e.2, e.3)).unwrap_or_else(|| "no end event (the run was killed)".into());
    let scene_file = rec.scene().map(|s| s.0.to_string()).unwrap_or_default();
    if args.json {
        let out = json!({
            "recording": args.recording.display().to_string(),
            "scene_name": meta("scene_name"),
            "scene_file": scene_file,
            "cemdem_version": meta("cemdem_version"),
            "git_commit": meta("git_commit"),
            "seed": meta("seed"),
            "particles": rec.particles.len(),
            "materials": rec.material_names,
            "frames": rec.frames,
            "sim_time_span_s": rec.time_span.map(|(a, b)| vec![a, b]),
            "channels": rec.channels.iter().map(|(t, (n, b))| json!({"topic": t, "messages": n, "bytes": b})).collect::<Vec<_>>(),
            "end": end,
            "lost": lost,
            "events": rec.events.iter().map(|e| json!({"step": e.0, "time_s": e.1, "kind": e.2, "message": e.3})).collect::<Vec<_>>(),
            "metadata": rec.metadata,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("recording   {}", args.recording.display());
        println!("scene       {} (attached as {scene_file})", meta("scene_name"));
        println!("cemdem      {} (commit {})", meta("cemdem_version"), meta("git_commit"));
        println!("seed        {}", meta("seed"));
        println!("particles   {}", rec.particles.len());
        println!("materials   {}", rec.material_names.join(", "));
        println!("dt          {} s", meta("dt_s"));
        println!("frames      {}", rec.frames);
        if let Some((a, b)) = rec.time_span {
            println!("sim time    {a:.6e} s to {b:.6e} s");
        }
        println!("channels");
        for (t, (n, b)) in &rec.channels {
            println!("  {t:<16} {n:>8} messages {b:>14} bytes");
        }
        println!("ended       {end}");
    }
    Ok(ExitCode::SUCCESS)
}
