//! cemdem: Discrete Element Method for adhesive cementitious micro-particles settling in
//! pore solution (Wiese et al.), with MCAP recordings and live Rerun viewing.

pub mod analysis;
pub mod engine;
pub mod frame;
pub mod model;
pub mod physics;
pub mod record;
pub mod runner;
pub mod scene;
