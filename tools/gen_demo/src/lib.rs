//! Generator for TroMotion's bundled demo characters, written to
//! `assets/demo/`:
//!
//! - `character.glb`: a stylised low-poly humanoid (Y up, facing +Z,
//!   metres, ~1.81 m tall, standing on `y = 0`) with a 22-joint skin and
//!   five animation clips: `Idle`, `Walk`, `Run`, `Jump` and `Wave`.
//! - `robot.glb`: a differently proportioned, differently named and
//!   differently oriented 23-joint humanoid with no animations of its own,
//!   for retargeting the demo's clips onto ([`robot`]).
//!
//! The output is byte-for-byte deterministic: no hash-map ordering, no time
//! stamps, no platform `libm`.
//!
//! Modules: [`math`] (deterministic maths), [`skeleton`] (joints and rest
//! pose), [`mesh`] (skinned geometry), [`animation`] (clips), [`robot`]
//! (the second character), [`document`] (glTF JSON + binary buffer) and
//! [`glb`] (container).

#![warn(missing_docs)]

pub mod animation;
pub mod document;
pub mod glb;
pub mod math;
pub mod mesh;
pub mod robot;
pub mod skeleton;

use document::{Material, Model};

/// The folder the generated files go to by default, relative to this crate.
pub const DEFAULT_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/demo");

/// Default output path of the demo character, relative to this crate.
pub const DEFAULT_OUTPUT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/demo/character.glb"
);

/// Default output path of the robot, relative to this crate.
pub const ROBOT_OUTPUT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/demo/robot.glb");

/// Every generated file: its name in the output folder and its generator.
pub const FILES: [(&str, fn() -> Vec<u8>); 2] =
    [("character.glb", generate), ("robot.glb", generate_robot)];

/// The demo character's document parts.
const DEMO: Model<'static> = Model {
    name: "Character",
    mesh_node: "CharacterMesh",
    skin: "CharacterSkin",
    mesh_node_translation: Some([0.0, 0.01, 0.0]),
    materials: &[
        Material {
            name: "Body",
            rgb: [0.20, 0.42, 0.75],
            metallic: 0.0,
            roughness: 0.8,
        },
        Material {
            name: "Skin",
            rgb: [0.93, 0.74, 0.60],
            metallic: 0.0,
            roughness: 0.6,
        },
    ],
    // The chest breathes in Idle.
    morph: Some(document::Morph { name: "breathe", joint: skeleton::CHEST, amplitude_m: 0.012, clip: "Idle" }),
};

/// Generates the demo character as GLB bytes.
pub fn generate() -> Vec<u8> {
    let skeleton = skeleton::Skeleton::new();
    let clips = animation::build(&skeleton);
    pack(&DEMO, &skeleton, &mesh::build(), &clips)
}

/// Generates the robot (no animations) as GLB bytes.
pub fn generate_robot() -> Vec<u8> {
    pack(&robot::MODEL, &robot::skeleton(), &robot::mesh(), &[])
}

fn pack(
    model: &Model<'_>,
    skeleton: &skeleton::Skeleton,
    primitives: &[mesh::Primitive],
    clips: &[animation::Clip],
) -> Vec<u8> {
    let (root, bin) = document::build(model, skeleton, primitives, clips);
    let json = gltf_json::serialize::to_vec(&root).expect("glTF JSON serialisation");
    glb::write(json, bin)
}
