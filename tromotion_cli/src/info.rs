//! `tromotion info`: a human-readable summary of a glTF file.

use std::fmt::Write;
use tromotion_core::gltf::GltfImport;

/// Skins with their joint hierarchy, clips, skinned meshes and warnings.
pub fn info_text(file: &str, import: &GltfImport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{file}: {} nodes, {} skins, {} clips, {} skinned primitives", import.nodes.len(), import.skeletons.len(), import.clips.len(), import.meshes.len());
    for (i, sk) in import.skeletons.iter().enumerate() {
        let skeleton = &sk.skeleton;
        let _ = writeln!(s, "\nskeleton {i}: skin {} '{}', {} skin joints, {} skeleton joints", sk.skin_index, sk.name, sk.skin_joints.len(), skeleton.joint_count());
        for j in 0..skeleton.joint_count() {
            let depth = skeleton.depth(j);
            let in_skin = if sk.skin_joints.contains(&(j as u16)) { "" } else { "  (ancestor, not a skin joint)" };
            let _ = writeln!(s, "  {:>3} {}{}  [node {}]{in_skin}", j, "  ".repeat(depth), skeleton.joint_names()[j], sk.joint_nodes[j]);
        }
    }
    if !import.clips.is_empty() {
        let _ = writeln!(s, "\nclips:");
        for c in &import.clips {
            let interp: Vec<&str> = c.interpolations.iter().map(|i| i.gltf_name()).collect();
            let _ = writeln!(
                s,
                "  '{}' (animation {}) on skeleton {}: {:.4} s, {} channels, {} tracks, {}, {} bytes",
                c.name,
                c.animation_index,
                c.skeleton,
                c.clip.duration_seconds(),
                c.channel_count,
                c.clip.track_count(),
                interp.join("/"),
                c.clip.memory_bytes()
            );
        }
    }
    if !import.meshes.is_empty() {
        let _ = writeln!(s, "\nskinned meshes:");
        for m in &import.meshes {
            let _ = writeln!(
                s,
                "  node {} '{}' mesh {} primitive {}: {} vertices, normals: {}, skeleton {}",
                m.node,
                m.node_name,
                m.mesh_index,
                m.primitive_index,
                m.mesh.vertex_count(),
                if m.mesh.normals().is_some() { "yes" } else { "no" },
                m.skeleton
            );
        }
    }
    if !import.warnings.is_empty() {
        let _ = writeln!(s, "\nwarnings:");
        for w in tromotion_core::gltf::ImportWarning::summarize(&import.warnings) {
            let _ = writeln!(s, "  {w}");
        }
    }
    s
}
