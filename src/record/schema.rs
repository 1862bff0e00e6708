//! cemdem's own protobuf messages, with their descriptors built here so that every channel
//! carries its schema as a FileDescriptorSet: any MCAP reader decodes them without our code.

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
