//! # TroMotion
//!
//! Skeletal animation for games. This facade re-exports the engine-independent
//! core ([`core`], also glob-re-exported at the top level) and, with the `bevy`
//! feature (on by default), the Bevy 0.19 plugin ([`bevy`]).
#![warn(missing_docs)]

pub use tromotion_core as core;
pub use tromotion_core::*;

#[cfg(feature = "bevy")]
pub use tromotion_bevy as bevy;
