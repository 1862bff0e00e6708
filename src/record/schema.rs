//! cemdem's own protobuf messages, with their descriptors built here so that every channel
//! carries its schema as a FileDescriptorSet: any MCAP reader decodes them without our code.

use crate::frame::{ContactFriction, History, WallHistory};
use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FieldOptions, FileDescriptorProto, FileDescriptorSet};

/// Static particle data, once per recording (indexed by particle id).
#[derive(Clone, PartialEq, Message)]
pub struct ParticleTable {
    #[prost(double, repeated, tag = "1")]
    pub radius_m: Vec<f64>,
    #[prost(uint32, repeated, tag = "2")]
    pub material: Vec<u32>,
    #[prost(double, repeated, tag = "3")]
    pub mass_kg: Vec<f64>,
    #[prost(string, repeated, tag = "4")]
    pub material_names: Vec<String>,
    #[prost(double, repeated, tag = "5")]
    pub box_size_m: Vec<f64>,
}

/// The contact network of one frame: pairs in contact or within the adhesion cutoff.
#[derive(Clone, PartialEq, Message)]
pub struct Contacts {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub time_s: f64,
    #[prost(uint32, repeated, tag = "3")]
    pub a: Vec<u32>,
    #[prost(uint32, repeated, tag = "4")]
    pub b: Vec<u32>,
    #[prost(double, repeated, tag = "5")]
    pub gap_m: Vec<f64>,
    #[prost(double, repeated, tag = "6")]
    pub normal_force_n: Vec<f64>,
    #[prost(double, repeated, tag = "7")]
    pub adhesion_n: Vec<f64>,
    /// With tangential mechanics (else empty), per contact seen from `a`: the tangential force
    /// on `a` [N] (x, y, z in turn), the rolling resistance torque on `a` [N m] (x, y, z),
    /// the twisting torque on `a` [N m], whether it slides (1) or sticks (0), and the
    /// histories (tangential spring [m], rolling displacement [m], x, y, z each; twist [rad]).
    #[prost(double, repeated, tag = "8")]
    pub tangential_force_n: Vec<f64>,
    #[prost(double, repeated, tag = "9")]
    pub rolling_torque_n_m: Vec<f64>,
    #[prost(double, repeated, tag = "10")]
    pub twisting_torque_n_m: Vec<f64>,
    #[prost(uint32, repeated, tag = "11")]
    pub sliding: Vec<u32>,
    #[prost(double, repeated, tag = "12")]
    pub tangential_history_m: Vec<f64>,
    #[prost(double, repeated, tag = "13")]
    pub rolling_history_m: Vec<f64>,
    #[prost(double, repeated, tag = "14")]
    pub twist_history_rad: Vec<f64>,
    /// The Coulomb limit mu_s F_c of each contact's tangential force [N].
    #[prost(double, repeated, tag = "20")]
    pub sliding_limit_n: Vec<f64>,
    /// Particle-wall contacts with a history: particle id, wall (0 floor, 1 x = 0, 2 x = L,
    /// 3 y = 0, 4 y = L), and the histories as above.
    #[prost(uint32, repeated, tag = "15")]
    pub wall_particle: Vec<u32>,
    #[prost(uint32, repeated, tag = "16")]
    pub wall: Vec<u32>,
    #[prost(double, repeated, tag = "17")]
    pub wall_tangential_history_m: Vec<f64>,
    #[prost(double, repeated, tag = "18")]
    pub wall_rolling_history_m: Vec<f64>,
    #[prost(double, repeated, tag = "19")]
    pub wall_twist_history_rad: Vec<f64>,
}

impl Contacts {
    /// The message of a frame's contacts, with their tangential state where it has any.
    pub fn of(frame: &crate::frame::Frame) -> Contacts {
        let c = &frame.contacts;
        let flat = |v: &mut Vec<f64>, x: [f64; 3]| v.extend_from_slice(&x);
        let mut m = Contacts {
            step: frame.step,
            time_s: frame.time,
            a: c.iter().map(|c| c.a).collect(),
            b: c.iter().map(|c| c.b).collect(),
            gap_m: c.iter().map(|c| c.gap).collect(),
            normal_force_n: c.iter().map(|c| c.normal_force).collect(),
            adhesion_n: c.iter().map(|c| c.adhesion).collect(),
            ..Default::default()
        };
        for f in &frame.friction {
            flat(&mut m.tangential_force_n, f.tangential_force);
            flat(&mut m.rolling_torque_n_m, f.rolling_torque);
            m.twisting_torque_n_m.push(f.twisting_torque);
            m.sliding.push(u32::from(f.sliding));
            m.sliding_limit_n.push(f.limit);
            flat(&mut m.tangential_history_m, f.history.tangential.to_array());
            flat(&mut m.rolling_history_m, f.history.rolling.to_array());
            m.twist_history_rad.push(f.history.twist);
        }
        for w in &frame.wall_histories {
            m.wall_particle.push(w.particle);
            m.wall.push(u32::from(w.wall));
            flat(&mut m.wall_tangential_history_m, w.history.tangential.to_array());
            flat(&mut m.wall_rolling_history_m, w.history.rolling.to_array());
            m.wall_twist_history_rad.push(w.history.twist);
        }
        m
    }
}

/// The tangential state of a decoded `/contacts` message: each contact's, and the walls'.
pub fn friction_of(c: &Contacts) -> Result<(Vec<ContactFriction>, Vec<WallHistory>), String> {
    let (n, w) = (c.a.len(), c.wall_particle.len());
    if c.sliding.is_empty() && w == 0 {
        return Ok((Vec::new(), Vec::new()));
    }
    let sized = |name: &str, len: usize, want: usize| {
        if len == want { Ok(()) } else { Err(format!("/contacts: {name} holds {len} values, {want} expected")) }
    };
    sized("tangential_force_n", c.tangential_force_n.len(), 3 * n)?;
    sized("rolling_torque_n_m", c.rolling_torque_n_m.len(), 3 * n)?;
    sized("twisting_torque_n_m", c.twisting_torque_n_m.len(), n)?;
    sized("sliding", c.sliding.len(), n)?;
    sized("sliding_limit_n", c.sliding_limit_n.len(), n)?;
    sized("tangential_history_m", c.tangential_history_m.len(), 3 * n)?;
    sized("rolling_history_m", c.rolling_history_m.len(), 3 * n)?;
    sized("twist_history_rad", c.twist_history_rad.len(), n)?;
    sized("wall", c.wall.len(), w)?;
    sized("wall_tangential_history_m", c.wall_tangential_history_m.len(), 3 * w)?;
    sized("wall_rolling_history_m", c.wall_rolling_history_m.len(), 3 * w)?;
    sized("wall_twist_history_rad", c.wall_twist_history_rad.len(), w)?;
    let v3 = |v: &[f64], k: usize| [v[3 * k], v[3 * k + 1], v[3 * k + 2]];
    let d3 = |v: &[f64], k: usize| glam::DVec3::from_array(v3(v, k));
    let friction = (0..n)
        .map(|k| ContactFriction {
            history: History {
                tangential: d3(&c.tangential_history_m, k),
                rolling: d3(&c.rolling_history_m, k),
                twist: c.twist_history_rad[k],
            },
            tangential_force: v3(&c.tangential_force_n, k),
            rolling_torque: v3(&c.rolling_torque_n_m, k),
            twisting_torque: c.twisting_torque_n_m[k],
            limit: c.sliding_limit_n[k],
            sliding: c.sliding[k] != 0,
        })
        .collect();
    let walls = (0..w)
        .map(|k| {
            let wall =
                u8::try_from(c.wall[k]).map_err(|_| format!("/contacts: wall index {} out of range", c.wall[k]))?;
            Ok(WallHistory {
                particle: c.wall_particle[k],
                wall,
                history: History {
                    tangential: d3(&c.wall_tangential_history_m, k),
                    rolling: d3(&c.wall_rolling_history_m, k),
                    twist: c.wall_twist_history_rad[k],
                },
            })
        })
        .collect::<Result<_, String>>()?;
    Ok((friction, walls))
}

/// Time series of one frame.
#[derive(Clone, PartialEq, Message)]
pub struct Stats {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub time_s: f64,
    #[prost(double, tag = "3")]
    pub kinetic_energy_j: f64,
    #[prost(double, tag = "4")]
    pub max_speed_m_per_s: f64,
    #[prost(uint64, tag = "5")]
    pub contacts: u64,
    #[prost(double, tag = "6")]
    pub mean_coordination: f64,
    #[prost(double, repeated, tag = "7")]
    pub level_z_min_m: Vec<f64>,
    #[prost(double, repeated, tag = "8")]
    pub level_z_max_m: Vec<f64>,
    #[prost(double, repeated, tag = "9")]
    pub level_packing_density: Vec<f64>,
}

/// Run started, watchdog warnings, settled, finished or aborted.
#[derive(Clone, PartialEq, Message)]
pub struct Event {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub time_s: f64,
    #[prost(string, tag = "3")]
    pub kind: String,
    #[prost(string, tag = "4")]
    pub message: String,
}

fn field(name: &str, number: i32, ty: Type, repeated: bool) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(number),
        label: Some(if repeated { Label::Repeated } else { Label::Optional } as i32),
        r#type: Some(ty as i32),
        json_name: Some(name.into()),
        options: (repeated && ty != Type::String).then(|| FieldOptions { packed: Some(true), ..Default::default() }),
        ..Default::default()
    }
}

/// The FileDescriptorSet of one message of package `cemdem`, as MCAP's protobuf profile wants.
fn descriptor(message: &str, fields: Vec<FieldDescriptorProto>) -> Vec<u8> {
    FileDescriptorSet {
        file: vec![FileDescriptorProto {
            name: Some(format!("cemdem/{message}.proto")),
            package: Some("cemdem".into()),
            message_type: vec![DescriptorProto { name: Some(message.into()), field: fields, ..Default::default() }],
            syntax: Some("proto3".into()),
            ..Default::default()
        }],
    }
    .encode_to_vec()
}

pub fn particle_table_descriptor() -> Vec<u8> {
    descriptor(
        "ParticleTable",
        vec![
            field("radius_m", 1, Type::Double, true),
            field("material", 2, Type::Uint32, true),
            field("mass_kg", 3, Type::Double, true),
            field("material_names", 4, Type::String, true),
            field("box_size_m", 5, Type::Double, true),
        ],
    )
}

pub fn contacts_descriptor() -> Vec<u8> {
    descriptor(
        "Contacts",
        vec![
            field("step", 1, Type::Uint64, false),
            field("time_s", 2, Type::Double, false),
            field("a", 3, Type::Uint32, true),
            field("b", 4, Type::Uint32, true),
            field("gap_m", 5, Type::Double, true),
            field("normal_force_n", 6, Type::Double, true),
            field("adhesion_n", 7, Type::Double, true),
            field("tangential_force_n", 8, Type::Double, true),
            field("rolling_torque_n_m", 9, Type::Double, true),
            field("twisting_torque_n_m", 10, Type::Double, true),
            field("sliding", 11, Type::Uint32, true),
            field("tangential_history_m", 12, Type::Double, true),
            field("rolling_history_m", 13, Type::Double, true),
            field("twist_history_rad", 14, Type::Double, true),
            field("wall_particle", 15, Type::Uint32, true),
            field("wall", 16, Type::Uint32, true),
            field("wall_tangential_history_m", 17, Type::Double, true),
            field("wall_rolling_history_m", 18, Type::Double, true),
            field("wall_twist_history_rad", 19, Type::Double, true),
            field("sliding_limit_n", 20, Type::Double, true),
        ],
    )
}

pub fn stats_descriptor() -> Vec<u8> {
    descriptor(
        "Stats",
        vec![
            field("step", 1, Type::Uint64, false),
            field("time_s", 2, Type::Double, false),
            field("kinetic_energy_j", 3, Type::Double, false),
            field("max_speed_m_per_s", 4, Type::Double, false),
            field("contacts", 5, Type::Uint64, false),
            field("mean_coordination", 6, Type::Double, false),
            field("level_z_min_m", 7, Type::Double, true),
            field("level_z_max_m", 8, Type::Double, true),
            field("level_packing_density", 9, Type::Double, true),
        ],
    )
}

pub fn event_descriptor() -> Vec<u8> {
    descriptor(
        "Event",
        vec![
            field("step", 1, Type::Uint64, false),
            field("time_s", 2, Type::Double, false),
            field("kind", 3, Type::String, false),
            field("message", 4, Type::String, false),
        ],
    )
}
