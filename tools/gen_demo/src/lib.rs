//! Generator for TroMotion's bundled demo character, `assets/demo/character.glb`.
//!
//! A stylised low-poly humanoid (Y up, facing +Z, metres, ~1.81 m tall,
//! standing on `y = 0`) with a 22-joint skin and five animation clips:
//! `Idle`, `Walk`, `Run`, `Jump` and `Wave`. The output is byte-for-byte
//! deterministic: no hash-map ordering, no time stamps, no platform `libm`.
//!
//! Modules: [`math`] (deterministic maths), [`skeleton`] (joints and rest
//! pose), [`mesh`] (skinned geometry), [`animation`] (clips), [`document`]
//! (glTF JSON + binary buffer) and [`glb`] (container).

#![warn(missing_docs)]

pub mod animation;
pub mod document;
pub mod glb;
pub mod math;
pub mod mesh;
pub mod skeleton;

/// Default output path, relative to this crate.
pub const DEFAULT_OUTPUT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/demo/character.glb"
);

/// Generates the demo character as GLB bytes.
pub fn generate() -> Vec<u8> {
    let skeleton = skeleton::Skeleton::new();
    let primitives = mesh::build();
    let clips = animation::build(&skeleton);
    let (root, bin) = document::build(&skeleton, &primitives, &clips);
    let json = gltf_json::serialize::to_vec(&root).expect("glTF JSON serialisation");
    glb::write(json, bin)
}
