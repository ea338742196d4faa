//! FBX skeletons and animation through [ufbx](https://github.com/ufbx/ufbx)
//! (the `ufbx` crate, bindings to the single-file C library): animation from
//! the tools studios use, ready to retarget onto a glTF character. Meshes are
//! not imported.
//!
//! Why ufbx: a maintained, fuzzed, dependency-free C parser for binary and
//! ASCII FBX 6100–7700 with its own evaluation of FBX's transform model
//! (pivots, pre/post rotations, rotation orders, inherit modes), which a
//! from-scratch reader would have to reimplement; the crate builds here
//! with the `cc` toolchain only.
//!
//! # Conventions (stated once)
//! - Axes and units are converted by ufbx to glTF's: right-handed, Y up,
//!   metres (its `TransformRoot` conversion: the root node carries it).
//! - The skeleton holds every bone (LimbNode / Root) node and the nodes
//!   above them up to the scene root (named `fbx_root` when unnamed), parents
//!   first. The rest pose is each node's transform in the file.
//! - Each animation stack becomes one clip, sampled with ufbx's evaluator at
//!   [`FbxOptions::sample_rate_hz`] (default: the file's frame rate) from the
//!   stack's start, keys LINEAR; a joint gets a track for each of its
//!   translation, rotation and scale that moves during the stack.
//!
//! # Limits
//! The file is read up to [`FbxOptions::max_file_bytes`]; ufbx parses with a
//! memory limit of [`FbxOptions::max_parse_bytes`]; a clip has at most
//! [`FbxOptions::max_frames`] keys per track. Errors are typed ([`FbxError`]).

mod error;

pub use error::FbxError;

use crate::clip::{Interpolation, RawClip, RawTrack};
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::RawSkeleton;
use crate::transform::JointTransform;
use crate::{Clip, Skeleton};
use std::path::Path;

/// How an FBX file is imported.
#[derive(Clone, Debug, PartialEq)]
pub struct FbxOptions {
    /// Keys per second of the resampled clips (default: the file's frame rate, 30 if unset).
    pub sample_rate_hz: Option<f64>,
    /// Largest file accepted, in bytes (default 256 MiB).
    pub max_file_bytes: u64,
    /// Memory ufbx may use while parsing (default 1 GiB).
    pub max_parse_bytes: usize,
    /// Most keys per track (default 1,000,000).
    pub max_frames: usize,
}

impl Default for FbxOptions {
    fn default() -> Self {
        Self { sample_rate_hz: None, max_file_bytes: 256 << 20, max_parse_bytes: 1 << 30, max_frames: 1_000_000 }
    }
}

/// An FBX file's skeleton and animation.
#[derive(Clone, Debug)]
pub struct FbxImport<M: MathBackend = GlamBackend> {
    /// Bones and their ancestors; rest pose as in the file.
    pub skeleton: Skeleton<M>,
    /// One clip per animation stack (named after it).
    pub clips: Vec<Clip<M>>,
    /// Keys per second the clips were sampled at.
    pub sample_rate_hz: f64,
    /// The file's original length unit in metres (0.01 for centimetres).
    pub original_unit_meters: f64,
}

/// Imports an FBX file (see the [module docs](self)).
pub fn import_fbx_file<M: MathBackend>(path: impl AsRef<Path>, options: &FbxOptions) -> Result<FbxImport<M>, FbxError> {
    use crate::bounded_read::{read_bounded, BoundedReadError};
    let path = path.as_ref();
    let bytes = read_bounded(path, options.max_file_bytes).map_err(|e| match e {
        BoundedReadError::Io(source) => FbxError::Io { path: path.to_owned(), source },
        BoundedReadError::TooLarge { read } => FbxError::TooLarge { path: path.to_owned(), size: read, limit: options.max_file_bytes },
    })?;
    import_fbx_slice(&bytes, &path.display().to_string(), options)
}

/// Imports FBX bytes held in memory; `file` names them in errors.
pub fn import_fbx_slice<M: MathBackend>(bytes: &[u8], file: &str, options: &FbxOptions) -> Result<FbxImport<M>, FbxError> {
    if bytes.len() as u64 > options.max_file_bytes {
        return Err(FbxError::TooLarge { path: file.into(), size: bytes.len() as u64, limit: options.max_file_bytes });
    }
    let load = ufbx::LoadOpts {
        target_axes: ufbx::CoordinateAxes::right_handed_y_up(),
        target_unit_meters: 1.0,
        space_conversion: ufbx::SpaceConversion::TransformRoot,
        ignore_geometry: true,
        temp_allocator: ufbx::AllocatorOpts { memory_limit: options.max_parse_bytes, ..Default::default() },
        result_allocator: ufbx::AllocatorOpts { memory_limit: options.max_parse_bytes, ..Default::default() },
        ..Default::default()
    };
    let scene = ufbx::load_memory(bytes, load).map_err(|e| FbxError::Parse { file: file.to_owned(), reason: e.description.to_string() })?;

    // Joints: bones and their ancestors, parents first (depth-first from the root).
    let nodes: Vec<&ufbx::Node> = scene.nodes.iter().map(|n| &**n).collect();
    let index_of = |n: &ufbx::Node| n.element.typed_id as usize;
    let mut wanted = vec![false; nodes.len()];
    for n in &nodes {
        if n.bone.is_some() {
            let mut at = Some(*n);
            while let Some(x) = at {
                if std::mem::replace(&mut wanted[index_of(x)], true) {
                    break;
                }
                at = x.parent.as_deref();
            }
        }
    }
    if !nodes.iter().any(|n| n.bone.is_some()) {
        return Err(FbxError::NoSkeleton { file: file.to_owned() });
    }
    let mut order: Vec<&ufbx::Node> = Vec::new();
    let mut stack: Vec<&ufbx::Node> = vec![&scene.root_node];
    while let Some(n) = stack.pop() {
        if !wanted.get(index_of(n)).copied().unwrap_or(false) {
            continue;
        }
        order.push(n);
        for c in n.children.iter().rev() {
            stack.push(c);
        }
    }
    let mut joint_of = vec![None; nodes.len()];
    let mut raw = RawSkeleton::<M>::new();
    let name_of = |n: &ufbx::Node| {
        if n.element.name.is_empty() {
            if n.is_root {
                "fbx_root".to_owned()
            } else {
                format!("node_{}", n.element.element_id)
            }
        } else {
            n.element.name.to_string()
        }
    };
    let mut names = std::collections::HashSet::new();
    for n in &order {
        let mut name = name_of(n);
        let mut k = 1;
        while !names.insert(name.clone()) {
            k += 1;
            name = format!("{}_{k}", name_of(n));
        }
        let rest = joint_transform::<M>(&n.local_transform).ok_or_else(|| FbxError::NonFinite {
            file: file.to_owned(),
            node: name.clone(),
            clip: "rest pose".into(),
            time_seconds: 0.0,
        })?;
        let parent = n.parent.as_deref().and_then(|p| joint_of[index_of(p)]);
        joint_of[index_of(n)] = Some(raw.add_joint(name, parent, rest));
    }
    let skeleton = raw.build().map_err(|source| FbxError::Skeleton { file: file.to_owned(), source })?;

    let fps = options.sample_rate_hz.filter(|r| r.is_finite() && *r > 0.0).unwrap_or(if scene.settings.frames_per_second > 0.0 {
        scene.settings.frames_per_second
    } else {
        30.0
    });
    let mut clips = Vec::new();
    for stack in scene.anim_stacks.iter() {
        let name = stack.element.name.to_string();
        let (begin, end) = (stack.time_begin, stack.time_end.max(stack.time_begin));
        let span = end - begin;
        let frames_f = (span * fps).round() + 1.0;
        if !frames_f.is_finite() || frames_f > options.max_frames as f64 {
            return Err(FbxError::TooManyFrames {
                file: file.to_owned(),
                clip: name,
                frames: frames_f.min(u64::MAX as f64) as u64,
                fps,
                limit: options.max_frames,
            });
        }
        let frames = frames_f as usize;
        let times: Vec<f32> = (0..frames).map(|k| ((k as f64 / fps).min(span)) as f32).collect();
        let mut times = times;
        times.dedup();
        let mut clip = RawClip::<M>::new(name.clone(), span as f32);
        for (j, n) in order.iter().enumerate() {
            let mut t_values = Vec::with_capacity(times.len());
            let mut r_values = Vec::with_capacity(times.len());
            let mut s_values = Vec::with_capacity(times.len());
            for &t in &times {
                let x = ufbx::evaluate_transform(&stack.anim, n, begin + t as f64);
                let x = joint_transform::<M>(&x).ok_or_else(|| FbxError::NonFinite {
                    file: file.to_owned(),
                    node: skeleton.joint_names()[j].clone(),
                    clip: name.clone(),
                    time_seconds: t as f64,
                })?;
                t_values.push(x.translation);
                r_values.push(x.rotation);
                s_values.push(x.scale);
            }
            let rest = skeleton.rest_pose()[j];
            let moves_v = |v: &[M::Vec3], r: M::Vec3| v.iter().any(|&x| M::vec3_to_array(M::vec3_sub(x, r)).iter().any(|c| c.abs() > 1e-6));
            let moves_q = |v: &[M::Quat], r: M::Quat| v.iter().any(|&x| M::quat_dot(x, r).abs() < 1.0 - 1e-7);
            if moves_v(&t_values, rest.translation) {
                clip.translations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: t_values });
            }
            if moves_q(&r_values, rest.rotation) {
                // One hemisphere from key to key.
                for k in 1..r_values.len() {
                    if M::quat_dot(r_values[k - 1], r_values[k]) < 0.0 {
                        r_values[k] = M::quat_scale(r_values[k], -1.0);
                    }
                }
                clip.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: r_values });
            }
            if moves_v(&s_values, rest.scale) {
                clip.scales.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: s_values });
            }
        }
        clips.push(clip.build(skeleton.joint_count()).map_err(|source| FbxError::Clip { file: file.to_owned(), source })?);
    }
    Ok(FbxImport { skeleton, clips, sample_rate_hz: fps, original_unit_meters: scene.settings.original_unit_meters })
}

/// A ufbx transform as a joint transform, if finite.
fn joint_transform<M: MathBackend>(x: &ufbx::Transform) -> Option<JointTransform<M>> {
    let v = [x.translation.x, x.translation.y, x.translation.z, x.rotation.x, x.rotation.y, x.rotation.z, x.rotation.w, x.scale.x, x.scale.y, x.scale.z];
    if v.iter().any(|c| !c.is_finite() || c.abs() > f32::MAX as f64) {
        return None;
    }
    let q = M::quat_normalize(M::quat(v[3] as f32, v[4] as f32, v[5] as f32, v[6] as f32));
    Some(JointTransform { translation: M::vec3(v[0] as f32, v[1] as f32, v[2] as f32), rotation: q, scale: M::vec3(v[7] as f32, v[8] as f32, v[9] as f32) })
}
