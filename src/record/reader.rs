//! Reads a recording back as frames, streaming: one pass over the file with a bounded
//! buffer, one frame in memory at a time.

use super::mcap_writer::{
    METADATA_NAME, TOPIC_CONTACTS, TOPIC_EVENTS, TOPIC_PARTICLE_TABLE, TOPIC_PARTICLES, TOPIC_STATS,
};
use super::point_cloud;
use super::schema::{self, Contacts, Event, ParticleTable, Stats};
use crate::frame::{Contact, Frame, Particles};
use foxglove::messages::PointCloud;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use prost::Message;
use std::collections::BTreeMap;
use std::io::Read;
use std::ops::ControlFlow;
use std::path::Path;

/// Everything in a recording except its frames.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub metadata: BTreeMap<String, String>,
    /// Attachments by name: the scene file, and any start CSV.
    pub attachments: Vec<(String, String, Vec<u8>)>,
    pub particles: Particles,
    pub material_names: Vec<String>,
    /// Box size [m].
    pub box_size: [f64; 3],
    pub events: Vec<(u64, f64, String, String)>,
    /// Topic -> (messages, bytes).
    pub channels: BTreeMap<String, (u64, u64)>,
    pub frames: u64,
    /// Simulated time of the first and last frame [s].
    pub time_span: Option<(f64, f64)>,
}

impl Recording {
    /// The scene file attached to the recording: (name, text).
    pub fn scene(&self) -> Option<(&str, String)> {
        self.attachments
            .iter()
            .find(|a| a.1 == "application/toml")
            .map(|a| (a.0.as_str(), String::from_utf8_lossy(&a.2).into_owned()))
    }

    pub fn end(&self) -> Option<&(u64, f64, String, String)> {
        self.events.iter().rev().find(|e| matches!(e.2.as_str(), "finished" | "aborted" | "settled"))
    }
}

/// A recording that could not be read to its end, with what was read before the fault.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason} (read {frames} complete frames before it)")]
pub struct ReadError {
    pub path: String,
    pub reason: String,
    pub frames: u64,
    pub partial: Box<Recording>,
}

/// Reads `path`, calling `on_frame` for each complete frame in order until it breaks.
pub fn read(
    path: &Path,
    mut on_frame: impl FnMut(&Recording, Frame) -> ControlFlow<()>,
) -> Result<Recording, ReadError> {
    let mut rec = Recording::default();
    let fail = |rec: Recording, reason: String| ReadError {
        path: path.display().to_string(),
        reason,
        frames: rec.frames,
        partial: Box::new(rec),
    };
    let mut file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) => return Err(fail(rec, format!("cannot open: {e}"))),
    };
    // A chunk is checked against its CRC before any of its messages is taken, so a damaged one
    // gives an error, not garbage; and no record longer than the file could hold (a damaged
    // length field) is buffered.
    let file_len = file.metadata().map_or(0, |m| m.len() as usize);
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(file_len.saturating_mul(64).max(1 << 28));
    let mut reader = LinearReader::new_with_options(options);
    let mut topics: BTreeMap<u16, String> = BTreeMap::new();
    let mut pending = Frame::default();
    let mut stopped = false;
    while !stopped {
        let event = match reader.next_event() {
            None => break,
            Some(Ok(e)) => e,
            Some(Err(e)) => return Err(fail(rec, format!("not a valid MCAP file here: {e}"))),
        };
        let request = match event {
            LinearReadEvent::ReadRequest(n) => Some(n),
            LinearReadEvent::Record { data, opcode } => {
                let record = match mcap::parse_record(opcode, data) {
                    Ok(r) => r,
                    Err(e) => return Err(fail(rec, format!("corrupt record: {e}"))),
                };
                match record {
                    Record::Channel(c) => {
                        topics.insert(c.id, c.topic.clone());
                    }
                    Record::Metadata(m) if m.name == METADATA_NAME => rec.metadata = m.metadata,
                    Record::Attachment { header, data, .. } => {
                        rec.attachments.push((header.name, header.media_type, data.into_owned()))
                    }
                    Record::Message { header, data } => {
                        let topic = topics.get(&header.channel_id).cloned().unwrap_or_default();
                        let entry = rec.channels.entry(topic.clone()).or_default();
                        entry.0 += 1;
                        entry.1 += data.len() as u64;
                        if let Err(reason) = take_message(&mut rec, &mut pending, &topic, &data) {
                            return Err(fail(rec, reason));
                        }
                        if topic == TOPIC_STATS {
                            let frame = std::mem::take(&mut pending);
                            rec.frames += 1;
                            rec.time_span =
                                Some(rec.time_span.map_or((frame.time, frame.time), |(a, _)| (a, frame.time)));
                            stopped = on_frame(&rec, frame).is_break();
                        }
                    }
                    _ => {}
                }
                None
            }
        };
        if let Some(n) = request {
            let buf = reader.insert(n);
            match file.read(buf) {
                Ok(read) => reader.notify_read(read),
                Err(e) => return Err(fail(rec, format!("read error: {e}"))),
            }
        }
    }
    Ok(rec)
}

fn take_message(rec: &mut Recording, pending: &mut Frame, topic: &str, data: &[u8]) -> Result<(), String> {
    let bad = |e: prost::DecodeError| format!("undecodable message on {topic}: {e}");
    match topic {
        TOPIC_PARTICLE_TABLE => {
            let t = ParticleTable::decode(data).map_err(bad)?;
            rec.particles = Particles {
                radius: t.radius_m,
                material: t.material.iter().map(|&m| m as u16).collect(),
                mass: t.mass_kg,
            };
            rec.material_names = t.material_names;
            if t.box_size_m.len() == 3 {
                rec.box_size = [t.box_size_m[0], t.box_size_m[1], t.box_size_m[2]];
            }
        }
        TOPIC_PARTICLES => {
            let cloud = PointCloud::decode(data).map_err(bad)?;
            let d = point_cloud::decode(&cloud)?;
            if d.position.len() != rec.particles.len() {
                return Err(format!(
                    "a frame holds {} particles, the particle table {}",
                    d.position.len(),
                    rec.particles.len()
                ));
            }
            (pending.position, pending.velocity, pending.force) = (d.position, d.velocity, d.force);
            (pending.angular_velocity, pending.torque) = (d.angular_velocity, d.torque);
        }
        TOPIC_CONTACTS => {
            let c = Contacts::decode(data).map_err(bad)?;
            pending.step = c.step;
            pending.time = c.time_s;
            let lengths = [c.b.len(), c.gap_m.len(), c.normal_force_n.len(), c.adhesion_n.len()];
            if lengths.iter().any(|&l| l != c.a.len()) {
                return Err(format!("/contacts: fields of {lengths:?} values for {} contacts", c.a.len()));
            }
            pending.contacts = (0..c.a.len())
                .map(|k| Contact {
                    a: c.a[k],
                    b: c.b[k],
                    gap: c.gap_m[k],
                    normal_force: c.normal_force_n[k],
                    adhesion: c.adhesion_n[k],
                })
                .collect();
            (pending.friction, pending.wall_histories) = schema::friction_of(&c)?;
            let n = rec.particles.len() as u32;
            if let Some(c) = pending.contacts.iter().find(|c| c.a >= n || c.b >= n || c.a == c.b) {
                return Err(format!("a contact joins particles {} and {} of {n}", c.a, c.b));
            }
        }
        TOPIC_STATS => {
            // A frame is its particles, then its contacts, then its statistics, of one step: a
            // statistics message without them is damage (a record mistaken for a message), not
            // a frame.
            let s = Stats::decode(data).map_err(bad)?;
            if rec.particles.is_empty() || pending.position.len() != rec.particles.len() || s.step != pending.step {
                return Err(format!("statistics of step {} without that frame's particles and contacts", s.step));
            }
        }
        TOPIC_EVENTS => {
            let e = Event::decode(data).map_err(bad)?;
            rec.events.push((e.step, e.time_s, e.kind, e.message));
        }
        _ => {}
    }
    Ok(())
}

/// [`read`], keeping what a truncated or damaged recording holds up to its last complete
/// frame (a run killed by SIGKILL or a power loss leaves its file so): the recording, and where
/// it was cut short a note of what was lost. Only a file without its particle table, which
/// holds nothing to analyse, is an error.
pub fn read_salvaging(
    path: &Path,
    on_frame: impl FnMut(&Recording, Frame) -> ControlFlow<()>,
) -> Result<(Recording, Option<String>), ReadError> {
    match read(path, on_frame) {
        Ok(rec) => Ok((rec, None)),
        Err(e) if !e.partial.particles.is_empty() => {
            let note = format!(
                "{}: the recording ends early ({}); read its {} complete frames, what follows them is lost",
                e.path, e.reason, e.frames
            );
            Ok((*e.partial, Some(note)))
        }
        Err(e) => Err(e),
    }
}

/// The last frame of a recording (or the one at `index`), the recording, and what was lost if
/// it ends early ([`read_salvaging`]).
pub fn frame_at(path: &Path, index: Option<u64>) -> Result<(Recording, Option<Frame>, Option<String>), ReadError> {
    let mut found = None;
    let (rec, lost) = read_salvaging(path, |rec, frame| {
        let here = rec.frames - 1;
        let stop = index == Some(here);
        if index.is_none() || stop {
            found = Some(frame);
        }
        if stop { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    })?;
    Ok((rec, found, lost))
}
