//! Checks the committed demo character and robot against the generator and
//! validates them through the `gltf` importer.

use gltf::accessor::DataType;
use gltf::animation::util::ReadOutputs;
use gltf::animation::{Interpolation, Property};
use gltf::mesh::Semantic;
use std::collections::BTreeSet;
use tromotion_gen_demo::robot::JOINT_NAMES as ROBOT_JOINTS;

const JOINTS: [&str; 22] = [
    "root",
    "hips",
    "spine",
    "chest",
    "neck",
    "head",
    "shoulder.L",
    "upper_arm.L",
    "forearm.L",
    "hand.L",
    "shoulder.R",
    "upper_arm.R",
    "forearm.R",
    "hand.R",
    "thigh.L",
    "shin.L",
    "foot.L",
    "toe.L",
    "thigh.R",
    "shin.R",
    "foot.R",
    "toe.R",
];

struct Loaded {
    doc: gltf::Document,
    buffers: Vec<gltf::buffer::Data>,
}

fn load() -> Loaded {
    load_bytes(&tromotion_gen_demo::generate())
}

fn load_bytes(bytes: &[u8]) -> Loaded {
    let (doc, buffers, _images) = gltf::import_slice(bytes).expect("import_slice");
    Loaded { doc, buffers }
}

type M4 = [[f64; 4]; 4];

fn mat(m: [[f32; 4]; 4]) -> M4 {
    m.map(|c| c.map(f64::from))
}

/// Column-major product `a * b`.
fn mul(a: &M4, b: &M4) -> M4 {
    let mut r = [[0.0; 4]; 4];
    for c in 0..4 {
        for row in 0..4 {
            r[c][row] = (0..4).map(|k| a[k][row] * b[c][k]).sum();
        }
    }
    r
}

/// Parent node index of every node.
fn parents(doc: &gltf::Document) -> Vec<Option<usize>> {
    let mut p = vec![None; doc.nodes().len()];
    for n in doc.nodes() {
        for c in n.children() {
            p[c.index()] = Some(n.index());
        }
    }
    p
}

fn world(doc: &gltf::Document, parents: &[Option<usize>], node: usize) -> M4 {
    let local = mat(doc.nodes().nth(node).unwrap().transform().matrix());
    match parents[node] {
        Some(p) => mul(&world(doc, parents, p), &local),
        None => local,
    }
}

#[test]
fn committed_files_are_up_to_date() {
    for (name, generate) in tromotion_gen_demo::FILES {
        let path = std::path::Path::new(tromotion_gen_demo::DEFAULT_DIR).join(name);
        let committed = std::fs::read(path).unwrap_or_default();
        let generated = generate();
        assert!(
            committed == generated,
            "assets/demo/{name} is missing or out of date \
             (committed {} bytes, generated {} bytes); run `cargo run -p tromotion_gen_demo`",
            committed.len(),
            generated.len()
        );
    }
    assert!(tromotion_gen_demo::DEFAULT_OUTPUT.ends_with("/character.glb"));
    assert!(tromotion_gen_demo::ROBOT_OUTPUT.ends_with("/robot.glb"));
}

#[test]
fn generation_is_deterministic_and_small() {
    for (name, generate) in tromotion_gen_demo::FILES {
        let a = generate();
        assert_eq!(a, generate(), "{name}");
        assert!(a.len() < 300 * 1024, "{name}: {} bytes", a.len());
        assert_eq!(a.len() % 4, 0, "{name}");
    }
}

#[test]
fn skin_and_rest_pose() {
    let Loaded { doc, buffers } = load();
    let skins: Vec<_> = doc.skins().collect();
    assert_eq!(skins.len(), 1);
    let skin = &skins[0];
    let names: Vec<_> = skin
        .joints()
        .map(|j| j.name().unwrap().to_owned())
        .collect();
    assert_eq!(names, JOINTS);
    assert_eq!(skin.skeleton().unwrap().name(), Some("root"));

    let parents = parents(&doc);
    let joint_nodes: Vec<usize> = skin.joints().map(|j| j.index()).collect();
    for (i, &n) in joint_nodes.iter().enumerate().skip(1) {
        let p = parents[n].expect("joint has a parent");
        let pi = joint_nodes
            .iter()
            .position(|&j| j == p)
            .expect("parent is a joint");
        assert!(pi < i, "{} listed before its parent", JOINTS[i]);
    }
    let root = joint_nodes[0];
    let character = parents[root].expect("root has a scene parent");
    let character_node = doc.nodes().nth(character).unwrap();
    assert_eq!(character_node.name(), Some("Character"));
    assert_eq!(
        character_node.transform().decomposed(),
        ([0.0; 3], [0.0, 0.0, 0.0, 1.0], [1.0; 3])
    );

    // The skinned mesh node has a (to-be-ignored) non-identity transform.
    let mesh_node = doc.nodes().find(|n| n.skin().is_some()).unwrap();
    assert_eq!(parents[mesh_node.index()], Some(character));
    let (t, _, _) = mesh_node.transform().decomposed();
    assert_eq!(t, [0.0, 0.01, 0.0]);

    // Arms carry non-identity rest rotations.
    for j in ["upper_arm.L", "forearm.R", "thigh.L"] {
        let n = doc.nodes().find(|n| n.name() == Some(j)).unwrap();
        assert_ne!(n.transform().decomposed().1, [0.0, 0.0, 0.0, 1.0], "{j}");
    }

    let ibms: Vec<_> = skin
        .reader(|b| Some(&buffers[b.index()]))
        .read_inverse_bind_matrices()
        .unwrap()
        .collect();
    assert_eq!(ibms.len(), 22);
    for (i, (&n, ibm)) in joint_nodes.iter().zip(&ibms).enumerate() {
        let w = world(&doc, &parents, n);
        let p = mul(&mat(*ibm), &w);
        for c in 0..4 {
            for r in 0..4 {
                let e = if c == r { 1.0 } else { 0.0 };
                assert!((p[c][r] - e).abs() < 1e-5, "{}: {p:?}", JOINTS[i]);
            }
        }
    }
    let hips = world(&doc, &parents, joint_nodes[1]);
    assert!((hips[3][1] - 0.95).abs() < 0.02);
    assert_eq!(w_translation(&world(&doc, &parents, root)), [0.0, 0.0, 0.0]);
}

fn w_translation(m: &M4) -> [f64; 3] {
    [m[3][0], m[3][1], m[3][2]]
}

#[test]
fn mesh_attributes_are_valid() {
    check_mesh(&load(), 22, 1.8, 0.05);
}

/// Validates the single skinned mesh: attributes, weights, joint indices
/// below `joint_count`, feet on the ground and the top at `height` ± `tolerance`.
fn check_mesh(loaded: &Loaded, joint_count: u16, height: f32, tolerance: f32) {
    let Loaded { doc, buffers } = loaded;
    let meshes: Vec<_> = doc.meshes().collect();
    assert_eq!(meshes.len(), 1);
    let mut vertices = 0;
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for prim in meshes[0].primitives() {
        assert_eq!(prim.mode(), gltf::mesh::Mode::Triangles);
        assert!(prim.material().index().is_some());
        assert_eq!(
            prim.get(&Semantic::Joints(0)).unwrap().data_type(),
            DataType::U8
        );
        assert_eq!(
            prim.get(&Semantic::Weights(0)).unwrap().data_type(),
            DataType::F32
        );
        assert_eq!(prim.indices().unwrap().data_type(), DataType::U16);
        let bb = prim.bounding_box();
        let r = prim.reader(|b| Some(&buffers[b.index()]));
        let pos: Vec<_> = r.read_positions().unwrap().collect();
        let nrm: Vec<_> = r.read_normals().unwrap().collect();
        let joints: Vec<_> = r.read_joints(0).unwrap().into_u16().collect();
        let weights: Vec<_> = r.read_weights(0).unwrap().into_f32().collect();
        let indices: Vec<_> = r.read_indices().unwrap().into_u32().collect();
        assert_eq!(pos.len(), nrm.len());
        assert_eq!(pos.len(), joints.len());
        assert_eq!(pos.len(), weights.len());
        assert_eq!(indices.len() % 3, 0);
        assert!(indices.iter().all(|&i| (i as usize) < pos.len()));
        for p in &pos {
            for k in 0..3 {
                assert!(bb.min[k] <= p[k] && p[k] <= bb.max[k]);
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        for n in &nrm {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "normal length {len}");
        }
        for (j, w) in joints.iter().zip(&weights) {
            let sum: f32 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-6, "weights {w:?}");
            assert!(w.iter().all(|&x| x >= 0.0));
            assert!(j.iter().all(|&x| x < joint_count), "joints {j:?}");
        }
        vertices += pos.len();
    }
    assert!(vertices > 200, "{vertices} vertices");
    assert!(lo[1].abs() < 0.01, "feet on the ground: min y {}", lo[1]);
    assert!((hi[1] - height).abs() < tolerance, "height {}", hi[1]);
}

#[test]
fn animations() {
    let Loaded { doc, buffers } = load();
    let names: Vec<_> = doc
        .animations()
        .map(|a| a.name().unwrap().to_owned())
        .collect();
    assert_eq!(names, ["Idle", "Walk", "Run", "Jump", "Wave"]);
    let skin = doc.skins().next().unwrap();
    let joint_nodes: BTreeSet<usize> = skin.joints().map(|j| j.index()).collect();
    let node_named = |n: &str| doc.nodes().find(|x| x.name() == Some(n)).unwrap().index();
    let spine = node_named("spine");
    let parents = parents(&doc);
    let under_spine = |mut n: usize| loop {
        if n == spine {
            return true;
        }
        match parents[n] {
            Some(p) => n = p,
            None => return false,
        }
    };
    let expected = [
        ("Idle", 2.0),
        ("Walk", 1.0),
        ("Run", 0.7),
        ("Jump", 1.2),
        ("Wave", 2.0),
    ];
    let mut has_scale = false;
    for (anim, (name, duration)) in doc.animations().zip(expected) {
        let mut kinds = BTreeSet::new();
        let mut end = 0.0f32;
        for ch in anim.channels() {
            let node = ch.target().node().index();
            let interp = ch.sampler().interpolation();
            let prop = ch.target().property();
            if prop == Property::MorphTargetWeights {
                // Only Idle animates the mesh's `breathe` target: 0 → 1 → 0 over the clip.
                assert_eq!((name, node), ("Idle", node_named("CharacterMesh")), "{name}: morph weights");
                let r = ch.reader(|b| Some(&buffers[b.index()]));
                let times: Vec<f32> = r.read_inputs().unwrap().collect();
                let ReadOutputs::MorphTargetWeights(w) = r.read_outputs().unwrap() else { panic!("weights") };
                let w: Vec<f32> = w.into_f32().collect();
                assert_eq!((times, w), (vec![0.0, duration / 2.0, duration], vec![0.0, 1.0, 0.0]));
                continue;
            }
            assert!(joint_nodes.contains(&node), "{name} animates a non-joint");
            kinds.insert(format!("{interp:?}/{prop:?}"));
            if name == "Wave" {
                assert!(under_spine(node), "Wave animates a joint below spine");
            }
            let r = ch.reader(|b| Some(&buffers[b.index()]));
            let times: Vec<f32> = r.read_inputs().unwrap().collect();
            assert_eq!(times[0], 0.0);
            assert!(times.windows(2).all(|w| w[0] < w[1]), "{name}: times");
            end = end.max(*times.last().unwrap());
            let per_key = if interp == Interpolation::CubicSpline {
                3
            } else {
                1
            };
            let values: Vec<Vec<f32>> = match r.read_outputs().unwrap() {
                ReadOutputs::Translations(t) => t.map(|v| v.to_vec()).collect(),
                ReadOutputs::Scales(s) => {
                    has_scale = true;
                    s.map(|v| v.to_vec()).collect()
                }
                ReadOutputs::Rotations(q) => {
                    let q: Vec<Vec<f32>> = q.into_f32().map(|v| v.to_vec()).collect();
                    for (i, v) in q.iter().enumerate() {
                        if i % per_key == per_key / 2 {
                            let len: f32 = v.iter().map(|x| x * x).sum::<f32>().sqrt();
                            assert!((len - 1.0).abs() < 1e-5, "{name}: |q| = {len}");
                        }
                    }
                    q
                }
                ReadOutputs::MorphTargetWeights(_) => panic!("morph weights"),
            };
            assert_eq!(values.len(), times.len() * per_key, "{name}: output count");
            let is_root = node == node_named("root");
            if name != "Jump" && !is_root {
                // Looping clips close exactly.
                assert_eq!(values[0], values[values.len() - 1], "{name}: loop");
            }
            if name == "Walk" && is_root && prop == Property::Translation {
                assert_eq!(values[0], [0.0, 0.0, 0.0]);
                assert!((values.last().unwrap()[2] - 1.4).abs() < 1e-6);
                assert_eq!(*times.last().unwrap(), 1.0);
            }
            if name == "Run" && is_root && prop == Property::Translation {
                assert!((values.last().unwrap()[2] - 3.5 * 0.7).abs() < 1e-5);
            }
        }
        assert!((end - duration).abs() < 1e-6, "{name} lasts {end}");
        let need: &[&str] = match name {
            "Jump" => &["CubicSpline/Translation", "CubicSpline/Rotation"],
            "Wave" => &["Step/Rotation", "Linear/Rotation"],
            _ => &["Linear/Rotation", "Linear/Translation"],
        };
        for k in need {
            assert!(kinds.contains(*k), "{name} lacks {k}: {kinds:?}");
        }
    }
    assert!(has_scale, "no scale channel");
}

/// The robot: its own names, proportions and materials, identity root and
/// scene root, consistent inverse bind matrices, a valid mesh, no clips.
#[test]
fn robot_skin_mesh_and_no_animations() {
    let loaded = load_bytes(&tromotion_gen_demo::generate_robot());
    let Loaded { doc, buffers } = &loaded;
    assert_eq!(doc.animations().count(), 0);
    let skin = doc.skins().next().unwrap();
    assert_eq!(doc.skins().count(), 1);
    let names: Vec<_> = skin
        .joints()
        .map(|j| j.name().unwrap().to_owned())
        .collect();
    assert_eq!(names, ROBOT_JOINTS);
    for name in [
        "root",
        "pelvis",
        "spine_02",
        "neck_01",
        "clavicle_r",
        "lowerarm_l",
        "calf_l",
        "ball_r",
    ] {
        assert!(names.iter().any(|n| n == name), "{name}");
    }
    let parents = parents(doc);
    let joint_nodes: Vec<usize> = skin.joints().map(|j| j.index()).collect();
    let identity = ([0.0; 3], [0.0, 0.0, 0.0, 1.0], [1.0; 3]);
    let root = doc.nodes().nth(joint_nodes[0]).unwrap();
    assert_eq!(root.transform().decomposed(), identity, "root");
    let scene_root = doc.nodes().nth(parents[joint_nodes[0]].unwrap()).unwrap();
    assert_eq!(
        (scene_root.name(), scene_root.transform().decomposed()),
        (Some("Robot"), identity)
    );
    let ibms: Vec<_> = skin
        .reader(|b| Some(&buffers[b.index()]))
        .read_inverse_bind_matrices()
        .unwrap()
        .collect();
    let mut heads = Vec::new();
    for (i, (&n, ibm)) in joint_nodes.iter().zip(&ibms).enumerate() {
        let w = world(doc, &parents, n);
        let p = mul(&mat(*ibm), &w);
        for (c, column) in p.iter().enumerate() {
            for (r, x) in column.iter().enumerate() {
                assert!(
                    (x - if c == r { 1.0 } else { 0.0 }).abs() < 1e-5,
                    "{}: {p:?}",
                    ROBOT_JOINTS[i]
                );
            }
        }
        heads.push(w_translation(&w));
    }
    let at = |name: &str| heads[ROBOT_JOINTS.iter().position(|n| *n == name).unwrap()];
    let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
    assert!(
        close(at("thigh_l")[1] - at("calf_l")[1], 0.55)
            && close(at("calf_l")[1] - at("foot_l")[1], 0.53)
    );
    assert!(close(at("neck_01")[1] - at("pelvis")[1], 0.40) && close(at("upperarm_l")[0], 0.27));
    // Bones along local +X (-X on the right): the spine carries a 90° rest rotation.
    let pelvis = doc.nodes().find(|n| n.name() == Some("pelvis")).unwrap();
    let q = pelvis.transform().decomposed().1;
    assert!(
        (q[2] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6
            && (q[3] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6,
        "{q:?}"
    );
    let materials: Vec<_> = doc
        .materials()
        .map(|m| m.name().unwrap().to_owned())
        .collect();
    assert_eq!(materials, ["Plating", "Frame", "Visor"]);
    assert_eq!(doc.meshes().next().unwrap().primitives().count(), 3);
    check_mesh(&loaded, 23, 1.90, 1e-5);
}
