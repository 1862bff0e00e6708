//! The live Rerun stream: where it goes, and how it keeps up without slowing the run.
//!
//! The runner hands the stream a glimpse of the state (positions, contacts) at a wall-clock
//! rate ([`LiveRate`], 10 per second by default) and every archived frame with its statistics.
//! Logging runs on its own thread behind a queue of two messages; a message that finds the
//! queue full is dropped, so a slow, frozen or vanished viewer never stalls the simulation.
//! That thread logs positions of every glimpse, and the contact network and statistics (whose
//! analysis it computes itself, off the stepping thread) at most once per
//! [`NETWORK_INTERVAL`] of wall time, and at every archived frame. What is drawn, and how, is
//! [`super::rerun_view`]'s.

use super::rerun_view::{self, ViewedRun};
use super::{FrameStats, Observer, RunEvent};
use crate::frame::Frame;
use anyhow::{Context, Result};
use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use rerun::{RecordingStream, RecordingStreamBuilder};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where the stream goes.
#[derive(Debug, Clone)]
pub enum Sink {
    /// Spawn a local viewer (`rerun` on PATH).
    Spawn,
    /// Stream to a running viewer at this URL.
    Connect(String),
    /// Host a gRPC server on `bind:port` that viewers join.
    Serve { bind: String, port: u16 },
    /// Save an `.rrd` file.
    Rrd(std::path::PathBuf),
}

pub const DEFAULT_CONNECT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Live position updates per second of wall time, by default.
pub const DEFAULT_LIVE_RATE_HZ: f64 = 10.0;

/// Wall time between updates of the contact network and the plots of a live stream.
pub const NETWORK_INTERVAL: Duration = Duration::from_secs(1);

/// How often a live stream wants the state, in updates per second of wall time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveRate(f64);

impl LiveRate {
    pub fn new(hz: f64) -> Result<LiveRate> {
        anyhow::ensure!(hz.is_finite() && hz > 0.0 && hz <= 1000.0, "--live-rate: {hz} is not in (0, 1000] per second");
        Ok(LiveRate(hz))
    }

    pub fn interval(self) -> Duration {
        Duration::from_secs_f64(1.0 / self.0)
    }
}

impl Default for LiveRate {
    fn default() -> Self {
        LiveRate(DEFAULT_LIVE_RATE_HZ)
    }
}

/// Bytes the SDK may hold between logging and its sink before the logging thread waits (its
/// default is 100 MiB): past that, updates are dropped by the stream, not held for a viewer.
const SDK_BYTES_IN_FLIGHT: u64 = 16 << 20;

pub fn open(sink: &Sink) -> Result<RecordingStream> {
    let builder = RecordingStreamBuilder::new("cemdem").batcher_config(rerun::log::ChunkBatcherConfig {
        max_bytes_in_flight: SDK_BYTES_IN_FLIGHT,
        ..rerun::log::ChunkBatcherConfig::DEFAULT
    });
    let rec = match sink {
        Sink::Spawn => builder.spawn().context("--spawn: cannot start a Rerun viewer (is `rerun` on PATH?)")?,
        Sink::Connect(url) => builder.connect_grpc_opts(url.clone()).with_context(|| format!("--connect {url}"))?,
        Sink::Serve { bind, port } => builder
            .serve_grpc_opts(
                bind,
                *port,
                rerun::ServerOptions { memory_limit: rerun::MemoryLimit::from_bytes(512 << 20), ..Default::default() },
            )
            .with_context(|| format!("--serve: cannot serve on {bind}:{port}"))?,
        Sink::Rrd(path) => builder.save(path).with_context(|| format!("--rrd {}", path.display()))?,
    };
    rec.set_log_time_enabled(false);
    Ok(rec)
}

enum Msg {
    Glimpse(Arc<Frame>),
    Frame(Arc<Frame>, FrameStats),
    Event(RunEvent),
}

/// How long the end of a run waits for the logging thread to hand its last messages over.
pub const FINISH_WAIT: Duration = Duration::from_secs(5);

pub struct RerunStream {
    tx: Option<Sender<Msg>>,
    /// The logging thread's outcome, once it has ended.
    done: Receiver<Result<()>>,
    rate: LiveRate,
    /// Messages offered, and dropped because the logging thread was behind.
    offered: u64,
    dropped: u64,
}

impl RerunStream {
    pub fn start(rec: RecordingStream, run: ViewedRun, rate: LiveRate) -> Result<RerunStream> {
        rerun_view::log_static(&rec, &run)?;
        let (tx, rx) = bounded::<Msg>(2);
        let (finished, done) = bounded(1);
        std::thread::Builder::new().name("rerun-stream".into()).spawn(move || {
            let outcome = log_until_closed(&rec, &run, rx);
            // Dropping the stream finishes its sink (an .rrd's footer) before the run may exit.
            drop(rec);
            let _ = finished.send(outcome);
        })?;
        Ok(RerunStream { tx: Some(tx), done, rate, offered: 0, dropped: 0 })
    }

    fn offer(&mut self, msg: Msg) {
        self.offered += 1;
        if let Some(tx) = &self.tx {
            match tx.try_send(msg) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => self.dropped += 1,
                Err(TrySendError::Disconnected(_)) => self.tx = None,
            }
        }
    }
}

/// The logging thread: logs what comes until the queue closes, then flushes for up to 2 s.
fn log_until_closed(rec: &RecordingStream, run: &ViewedRun, rx: Receiver<Msg>) -> Result<()> {
    let mut network_logged: Option<Instant> = None;
    for msg in rx {
        match msg {
            Msg::Glimpse(f) => {
                if network_logged.is_none_or(|t| t.elapsed() >= NETWORK_INTERVAL) {
                    let stats = run.stats(&f);
                    rerun_view::log_frame(rec, run, &f, &stats)?;
                    network_logged = Some(Instant::now());
                } else {
                    rerun_view::log_positions(rec, &f)?;
                }
            }
            Msg::Frame(f, s) => {
                rerun_view::log_frame(rec, run, &f, &s)?;
                network_logged = Some(Instant::now());
            }
            Msg::Event(e) => rerun_view::log_event(rec, &e)?,
        }
    }
    let _ = rec.flush_with_timeout(Duration::from_secs(2));
    Ok(())
}

impl Observer for RerunStream {
    fn frame(&mut self, frame: &Arc<Frame>, stats: &FrameStats) -> Result<()> {
        self.offer(Msg::Frame(frame.clone(), stats.clone()));
        Ok(())
    }

    fn glimpse_interval(&self) -> Option<Duration> {
        Some(self.rate.interval())
    }

    fn glimpse(&mut self, frame: &Arc<Frame>) -> Result<()> {
        self.offer(Msg::Glimpse(frame.clone()));
        Ok(())
    }

    fn event(&mut self, event: &RunEvent) -> Result<()> {
        // Events are few and say why a run ended: they wait a little for room, where frames do not.
        if let Some(tx) = &self.tx
            && tx.send_timeout(Msg::Event(event.clone()), Duration::from_millis(200)).is_err()
        {
            self.dropped += 1;
        }
        Ok(())
    }

    /// Closes the queue and waits up to [`FINISH_WAIT`] for the logging thread: a viewer that
    /// stopped reading holds that thread in the SDK's sink, and must not hold the run's end.
    fn finish(&mut self) -> Result<()> {
        if self.tx.take().is_none() {
            return Ok(());
        }
        if self.dropped > 0 {
            eprintln!(
                "live stream: {} of {} updates dropped (the viewer or its link was slower than the run)",
                self.dropped, self.offered
            );
        }
        match self.done.recv_timeout(FINISH_WAIT) {
            Ok(outcome) => outcome,
            Err(_) => anyhow::bail!(
                "the Rerun viewer took no data for {} s; its stream was left unfinished",
                FINISH_WAIT.as_secs()
            ),
        }
    }
}

impl Drop for RerunStream {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
