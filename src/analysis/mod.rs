//! Structure of a packing, from a frame alone: the same code serves the live summary of a
//! run and the replay of a recording.

pub mod packing;
pub mod plot;
pub mod regime;
pub mod report;
pub mod structure;
pub mod wall_support;
