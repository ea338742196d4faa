//! The library behind the `tromotion` command-line tool: scene evaluation
//! (sample a clip, compute joint world / skinning matrices and skinned
//! vertices) and the reports the tool prints. Engine-free: it uses only
//! `tromotion_core`.
#![warn(missing_docs)]

pub mod evaluate;
pub mod info;
pub mod machine;
pub mod memory;
pub mod report;
pub mod times;
