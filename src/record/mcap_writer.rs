//! The MCAP archive, written on a background thread so that the simulation does not wait on
//! the disk. zstd chunks; protobuf messages with their schemas; simulation time as log time.

use super::schema::{self, Contacts, Event, ParticleTable, Stats};
use super::{FrameStats, Observer, RunEvent, RunHeader, point_cloud};
use crate::frame::{Frame, Particles};
use anyhow::{Context, Result, anyhow};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, bounded};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use prost::Message;
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub const TOPIC_PARTICLES: &str = "/particles";
pub const TOPIC_PARTICLE_TABLE: &str = "/particle_table";
pub const TOPIC_CONTACTS: &str = "/contacts";
pub const TOPIC_STATS: &str = "/stats";
pub const TOPIC_EVENTS: &str = "/events";
pub const METADATA_NAME: &str = "cemdem.run";

enum Msg {
    Frame(Arc<Frame>, FrameStats),
    Event(RunEvent),
}

pub struct McapRecorder {
    pub path: PathBuf,
    tx: Option<Sender<Msg>>,
    handle: Option<JoinHandle<Result<()>>>,
}

/// Opens `path` for a new recording, refusing to replace an existing file.
pub fn create_new(path: &Path) -> Result<File> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    OpenOptions::new().write(true).create_new(true).open(path).with_context(|| {
        if path.exists() {
            format!("{} exists already; recordings are never overwritten: pass another --out", path.display())
        } else {
            format!("cannot create {}", path.display())
        }
    })
}

impl McapRecorder {
    pub fn create(path: &Path, header: &RunHeader) -> Result<McapRecorder> {
        let file = create_new(path)?;
        let sync = file.try_clone().with_context(|| format!("cannot open {} twice", path.display()))?;
        let writer = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(4 << 20))
            .compression_threads(1)
            .library(format!("cemdem {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))?;
        let mut out = Output::new(writer, sync, header)?;
        let (tx, rx) = bounded::<Msg>(4);
        let handle = std::thread::Builder::new().name("mcap-writer".into()).spawn(move || out.drain(rx))?;
        Ok(McapRecorder { path: path.into(), tx: Some(tx), handle: Some(handle) })
    }

    fn send(&mut self, msg: Msg) -> Result<()> {
        let tx = self.tx.as_ref().ok_or_else(|| anyhow!("recording already finished"))?;
        if tx.send(msg).is_err() {
            // The writer thread ended early: report its error.
            self.finish()?;
            return Err(anyhow!("the MCAP writer stopped"));
        }
        Ok(())
    }
}

impl Observer for McapRecorder {
    fn frame(&mut self, frame: &Arc<Frame>, stats: &FrameStats) -> Result<()> {
        self.send(Msg::Frame(frame.clone(), stats.clone()))
    }

    fn event(&mut self, event: &RunEvent) -> Result<()> {
        self.send(Msg::Event(event.clone()))
    }

    fn finish(&mut self) -> Result<()> {
        self.tx.take();
        match self.handle.take() {
            Some(h) => h
                .join()
                .map_err(|_| anyhow!("the MCAP writer thread panicked"))?
                .with_context(|| format!("writing {}", self.path.display())),
            None => Ok(()),
        }
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        // Closing the channel lets the writer finish the file even when the run unwinds.
        let _ = self.finish();
    }
}

/// How long a recorded message may wait in memory before it is on the disk.
const DURABLE_WITHIN: Duration = Duration::from_secs(1);

struct Output {
    writer: Writer<BufWriter<File>>,
    /// The recording's file, to sync what the writer flushed to it.
    file: File,
    particles: Particles,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
}

impl Output {
    fn new(mut writer: Writer<BufWriter<File>>, file: File, header: &RunHeader) -> Result<Output> {
        let cloud_schema = <foxglove::messages::PointCloud as foxglove::Encode>::get_schema()
            .expect("foxglove.PointCloud has a schema");
        let schemas: [(&str, &str, Vec<u8>); 5] = [
            (TOPIC_PARTICLES, "foxglove.PointCloud", cloud_schema.data.to_vec()),
            (TOPIC_PARTICLE_TABLE, "cemdem.ParticleTable", schema::particle_table_descriptor()),
            (TOPIC_CONTACTS, "cemdem.Contacts", schema::contacts_descriptor()),
            (TOPIC_STATS, "cemdem.Stats", schema::stats_descriptor()),
            (TOPIC_EVENTS, "cemdem.Event", schema::event_descriptor()),
        ];
        let mut channels = BTreeMap::new();
        for (topic, name, data) in schemas {
            let schema_id = writer.add_schema(name, "protobuf", &data)?;
            channels.insert(topic, writer.add_channel(schema_id, topic, "protobuf", &BTreeMap::new())?);
        }
        writer.attach(&Attachment {
            log_time: 0,
            create_time: 0,
            name: header.scene_file.clone(),
            media_type: "application/toml".into(),
            data: header.scene_source.as_bytes().into(),
        })?;
        for (name, data) in &header.attachments {
            writer.attach(&Attachment {
                log_time: 0,
                create_time: 0,
                name: name.clone(),
                media_type: "text/csv".into(),
                data: data.as_slice().into(),
            })?;
        }
        writer.write_metadata(&Metadata { name: METADATA_NAME.into(), metadata: header.metadata.clone() })?;
        let mut out = Output { writer, file, particles: header.particles.clone(), channels, sequence: 0 };
        let table = ParticleTable {
            radius_m: header.particles.radius.clone(),
            material: header.particles.material.iter().map(|&m| m as u32).collect(),
            mass_kg: header.particles.mass.clone(),
            material_names: header.material_names.clone(),
            box_size_m: header.box_size.to_vec(),
        };
        out.write(TOPIC_PARTICLE_TABLE, 0, &table.encode_to_vec())?;
        out.writer.flush()?;
        Ok(out)
    }

    fn write(&mut self, topic: &str, log_time: u64, data: &[u8]) -> Result<()> {
        self.sequence += 1;
        let header = MessageHeader {
            channel_id: self.channels[topic],
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer.write_to_known_channel(&header, data)?;
        Ok(())
    }

    fn drain(&mut self, rx: Receiver<Msg>) -> Result<()> {
        let result = self.record_all(rx);
        // Finish the file whatever happened, so that it stays readable up to here.
        let finished = self.writer.finish().map(|_| ()).map_err(anyhow::Error::from);
        result.and(finished)
    }

    /// Records every message, each frame and event in chunks of its own handed to the
    /// operating system at once (a run killed by SIGKILL keeps every complete frame), and the
    /// file synced to the disk at most [`DURABLE_WITHIN`] after a message was recorded (a power
    /// loss keeps every frame older than that); `reader::read_salvaging` reads them.
    fn record_all(&mut self, rx: Receiver<Msg>) -> Result<()> {
        let mut unsynced: Option<Instant> = None;
        loop {
            let wait = unsynced.map_or(Duration::from_secs(3600), |t| DURABLE_WITHIN.saturating_sub(t.elapsed()));
            match rx.recv_timeout(wait) {
                Ok(msg) => {
                    self.record(msg)?;
                    unsynced.get_or_insert_with(Instant::now);
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return Ok(()),
            }
            if unsynced.is_some_and(|t| t.elapsed() >= DURABLE_WITHIN) {
                self.file.sync_data()?;
                unsynced = None;
            }
        }
    }

    fn record(&mut self, msg: Msg) -> Result<()> {
        match msg {
            Msg::Frame(frame, stats) => {
                let t = nanos(frame.time);
                self.write(TOPIC_PARTICLES, t, &point_cloud::encode(&frame, &self.particles).encode_to_vec())?;
                let contacts = Contacts::of(&frame);
                self.write(TOPIC_CONTACTS, t, &contacts.encode_to_vec())?;
                let s = Stats {
                    step: frame.step,
                    time_s: frame.time,
                    kinetic_energy_j: stats.kinetic_energy,
                    max_speed_m_per_s: stats.max_speed,
                    contacts: stats.contacts as u64,
                    mean_coordination: stats.mean_coordination,
                    level_z_min_m: stats.levels.iter().map(|l| l.z_min_m).collect(),
                    level_z_max_m: stats.levels.iter().map(|l| l.z_max_m).collect(),
                    level_packing_density: stats.levels.iter().map(|l| l.packing_density).collect(),
                };
                self.write(TOPIC_STATS, t, &s.encode_to_vec())?;
            }
            Msg::Event(e) => {
                let ev = Event { step: e.step, time_s: e.time, kind: e.kind.as_str().into(), message: e.message };
                self.write(TOPIC_EVENTS, nanos(e.time), &ev.encode_to_vec())?;
            }
        }
        // The chunk closed: a reader of a file cut after this point has the whole message.
        self.writer.flush()?;
        Ok(())
    }
}

/// Simulated time [s] as MCAP log time [ns].
pub fn nanos(t: f64) -> u64 {
    (t * 1e9).round() as u64
}
