//! Watching a run live: the Rerun view in a real browser, the live cadence apart from the
//! archive, and a viewer that stops reading.

mod common;

use cemdem::record::{Observer, reader};
use common::Capture;
use std::ops::ControlFlow;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const PAPER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper.toml");

/// The small mix with a frame every 0.2 ms: about ten frames in the 12,000 steps below.
fn scene() -> String {
    common::SMALL_MIX.replace("frame_interval_s = 0.0005", "frame_interval_s = 0.0002")
}

/// Live glimpses break the run into short runs of steps and read the state between them: the
/// archived frames stay the same bits, central and frictional.
#[test]
fn glimpses_for_a_live_view_leave_the_run_unchanged_bit_for_bit() {
    for extra in ["", "[contact]\nsliding_friction = 0.5\nrolling_friction = 0.1\n"] {
        let path = common::write_scene("glimpses", &format!("{}{extra}", scene()), None);
        let run = |glimpse: bool| {
            let (scene, mut sim) = common::simulation(&path);
            let frames = Arc::new(Mutex::new(Vec::new()));
            let count = Arc::new(AtomicU64::new(0));
            let mut archive: Vec<Box<dyn Observer>> = vec![Box::new(Capture::frames(frames.clone()))];
            let mut live: Vec<Box<dyn Observer>> = Vec::new();
            if glimpse {
                live.push(Box::new(Capture {
                    frames: Arc::new(Mutex::new(Vec::new())),
                    glimpses: Some(count.clone()),
                }));
            }
            let end = sim.step + 12000;
            cemdem::runner::run(&mut sim, &scene, end, &mut archive, &mut live, &AtomicBool::new(false), &mut |_| {})
                .unwrap();
            let frames = frames.lock().unwrap().clone();
            (frames, count.load(Ordering::Relaxed))
        };
        let ((plain, none), (watched, glimpses)) = (run(false), run(true));
        assert_eq!(none, 0);
        assert!(glimpses > 1000, "a glimpse after every run of steps: {glimpses}");
        assert!(plain.len() >= 5, "{} frames", plain.len());
        assert!(plain.last().unwrap().contacts.iter().any(|c| c.gap < 0.0), "no contact at the end");
        assert_eq!(plain.len(), watched.len());
        for (a, b) in plain.iter().zip(&watched) {
            assert_eq!(a, b, "frame at step {} differs with glimpses ({extra:?})", a.step);
        }
    }
}

fn spawn_run(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_cemdem"))
        .args(["run", PAPER, "--out", dir.join("run.mcap").to_str().unwrap(), "--quiet"])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Interrupts `run` like Ctrl-C and returns its exit code and standard error.
fn interrupt(mut run: Child) -> (Option<i32>, String) {
    Command::new("kill").args(["-INT", &run.id().to_string()]).status().unwrap();
    let status = run.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(run.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    (status.code(), stderr)
}

/// The paper scene in the web viewer, in headless Chromium: the page connects to the run, the
/// 3-D view takes most of the window, and the particles' material colours cover a clear part
/// of it. On the viewer's own layout (a grid of a dozen tiles, a 3-D tile in metres showing a
/// dot) the view took a twelfth of the window and the colours under 2 % of it.
#[test]
fn the_web_viewer_shows_the_paper_scene_in_one_large_3d_view() {
    let dir = common::temp_dir("web");
    let base = 21000 + (std::process::id() % 1000) as u16 * 2;
    let (grpc, web) = (base, base + 1);
    let run = spawn_run(&dir, &["--serve", &grpc.to_string(), "--web", &web.to_string()]);
    std::thread::sleep(Duration::from_secs(4));
    let url = format!("http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&renderer=webgl");
    let shot = dir.join("viewer.png");
    let browser = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/web_viewer.py"))
        .args([&url, shot.to_str().unwrap(), "30"])
        .output()
        .unwrap();
    let (code, stderr) = interrupt(run);
    assert!(stderr.contains(&format!("http://127.0.0.1:{web}/?url=")), "the run prints the URL to open: {stderr}");
    assert!(browser.status.success(), "browser: {}", String::from_utf8_lossy(&browser.stderr));
    let seen: serde_json::Value = serde_json::from_slice(&browser.stdout).unwrap();
    assert_eq!(seen["title"], "Rerun Viewer");
    let hosts: Vec<&str> = seen["hosts"].as_array().unwrap().iter().map(|h| h.as_str().unwrap()).collect();
    assert!(hosts.contains(&format!("127.0.0.1:{grpc}").as_str()), "the viewer did not contact the run: {hosts:?}");
    // The material colours of the view (Okabe-Ito orange, sky blue, bluish green).
    let measured = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/viewer_screenshot.py"))
        .args([shot.to_str().unwrap(), "230,159,0", "86,180,233", "0,158,115"])
        .output()
        .unwrap();
    assert!(measured.status.success(), "{}", String::from_utf8_lossy(&measured.stderr));
    let m: serde_json::Value = serde_json::from_slice(&measured.stdout).unwrap();
    let area = m["view_width_fraction"].as_f64().unwrap() * m["view_height_fraction"].as_f64().unwrap();
    let colours: f64 = m["material_fractions"].as_array().unwrap().iter().map(|f| f.as_f64().unwrap()).sum();
    assert!(area > 0.5, "the 3-D view takes {area:.2} of the window: {m} ({})", shot.display());
    assert!(colours > 0.04, "material colours cover {colours:.3} of the window: {m} ({})", shot.display());
    assert_eq!(code, Some(130));
    assert!(reader::read(&dir.join("run.mcap"), |_, _| ControlFlow::Continue(())).is_ok());
}

/// Rows of particle positions in an .rrd, from `rerun rrd print`.
fn position_updates(rrd: &Path) -> u64 {
    let out = Command::new("rerun").args(["rrd", "print"]).arg(rrd).output().expect("the rerun CLI (tests/setup.sh)");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.contains("/world_um/particles - data columns: [Points3D:positions]"))
        .map(|l| {
            let rows = l.split(" with ").nth(1).and_then(|r| r.split(' ').next()).unwrap();
            rows.parse::<u64>().unwrap()
        })
        .sum()
}

/// A minute of the paper scene saved as .rrd holds at least one position update per second of
/// wall time, though the archive's frames come every 0.01 s simulated (in this test's minute: 4
/// frames on the host of 2026-12-24, at most 3 on slower ones): the archive keeps its cadence,
/// whatever the host's speed.
#[test]
fn a_minute_of_the_paper_scene_in_an_rrd_updates_positions_every_second() {
    let dir = common::temp_dir("rrd-rate");
    let rrd = dir.join("live.rrd");
    let started = Instant::now();
    let run = spawn_run(&dir, &["--rrd", rrd.to_str().unwrap()]);
    std::thread::sleep(Duration::from_secs(60));
    let (code, stderr) = interrupt(run);
    let wall = started.elapsed().as_secs_f64();
    assert_eq!(code, Some(130), "{stderr}");
    let verify = Command::new("rerun").args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    assert!(
        verify.status.success(),
        "an interrupted run's .rrd is finished: {}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let updates = position_updates(&rrd);
    assert!(updates as f64 >= wall, "{updates} position updates in {wall:.1} s of wall time");
    let frames = reader::read(&dir.join("run.mcap"), |_, _| ControlFlow::Continue(())).unwrap().frames;
    assert!(
        (frames as f64) < updates as f64 / 4.0,
        "the archive keeps its own cadence: {frames} frames against {updates} live updates"
    );
}

/// A viewer that stops reading (SIGSTOP) fills the stream's buffers: the run drops live updates
/// instead of waiting, finishes, and computes the same archive as without a viewer. One that
/// vanishes (SIGKILL) mid-run does not stop it either.
#[test]
fn a_stopped_or_vanished_viewer_does_not_hold_the_run() {
    let port = 23000 + (std::process::id() % 1000) as u16 * 2;
    let receiver = |port: u16| {
        let r = Command::new("rerun")
            .args(["--test-receive", "--port", &port.to_string()])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_secs(3));
        r
    };
    let steps = ["--steps", "60000", "--live-rate", "500"];
    let base = common::temp_dir("viewerless");
    ok_run(&base, &steps[..2], "");
    for (k, vanish) in [false, true].into_iter().enumerate() {
        let port = port + k as u16;
        let mut viewer = receiver(port);
        // The CLI is a Python wrapper around the receiver: stop or kill the whole group.
        let pids =
            String::from_utf8(Command::new("pgrep").args(["-f", &format!("--port {port}")]).output().unwrap().stdout)
                .unwrap();
        let signal = |sig: &str| {
            for pid in pids.split_whitespace() {
                Command::new("kill").args([sig, pid]).status().unwrap();
            }
        };
        signal("-STOP");
        if vanish {
            let pids = pids.clone();
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_secs(2));
                for pid in pids.split_whitespace() {
                    let _ = Command::new("kill").args(["-KILL", pid]).status();
                }
            });
        }
        let dir = common::temp_dir("stalled-viewer");
        let url = format!("rerun+http://127.0.0.1:{port}/proxy");
        let stderr = ok_run(&dir, &[&steps[..], &["--connect", &url]].concat(), "with a stalled viewer");
        if !vanish {
            assert!(stderr.contains("updates dropped"), "a viewer that reads nothing must cost updates: {stderr}");
        }
        signal("-KILL");
        let _ = viewer.wait();
        let frames = |d: &Path| {
            let mut all = Vec::new();
            reader::read(&d.join("run.mcap"), |_, f| {
                all.push(f);
                ControlFlow::Continue(())
            })
            .unwrap();
            all
        };
        assert_eq!(frames(&base), frames(&dir), "the viewer changed the archive (vanished: {vanish})");
    }
}

/// Runs the paper scene to the end with `args` within five minutes; returns its standard error.
fn ok_run(dir: &Path, args: &[&str], what: &str) -> String {
    let mut run = spawn_run(dir, args);
    let deadline = Instant::now() + Duration::from_secs(300);
    let status = loop {
        if let Some(s) = run.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            run.kill().unwrap();
            panic!("the run {what} did not end within 300 s");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(run.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(status.success(), "the run {what} failed: {stderr}");
    stderr
}

/// The Foxglove layout in docs/ subscribes only to what a recording holds: its topics, the
/// fields it plots (each a number in the last message) and the point cloud's colour field,
/// decoded with the Python mcap libraries.
#[test]
fn the_foxglove_layout_names_only_what_a_recording_holds() {
    let path = common::write_scene("foxglove", &scene(), None);
    let out = path.with_file_name("run.mcap");
    common::ok(&common::cemdem(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "2000",
        "--quiet",
    ]));
    let check = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/foxglove_layout.py"))
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/foxglove-layout.json"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    let v: serde_json::Value = serde_json::from_slice(&check.stdout).unwrap();
    assert_eq!(v["missing"], serde_json::json!([]), "{v}");
    assert!(v["checked"].as_array().unwrap().len() >= 12, "{v}");
}
