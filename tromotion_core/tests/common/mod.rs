//! Shared helpers for glTF integration tests.
#![allow(dead_code)]

pub mod gltf_builder;
pub mod quantize;
