//! The library behind the `tromotion` command-line tool: the reports it
//! prints (info, sample (glTF and BVH), compress, validate, simulate, memory, graph). Engine-free: it uses
//! only `tromotion_core` (scene evaluation is the core's
//! `tromotion_core::gltf::SceneEvaluator`).
#![warn(missing_docs)]

pub mod compress;
pub mod graph;
pub mod info;
pub mod machine;
pub mod memory;
pub mod mm_build;
pub mod mocap;
pub mod plot;
pub mod report;
pub mod times;
