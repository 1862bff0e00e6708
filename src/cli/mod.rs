//! One module per command.

pub mod bench;
pub mod forces;
pub mod info;
pub mod replay;
pub mod run;
