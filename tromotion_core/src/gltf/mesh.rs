//! Skinned primitives → [`SkinnedVertices`](crate::SkinnedVertices).

use super::accessor::{read_checked, Buffers};
use super::hierarchy::NodeTree;
use super::{ImportError, ImportWarning, ImportedMesh, ImportedSkeleton};
use crate::math::MathBackend;
use crate::{MorphTargets, SkinnedVertices};
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::mesh::Semantic;
use ::gltf::Document;

pub(crate) fn import_meshes<M: MathBackend>(
    document: &Document,
    buffers: Buffers,
    skeletons: &[ImportedSkeleton<M>],
    nodes: &NodeTree,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Vec<ImportedMesh<M>>, ImportError> {
    let mut out = Vec::new();
    for node in document.nodes() {
        let (Some(mesh), Some(skin)) = (node.mesh(), node.skin()) else { continue };
        let Some(skeleton) = skeletons.iter().position(|s| s.skin_index == skin.index()) else { continue };
        let skin_joints = &skeletons[skeleton].skin_joints;
        let (m, joint_count) = (mesh.index(), skin_joints.len());
        for primitive in mesh.primitives() {
            let p = primitive.index();
            let (Some(pos), Some(joints), Some(weights)) =
                (primitive.get(&Semantic::Positions), primitive.get(&Semantic::Joints(0)), primitive.get(&Semantic::Weights(0)))
            else {
                let missing = if primitive.get(&Semantic::Positions).is_none() {
                    "POSITION"
                } else if primitive.get(&Semantic::Joints(0)).is_none() {
                    "JOINTS_0"
                } else {
                    "WEIGHTS_0"
                };
                warnings.push(ImportWarning::IncompleteSkinnedPrimitive { mesh: m, primitive: p, missing });
                continue;
            };
            if primitive.get(&Semantic::Joints(1)).is_some() {
                warnings.push(ImportWarning::ExtraInfluencesIgnored { mesh: m, primitive: p });
            }

            // KHR_mesh_quantization: positions in any 8/16-bit integer type
            // (normalised or not; the dequantisation lives in the node or,
            // for skins, in the inverse bind matrices), normals in normalised
            // 8/16-bit signed integers (renormalised here).
            let positions = read_checked(&pos, buffers, "POSITION", Dimensions::Vec3, &[DataType::F32, DataType::I8, DataType::U8, DataType::I16, DataType::U16])?;
            let normals = match primitive.get(&Semantic::Normals) {
                Some(acc) => {
                    let mut n = read_checked(&acc, buffers, "NORMAL", Dimensions::Vec3, &[DataType::F32, DataType::I8, DataType::I16])?;
                    if acc.data_type() != DataType::F32 {
                        if !acc.normalized() {
                            return Err(ImportError::Accessor { accessor: acc.index(), reason: format!("NORMAL of component type {:?} must be normalized (KHR_mesh_quantization)", acc.data_type()) });
                        }
                        for v in n.chunks_exact_mut(3) {
                            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                            if len > 0.0 {
                                v.iter_mut().for_each(|c| *c /= len);
                            }
                        }
                    }
                    Some(n)
                }
                None => None,
            };
            let joint_values = read_checked(&joints, buffers, "JOINTS_0", Dimensions::Vec4, &[DataType::U8, DataType::U16])?;
            let weight_values = read_checked(&weights, buffers, "WEIGHTS_0", Dimensions::Vec4, &[DataType::F32, DataType::U8, DataType::U16])?;
            let n = positions.len() / 3;
            let mut joints4 = Vec::with_capacity(n);
            let mut weights4 = Vec::with_capacity(joint_values.len() / 4);
            let mut zero_weight_vertices = 0;
            for (vertex, (j, w)) in joint_values.chunks_exact(4).zip(weight_values.chunks_exact(4)).enumerate() {
                let mut w4 = [w[0], w[1], w[2], w[3]];
                if w4.iter().all(|&x| x == 0.0) {
                    w4 = [1.0, 0.0, 0.0, 0.0];
                    zero_weight_vertices += 1;
                }
                let mut j4 = [0u16; 4];
                for k in 0..4 {
                    let joint = j[k] as usize;
                    if joint >= joint_count {
                        if w4[k] == 0.0 {
                            continue; // unused influence slot
                        }
                        return Err(ImportError::JointIndexOutOfRange { mesh: m, primitive: p, vertex, joint, skin: skin.index(), joint_count });
                    }
                    j4[k] = skin_joints[joint];
                }
                joints4.push(j4);
                weights4.push(w4);
            }
            if zero_weight_vertices > 0 {
                warnings.push(ImportWarning::ZeroWeights { mesh: m, primitive: p, vertices: zero_weight_vertices });
            }
            let v3 = |flat: Vec<f32>| flat.chunks_exact(3).map(|v| M::vec3(v[0], v[1], v[2])).collect::<Vec<_>>();
            let has_normals = normals.is_some();
            let skinned = SkinnedVertices::new(v3(positions), normals.map(v3), joints4, weights4)
                .map_err(|source| ImportError::Mesh { mesh: m, primitive: p, source })?;
            // Morph targets: POSITION offsets (zero when a target has none),
            // NORMAL offsets when the mesh has normals.
            let targets: Vec<_> = primitive.morph_targets().collect();
            let morph_targets = if targets.is_empty() {
                None
            } else {
                let read = |acc: Option<::gltf::Accessor>, what: &str| -> Result<Vec<M::Vec3>, ImportError> {
                    match acc {
                        Some(acc) => Ok(v3(read_checked(&acc, buffers, what, Dimensions::Vec3, &[DataType::F32, DataType::I8, DataType::U8, DataType::I16, DataType::U16])?)),
                        None => Ok(vec![M::vec3(0.0, 0.0, 0.0); n]),
                    }
                };
                let mut positions = Vec::with_capacity(targets.len());
                let mut normal_offsets = Vec::with_capacity(targets.len());
                for t in &targets {
                    positions.push(read(t.positions(), "morph target POSITION")?);
                    normal_offsets.push(read(t.normals(), "morph target NORMAL")?);
                }
                let names = super::animation::target_names(&mesh, targets.len());
                let defaults: Vec<f32> = (0..targets.len()).map(|t| mesh.weights().and_then(|w| w.get(t)).copied().unwrap_or(0.0)).collect();
                match MorphTargets::new(n, names, defaults, positions, has_normals.then_some(normal_offsets)) {
                    Ok(t) => Some(t),
                    Err(e) => {
                        warnings.push(ImportWarning::MorphTargetsIgnored { mesh: m, primitive: p, reason: e.to_string() });
                        None
                    }
                }
            };
            out.push(ImportedMesh { node: node.index(), node_name: nodes.names[node.index()].clone(), mesh_index: m, primitive_index: p, skeleton, mesh: skinned, morph_targets });
        }
    }
    Ok(out)
}
