//! glTF import on real files: embedded vs external buffers, the generated demo
//! character's structure, warnings for what is not imported.

mod support;

use tromotion_core::gltf::{import_file, GltfImport, ImportOptions, ImportWarning};
use tromotion_core::*;

fn load(path: &std::path::Path) -> GltfImport {
    import_file::<GlamBackend>(path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn demo_character_structure() {
    let import = load(&support::demo_character());
    assert_eq!(import.skeletons.len(), 1);
    let s = &import.skeletons[0];
    assert_eq!(s.skin_joints.len(), 22);
    // "Character" is the skin's non-joint ancestor, so it is joint 0 of the skeleton.
    assert_eq!(s.skeleton.joint_names()[0], "Character");
    assert!(!s.skin_joints.contains(&0));
    assert_eq!(s.skeleton.joint_index("hips").map(|j| s.skeleton.parent(j)), Some(s.skeleton.joint_index("root")));
    let names: Vec<&str> = import.clips.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["Idle", "Walk", "Run", "Jump", "Wave"]);
    let jump = import.clip(0, "Jump").unwrap();
    assert!(jump.interpolations.contains(&Interpolation::CubicSpline));
    let wave = import.clip(0, "Wave").unwrap();
    assert!(wave.interpolations.contains(&Interpolation::Step));
    assert!(import.warnings.is_empty(), "{:?}", import.warnings);
    assert_eq!(import.meshes.len(), 2);
    assert!(import.meshes.iter().all(|m| m.mesh.max_joint() < s.skeleton.joint_count()));
}

#[test]
fn embedded_and_external_buffers_import_identically() {
    let Some(dir) = support::shared_assets() else { return };
    // SimpleSkin.gltf embeds its buffer as a data: URI; Alien_Scolitex.gltf uses an external .bin.
    for name in ["SimpleSkin", "Alien_Scolitex"] {
        let glb = load(&dir.join(format!("{name}.glb")));
        let gltf = load(&dir.join(format!("{name}.gltf")));
        assert_eq!(glb.skeletons.len(), gltf.skeletons.len());
        for (a, b) in glb.skeletons.iter().zip(&gltf.skeletons) {
            assert_eq!(a.skeleton, b.skeleton, "{name}");
        }
        for (a, b) in glb.clips.iter().zip(&gltf.clips) {
            assert_eq!(a.clip, b.clip, "{name}");
        }
        for (a, b) in glb.meshes.iter().zip(&gltf.meshes) {
            assert_eq!(a.mesh, b.mesh, "{name}");
        }
    }
    // From memory, an external buffer has nowhere to come from: a typed error, not a panic.
    let bytes = std::fs::read(dir.join("Alien_Scolitex.gltf")).unwrap();
    let err = tromotion_core::gltf::import_slice::<GlamBackend>(&bytes, None, &ImportOptions::default()).unwrap_err();
    assert!(matches!(&err, tromotion_core::gltf::ImportError::ExternalBuffer { uri, .. } if uri == "Alien_Scolitex.bin"), "{err}");
    // From a file whose buffer is missing: the error names the file looked for.
    let dir2 = std::env::temp_dir().join(format!("tromotion-missing-bin-{}", std::process::id()));
    std::fs::create_dir_all(&dir2).unwrap();
    std::fs::write(dir2.join("Alien_Scolitex.gltf"), &bytes).unwrap();
    let err = tromotion_core::gltf::import_file::<GlamBackend>(dir2.join("Alien_Scolitex.gltf"), &ImportOptions::default()).unwrap_err().to_string();
    assert!(err.contains("Alien_Scolitex.bin") && err.contains(&dir2.display().to_string()), "{err}");
    let _ = std::fs::remove_dir_all(&dir2);
}

#[test]
fn morph_weight_channels_become_curves_of_the_skeletons_above_the_mesh() {
    let Some(dir) = support::shared_assets() else { return };
    let import = load(&dir.join("RobotExpressive.glb"));
    // The head's rigid mesh (node 13, below joint `Head`) has three targets;
    // its `weights` channel in every animation becomes three curves.
    assert!(!import.warnings.iter().any(|w| matches!(w, ImportWarning::MorphWeightsChannel { .. })), "{:?}", import.warnings);
    let head = &import.nodes[13].name;
    for c in &import.clips {
        let names: Vec<&str> = c.clip.curves().iter().map(|k| k.name()).collect();
        for target in ["Angry", "Surprised", "Sad"] {
            assert!(names.contains(&tromotion_core::morph_curve_name(head, target).as_str()), "{}: {names:?}", c.name);
        }
    }
    // Two skins over the same joints: every animation becomes a clip for each.
    assert_eq!(import.skeletons.len(), 2);
    assert_eq!(import.clips.len(), 28);
    // Clip duration counts every channel, morph weights included (as the reference does).
    let idle = import.clip(0, "Idle").unwrap();
    assert!(idle.clip.duration_seconds() > 0.0);
}

/// Everything the plugin and the CLI read from an import, equal.
fn assert_same_import(a: &GltfImport, b: &GltfImport, what: &str) {
    assert_eq!(a.skeletons.len(), b.skeletons.len(), "{what}");
    for (x, y) in a.skeletons.iter().zip(&b.skeletons) {
        assert_eq!((&x.skeleton, &x.skin_joints, &x.joint_nodes, &x.name), (&y.skeleton, &y.skin_joints, &y.joint_nodes, &y.name), "{what}");
    }
    assert_eq!(a.clips.len(), b.clips.len(), "{what}");
    for (x, y) in a.clips.iter().zip(&b.clips) {
        assert_eq!((&x.name, x.skeleton, &x.clip), (&y.name, y.skeleton, &y.clip), "{what}");
    }
    assert_eq!(a.meshes.len(), b.meshes.len(), "{what}");
    for (x, y) in a.meshes.iter().zip(&b.meshes) {
        assert_eq!(x.mesh, y.mesh, "{what}");
    }
    let names = |i: &GltfImport| i.nodes.iter().map(|n| n.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(a), names(b), "{what}");
    assert_eq!(a.warnings.len(), b.warnings.len(), "{what}");
}

/// One parse (`GltfSource`), then external buffers read by the caller, then
/// the import: the same result as `import_file`; a GLB needs no resolver.
#[test]
fn parsed_source_imports_like_import_file() {
    use tromotion_core::gltf::{import_document, GltfSource, ImportError};
    let demo = support::demo_character();
    let bytes = std::fs::read(&demo).unwrap();
    let source = GltfSource::parse(&bytes, &ImportOptions::default()).unwrap();
    assert_eq!(source.external_uris().count(), 0, "a GLB has no external buffers");
    let mut never = |uri: &str| -> Result<Vec<u8>, String> { panic!("resolver called for {uri}") };
    let parsed: GltfImport = source.import(&mut never).unwrap();
    assert_same_import(&parsed, &load(&demo), "demo character");
    // A buffer shorter than the file declares is a typed error.
    let error = import_document::<GlamBackend>(source.document(), &[&[0u8; 4]]).map(|_| ()).unwrap_err();
    assert!(matches!(error, ImportError::Gltf(_)), "{error}");
    let Some(dir) = support::shared_assets() else { return };
    let path = dir.join("Alien_Scolitex.gltf");
    let source = GltfSource::parse(&std::fs::read(&path).unwrap(), &ImportOptions::default()).unwrap();
    let uris: Vec<String> = source.external_uris().map(str::to_owned).collect();
    assert_eq!(uris, ["Alien_Scolitex.bin"]);
    let mut asked = Vec::new();
    let mut read = |uri: &str| {
        asked.push(uri.to_owned());
        std::fs::read(dir.join(uri)).map_err(|e| e.to_string())
    };
    let parsed: GltfImport = source.import(&mut read).unwrap();
    assert_eq!(asked, uris, "each external buffer read once, through the resolver");
    assert_same_import(&parsed, &load(&path), "Alien_Scolitex.gltf");
    // The buffers already read (an engine's loader): the same again.
    let bin = std::fs::read(dir.join("Alien_Scolitex.bin")).unwrap();
    let from_document: GltfImport = import_document(source.document(), &[&bin]).unwrap();
    assert_same_import(&from_document, &parsed, "Alien_Scolitex.gltf from its document");
    // A resolver that fails gives the typed error with the URI.
    let error = source.import::<GlamBackend>(&mut |_| Err("gone".into())).map(|_| ()).unwrap_err();
    assert!(matches!(&error, ImportError::ExternalBuffer { uri, reason } if uri == "Alien_Scolitex.bin" && reason == "gone"), "{error}");
}
