//! Recordings: round trip, an independent reader, resume, interruption, Rerun, replay.

mod common;

use common::{Capture, cemdem, ok};

use cemdem::frame::Frame;
use cemdem::record::mcap_writer::McapRecorder;
use cemdem::record::{Observer, reader};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const SCENE: &str = common::SMALL_MIX;

fn frames(path: &Path) -> Vec<Frame> {
    let mut all = Vec::new();
    reader::read(path, |_, f| {
        all.push(f);
        ControlFlow::Continue(())
    })
    .unwrap_or_else(|e| panic!("{e}"));
    all
}

#[test]
fn a_recording_decodes_back_to_the_simulated_state_exactly() {
    let path = common::write_scene("roundtrip", SCENE, None);
    let (scene, mut sim) = common::simulation(&path);
    let out = path.with_file_name("run.mcap");
    let mut header = cemdem::record::RunHeader::new(&scene, sim.particles());
    header.metadata.insert("seed".into(), "11".into());
    let mut archive: Vec<Box<dyn Observer>> = vec![Box::new(McapRecorder::create(&out, &header).unwrap())];
    let captured = Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut capture: Vec<Box<dyn Observer>> = vec![Box::new(Capture::frames(captured.clone()))];
    let end = sim.step + 12000;
    cemdem::runner::run(&mut sim, &scene, end, &mut archive, &mut capture, &AtomicBool::new(false), &mut |_| {})
        .unwrap();
    archive[0].finish().unwrap();
    let live = captured.lock().unwrap().clone();
    let recorded = frames(&out);
    assert!(recorded.len() >= 3);
    assert_eq!(recorded.len(), live.len());
    for (a, b) in recorded.iter().zip(&live) {
        assert_eq!(a, b.as_ref(), "frame at step {} differs", a.step);
    }
    assert!(recorded.last().unwrap().contacts.iter().any(|c| c.gap < 0.0));
    let rec = reader::read(&out, |_, _| ControlFlow::Continue(())).unwrap();
    assert_eq!(rec.scene().unwrap().1, scene.source);
    assert_eq!(rec.metadata["seed"], "11");
    assert_eq!(rec.particles, sim.particles());
}

#[test]
fn the_python_mcap_reader_decodes_every_channel() {
    let path = common::write_scene("python", SCENE, None);
    let out = path.with_file_name("run.mcap");
    let json: serde_json::Value = serde_json::from_str(&ok(&cemdem(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "1500",
        "--quiet",
        "--json",
    ])))
    .unwrap();
    let py = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_mcap.py"))
        .arg(&out)
        .output()
        .expect("python3 runs");
    assert!(py.status.success(), "python reader failed: {}", String::from_utf8_lossy(&py.stderr));
    let s: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
    let last = frames(&out).pop().unwrap();
    for topic in ["/particles", "/particle_table", "/contacts", "/stats", "/events"] {
        assert!(s["topics"][topic].as_u64().unwrap() >= 1, "{topic} missing: {s}");
    }
    let xs: Vec<f64> = s["last"]["x"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(xs, last.position.iter().map(|p| p[0]).collect::<Vec<_>>());
    let gaps: Vec<f64> = s["last"]["gap_m"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(gaps, last.contacts.iter().map(|c| c.gap).collect::<Vec<_>>());
    assert_eq!(s["last"]["step"].as_u64().unwrap(), last.step);
    assert_eq!(s["last"]["event"], "finished");
    assert_eq!(s["attachments"][0]["text"].as_str().unwrap(), std::fs::read_to_string(&path).unwrap());
    assert_eq!(s["metadata"]["cemdem.run"]["seed"], "11");
    assert_eq!(json["recording"].as_str().unwrap(), out.to_str().unwrap());
}

#[test]
fn resuming_reproduces_the_uninterrupted_run_bit_for_bit() {
    let path = common::write_scene("resume", SCENE, None);
    let dir = path.parent().unwrap();
    let (full, half, rest) = (dir.join("full.mcap"), dir.join("half.mcap"), dir.join("rest.mcap"));
    // The frame interval is 0.0005 s; the stable dt makes 1200 steps a whole number of frames.
    let (scene, model) = common::load(&path);
    let frame_every = cemdem::runner::Cadence::of(&scene, model.dt).frame_every;
    let n = (600 / frame_every + 1) * frame_every;
    ok(&cemdem(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        full.to_str().unwrap(),
        "--steps",
        &(2 * n).to_string(),
        "--quiet",
    ]));
    ok(&cemdem(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        half.to_str().unwrap(),
        "--steps",
        &n.to_string(),
        "--quiet",
        "--threads",
        "1",
    ]));
    ok(&cemdem(&[
        "run",
        "--resume",
        half.to_str().unwrap(),
        "--out",
        rest.to_str().unwrap(),
        "--steps",
        &n.to_string(),
        "--quiet",
    ]));
    let a = frames(&full).pop().unwrap();
    let b = frames(&rest).pop().unwrap();
    assert_eq!(a.step, 2 * n);
    assert_eq!(a, b);
}

/// The committed paper states are made this way: `--resume REC --steps 0` writes a recording
/// of REC's last frame alone, and `replay --export-start` turns a frame into a start CSV.
/// A recording written before a time-step rule tightened resumes at its own step, with a
/// warning: `tests/data/high-speed-impact-4cb43d0.mcap` is 3,000 steps of
/// `configs/hard/high-speed-impact.toml` by the engine of 4cb43d0, at 4.32e-8 s, past the
/// 2.46e-8 s that the double layer's wall now asks of a start at 0.5 m/s. The warning names
/// the recording, and the copy of its scene that the run makes is gone when it ends.
#[test]
fn a_recording_from_before_a_tighter_step_rule_resumes_at_its_own_step() {
    let old = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/high-speed-impact-4cb43d0.mcap");
    let dir = common::temp_dir("resume-old");
    let out = dir.join("resumed.mcap");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_cemdem"))
        .args(["run", "--resume", old, "--out", out.to_str().unwrap(), "--quiet", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Where the run re-creates the recording's scene, and must not leave it.
    let files = std::env::temp_dir().join(format!("cemdem-resume-{}", child.id()));
    let run = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(!files.exists(), "{} left behind", files.display());
    assert!(
        stderr.contains(&format!("{old}: warning: dt = 4.3214e-8 s exceeds the stable step 2.4639e-8 s")),
        "{stderr}"
    );
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(summary["end"], "finished", "{summary}");
    assert_eq!(frames(&out)[0].step, 3000);
    let info = common::cemdem(&["info", out.to_str().unwrap(), "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(info["metadata"]["dt_s"], "4.321356711082268e-8", "{}", info["metadata"]);
}

#[test]
fn a_last_frame_recording_and_a_start_csv_hold_the_last_frame_exactly() {
    let path = common::write_scene("last-frame", SCENE, None);
    let dir = path.parent().unwrap();
    let (run, last, csv) = (dir.join("run.mcap"), dir.join("last.mcap"), dir.join("bed.csv"));
    ok(&cemdem(&["run", path.to_str().unwrap(), "--out", run.to_str().unwrap(), "--steps", "700", "--quiet"]));
    ok(&cemdem(&[
        "run",
        "--resume",
        run.to_str().unwrap(),
        "--out",
        last.to_str().unwrap(),
        "--steps",
        "0",
        "--quiet",
    ]));
    let (a, b) = (frames(&run).pop().unwrap(), frames(&last));
    assert_eq!(b.len(), 1);
    assert_eq!(a, b[0]);
    ok(&cemdem(&["replay", last.to_str().unwrap(), "--export-start", csv.to_str().unwrap()]));
    let again = cemdem(&["replay", last.to_str().unwrap(), "--export-start", csv.to_str().unwrap()]);
    assert!(!again.status.success(), "an existing CSV is never overwritten");
    let restart = common::write_scene(
        "last-frame-restart",
        &SCENE.replace("[box]", "[start]\ncsv = \"start.csv\"\n[box]"),
        Some(&std::fs::read_to_string(&csv).unwrap()),
    );
    let (scene, _) = common::load(&restart);
    let seeded = cemdem::scene::insertion::insert(&scene).unwrap();
    assert_eq!(seeded.len(), a.position.len());
    for (s, (x, v)) in seeded.iter().zip(a.position.iter().zip(&a.velocity)) {
        assert_eq!((s.position, s.velocity), (*x, *v));
    }
}

#[test]
fn recordings_are_never_overwritten() {
    let path = common::write_scene("overwrite", SCENE, None);
    let out = path.with_file_name("run.mcap");
    ok(&cemdem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--steps", "10", "--quiet"]));
    let before = std::fs::read(&out).unwrap();
    let again = cemdem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--steps", "10", "--quiet"]);
    assert!(!again.status.success());
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("exists already"),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(std::fs::read(&out).unwrap(), before);
}

/// Runs the long scene, sends it `signal` after 1.5 s and checks the recording it leaves.
fn interrupted_by(signal: &str) {
    let path =
        common::write_scene(&format!("sig{signal}"), &SCENE.replace("duration_s = 0.05", "duration_s = 100.0"), None);
    let out = path.with_file_name("run.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_cemdem"))
        .args(["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{signal}");
    let rec = reader::read(&out, |_, _| ControlFlow::Continue(())).unwrap_or_else(|e| panic!("{e}"));
    assert!(rec.frames >= 2);
    assert_eq!(rec.end().unwrap().3, "interrupted (SIGINT, SIGTERM or SIGHUP)");
    let py = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_mcap.py"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(py.status.success(), "{signal}: {}", String::from_utf8_lossy(&py.stderr));
}

#[test]
fn an_interrupted_run_leaves_a_finished_readable_recording() {
    interrupted_by("INT");
}

/// A batch scheduler's time limit (SIGTERM) or a closed terminal (SIGHUP) ends a run as Ctrl-C does.
#[test]
fn a_terminated_or_hung_up_run_leaves_a_finished_readable_recording() {
    interrupted_by("TERM");
    interrupted_by("HUP");
}

#[test]
fn replay_of_a_fresh_recording_gives_the_live_summary() {
    let path = common::write_scene("replay", SCENE, None);
    let out = path.with_file_name("run.mcap");
    let live: serde_json::Value = serde_json::from_str(&ok(&cemdem(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "3000",
        "--quiet",
        "--json",
    ])))
    .unwrap();
    let replay: serde_json::Value =
        serde_json::from_str(&ok(&cemdem(&["replay", out.to_str().unwrap(), "--json"]))).unwrap();
    let levels = replay["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 7);
    for (a, b) in live["packing"].as_array().unwrap().iter().zip(levels) {
        for key in ["z_min_m", "z_max_m", "packing_density"] {
            assert_eq!(a[key], b[key], "{key}");
        }
    }
    assert_eq!(live["mean_coordination"], replay["mean_coordination"]);
    assert_eq!(live["clusters"], replay["clusters"]);
    assert_eq!(replay["particles"], 55);
    for key in ["frame", "sim_time_s", "area_m2"] {
        assert!(!replay[key].is_null(), "{key}");
    }
}

/// A recording cut short (a killed run, a full disk) is read up to its last complete frame:
/// `replay`, `info` and `run --resume` say what was lost and carry on with what is there.
#[test]
fn a_truncated_recording_is_read_to_its_last_complete_frame_and_says_what_was_lost() {
    let path = common::write_scene("truncated", SCENE, None);
    let out = path.with_file_name("run.mcap");
    ok(&cemdem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--steps", "3000", "--quiet"]));
    let bytes = std::fs::read(&out).unwrap();
    let cut: PathBuf = path.with_file_name("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let r = cemdem(&["replay", cut.to_str().unwrap()]);
    let (stdout, err) = (ok(&r), String::from_utf8_lossy(&r.stderr).into_owned());
    assert!(err.contains("cut.mcap") && err.contains("ends early") && err.contains("is lost"), "{err}");
    assert!(stdout.contains("mean coordination") && stdout.contains("phi ="), "{stdout}");
    let info: serde_json::Value =
        serde_json::from_str(&ok(&cemdem(&["info", cut.to_str().unwrap(), "--json"]))).unwrap();
    assert!(info["frames"].as_u64().unwrap() >= 1 && info["lost"].is_string(), "{info}");
    let resumed = path.with_file_name("resumed.mcap");
    let r = cemdem(&[
        "run",
        "--resume",
        cut.to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
        "--steps",
        "10",
        "--quiet",
    ]);
    ok(&r);
    assert!(String::from_utf8_lossy(&r.stderr).contains("resuming from the last complete frame"));
    let garbage = path.with_file_name("garbage.mcap");
    std::fs::write(&garbage, b"not an mcap file at all").unwrap();
    let r = cemdem(&["info", garbage.to_str().unwrap()]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("garbage.mcap"));
}

fn rerun_cli() -> Option<PathBuf> {
    let out = Command::new("rerun").arg("--version").output().ok()?;
    out.status.success().then(|| PathBuf::from("rerun"))
}

#[test]
fn an_rrd_passes_rerun_verify_and_a_live_stream_reaches_a_real_receiver() {
    let rerun = rerun_cli().expect("the rerun CLI (pip install rerun-sdk==0.36.3, tests/setup.sh) must be on PATH");
    let path = common::write_scene("rerun", SCENE, None);
    let rrd = path.with_file_name("run.rrd");
    let out = path.with_file_name("run.mcap");
    ok(&cemdem(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "1000",
        "--quiet",
        "--rrd",
        rrd.to_str().unwrap(),
    ]));
    let verify = Command::new(&rerun).args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    assert!(
        verify.status.success(),
        "rerun rrd verify: {}{}",
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );

    let port = 19876 + (std::process::id() % 1000) as u16;
    let mut receiver = Command::new(&rerun).args(["--test-receive", "--port", &port.to_string()]).spawn().unwrap();
    std::thread::sleep(std::time::Duration::from_secs(3));
    let out2 = path.with_file_name("run2.mcap");
    ok(&cemdem(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--steps",
        "1000",
        "--quiet",
        "--connect",
        &format!("rerun+http://127.0.0.1:{port}/proxy"),
    ]));
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let status = loop {
        if let Some(s) = receiver.try_wait().unwrap() {
            break s;
        }
        if std::time::Instant::now() > deadline {
            receiver.kill().unwrap();
            panic!("rerun --test-receive got nothing within 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    };
    assert!(status.success());
}

#[test]
fn forces_json_has_exactly_the_documented_keys() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml");
    let v: serde_json::Value = serde_json::from_str(&ok(&cemdem(&[
        "forces",
        scene,
        "--pair",
        "clinker,1",
        "--radii",
        "0.8,0.8",
        "--distances-nm",
        "-1,0,1,10",
        "--json",
    ])))
    .unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(
        keys,
        [
            "collision_time_s",
            "cutoff_m",
            "damping_kg_per_s",
            "dt_stable_s",
            "hamaker_j",
            "inertial_stokes_time_s",
            "kappa_per_m",
            "pair",
            "radii_m",
            "rows",
            "stiffness_n_per_m",
            "stokes_time_s",
            "wall_adhesion_in_contact_n",
            "wall_cutoff_m"
        ]
    );
    assert_eq!(v["pair"], serde_json::json!(["clinker", "clinker"]));
    // The paper scene's walls do not attract; clinker walls pull twice as hard as a clinker
    // sphere of the same radius at contact (R_eff = R against R / 2), to the Derjaguin limit.
    assert!(v["wall_adhesion_in_contact_n"].is_null() && v["wall_cutoff_m"].is_null(), "{v}");
    let walls: serde_json::Value = serde_json::from_str(&ok(&cemdem(&[
        "forces",
        scene,
        "--pair",
        "clinker,clinker",
        "--radii",
        "0.8,0.8",
        "--set",
        "walls.material=\"clinker\"",
        "--json",
    ])))
    .unwrap();
    let pull = walls["wall_adhesion_in_contact_n"].as_f64().unwrap();
    let pair = walls["rows"][1]["f_adh_n"].as_f64().unwrap();
    assert!((pull / pair - 2.0).abs() < 0.01, "{pull:e} N at the wall against {pair:e} N for the pair");
    assert!(walls["wall_cutoff_m"].as_f64().unwrap() > v["cutoff_m"].as_f64().unwrap());
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let mut row_keys: Vec<&str> = rows[0].as_object().unwrap().keys().map(String::as_str).collect();
    row_keys.sort();
    assert_eq!(row_keys, ["d_m", "f_adh_n", "f_edl_n", "f_vdw_n"]);
    // In overlap the applied force is held at its contact value.
    assert_eq!(rows[0]["f_adh_n"], rows[1]["f_adh_n"]);
    let bad = cemdem(&["forces", scene, "--pair", "clinker,basalt", "--radii", "0.8,0.8"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown material 'basalt'"));
    let bad = cemdem(&["forces", scene, "--pair", "clinker,clinker", "--radii", "-0.8,0.8"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--radii: both radii must be > 0"));
}

/// Replaying streams: memory stays near a few frames whatever the number of frames.
#[test]
fn replay_memory_does_not_grow_with_the_number_of_frames() {
    let path =
        common::write_scene("stream", &SCENE.replace("frame_interval_s = 0.0005", "frame_interval_s = 0.00001"), None);
    let (short, long) = (path.with_file_name("short.mcap"), path.with_file_name("long.mcap"));
    ok(&cemdem(&["run", path.to_str().unwrap(), "--out", short.to_str().unwrap(), "--steps", "2000", "--quiet"]));
    ok(&cemdem(&["run", path.to_str().unwrap(), "--out", long.to_str().unwrap(), "--steps", "40000", "--quiet"]));
    let peak = |rec: &Path| -> u64 {
        let script = format!(
            "import resource, subprocess, sys\nsubprocess.run([{:?}, 'replay', {:?}, '--every', '1', '--csv'], check=True, stdout=subprocess.DEVNULL)\nprint(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)",
            env!("CARGO_BIN_EXE_cemdem"),
            rec.to_str().unwrap()
        );
        let out = Command::new("python3").args(["-c", &script]).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).trim().parse().unwrap()
    };
    let (small, large) = (peak(&short), peak(&long));
    let bytes = |p: &Path| std::fs::metadata(p).unwrap().len();
    // 19 times the frames; zstd makes the file about 10 times larger.
    assert!(bytes(&long) > 8 * bytes(&short), "the long recording must be much larger");
    assert!(
        (large as f64) < 1.3 * small as f64 + 4096.0,
        "peak RSS {small} kB for the short recording, {large} kB for the long one"
    );
}

#[test]
fn replay_draws_plots_and_time_series() {
    let path = common::write_scene("plots", SCENE, None);
    let out = path.with_file_name("run.mcap");
    ok(&cemdem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--steps", "5000", "--quiet"]));
    let (png, series) = (path.with_file_name("packing.png"), path.with_file_name("series.png"));
    let v: serde_json::Value = serde_json::from_str(&ok(&cemdem(&[
        "replay",
        out.to_str().unwrap(),
        out.to_str().unwrap(),
        "--every",
        "1",
        "--json",
        "--plot",
        png.to_str().unwrap(),
    ])))
    .unwrap();
    let frames = reader::read(&out, |_, _| ControlFlow::Continue(())).unwrap().frames as usize;
    assert_eq!(v.as_array().unwrap()[0]["series"].as_array().unwrap().len(), frames);
    ok(&cemdem(&["replay", out.to_str().unwrap(), "--every", "2", "--plot-series", series.to_str().unwrap()]));
    for p in [&png, &series] {
        assert!(std::fs::read(p).unwrap().starts_with(b"\x89PNG"), "{}", p.display());
    }
    let rrd = path.with_file_name("replay.rrd");
    ok(&cemdem(&["replay", out.to_str().unwrap(), "--rrd", rrd.to_str().unwrap()]));
    let verify = Command::new("rerun").args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    assert!(verify.status.success());
}

/// `cemdem run ... | head`: the reader goes away before the summary is printed. The run still
/// finishes its recording and exits as it would have, without a panic on the broken pipe.
#[test]
fn a_run_whose_reader_went_away_ends_cleanly_with_its_recording() {
    let dir = std::env::temp_dir().join(format!("cemdem-closed-pipe-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/hard/smallest-pair.toml");
    let out = dir.join("run.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_cemdem"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Closing the read end now makes the summary's write fail with EPIPE.
    drop(child.stdout.take());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success() && !stderr.contains("panicked"), "{:?}: {stderr}", done.status);
    assert!(!frames(&out).is_empty(), "the recording holds frames");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `kill -9` of a run: every frame recorded more than about a second before the kill is in
/// its file (each frame's chunk is closed as it is written), and the file
/// reads, replays and resumes.
#[test]
fn a_run_killed_by_sigkill_keeps_its_frames_up_to_about_a_second_before() {
    let quick = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/quick.toml");
    let dir = common::temp_dir("sigkill");
    let out = dir.join("killed.mcap");
    let mut child = Command::new(env!("CARGO_BIN_EXE_cemdem"))
        .args(["run", quick, "--out", out.to_str().unwrap(), "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(4));
    child.kill().unwrap();
    child.wait().unwrap();
    let info: serde_json::Value =
        serde_json::from_str(&ok(&cemdem(&["info", out.to_str().unwrap(), "--json"]))).unwrap();
    let frames = info["frames"].as_u64().unwrap();
    // The quick scene records a frame every 0.01 s of simulated time, a few per second of wall
    // time here; before frames were closed one by one, a run this short kept none.
    assert!(frames >= 2, "{frames} frames after 4 s: {info}");
    assert!(info["lost"].is_string() && info["end"].as_str().unwrap().contains("killed"), "{info}");
    ok(&cemdem(&["replay", out.to_str().unwrap()]));
}

/// The reader never panics on a damaged recording: cut at every offset, or with one bit
/// flipped at every offset, it returns the frames before the damage or an error.
#[test]
fn the_reader_survives_truncation_and_bit_flips_at_every_offset() {
    for seed in [11, 12] {
        survives_damage_at_every_offset(seed);
    }
}

fn survives_damage_at_every_offset(seed: u64) {
    let body = SCENE
        .replace("count = 50", "count = 6")
        .replace("count = 5", "count = 1")
        .replace("seed = 11", &format!("seed = {seed}"));
    let path = common::write_scene("fuzz-reader", &body, None);
    let out = path.with_file_name("small.mcap");
    ok(&cemdem(&["run", path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--steps", "400", "--quiet"]));
    let bytes = std::fs::read(&out).unwrap();
    let whole = frames(&out).len();
    assert!(whole >= 2, "{whole} frames");
    let damaged = path.with_file_name("damaged.mcap");
    let read = |data: &[u8]| {
        std::fs::write(&damaged, data).unwrap();
        let outcome = std::panic::catch_unwind(|| {
            reader::read_salvaging(&damaged, |_, _| ControlFlow::Continue(())).map(|(rec, _)| rec.frames)
        });
        outcome.unwrap_or_else(|_| panic!("the reader panicked on {} bytes", data.len()))
    };
    let (mut salvaged, mut refused) = (0, 0);
    for cut in 0..bytes.len() {
        match read(&bytes[..cut]) {
            Ok(n) => {
                assert!(n as usize <= whole);
                salvaged += 1;
            }
            Err(_) => refused += 1,
        }
    }
    for at in 0..bytes.len() {
        let mut flipped = bytes.clone();
        flipped[at] ^= 1 << (at % 8);
        match read(&flipped) {
            Ok(n) => assert!(n as usize <= whole),
            Err(_) => refused += 1,
        }
    }
    eprintln!(
        "{} bytes: {salvaged} truncations read up to their last frame, {refused} damaged files refused",
        bytes.len()
    );
    assert!(salvaged > bytes.len() / 2, "most cuts keep the particle table and what follows");
}
