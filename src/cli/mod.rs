//! One module per command.

pub mod forces;
pub mod info;
pub mod replay;
pub mod run;
