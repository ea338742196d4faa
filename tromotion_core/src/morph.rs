//! Morph targets (blend shapes): per-vertex position and normal offsets
//! weighted per frame, applied before skinning, as glTF defines them
//! (`p = base + Σ wᵢ · Δpᵢ`, then skinned; normals the same, renormalised
//! after skinning).
//!
//! Weights come from clips as float curves named by [`morph_curve_name`]
//! (the glTF import turns `weights` channels into such curves), so they are
//! sampled, blended, cross-faded and carried through state machines like
//! any float curve ([`crate::state_machine::StateMachineInstance::curve_value`]).

use crate::job_error::JobError;
use crate::math::{GlamBackend, MathBackend};
use crate::skinning::{skin_normal, skin_point, SkinnedVertices};

/// The float-curve name of morph target `target` of the mesh on node
/// `node`: `morph:<node>/<target>` (one convention, used by the glTF import,
/// the state machine and the Bevy plugin).
pub fn morph_curve_name(node: &str, target: &str) -> String {
    format!("morph:{node}/{target}")
}

/// Why [`MorphTargets::new`] refused its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MorphTargetsError {
    /// A target has a different vertex count than the mesh. Re-export the mesh.
    #[error("morph target {target} '{name}' has {actual} {what}, the mesh has {expected} vertices")]
    LengthMismatch {
        /// The target index.
        target: usize,
        /// Its name.
        name: String,
        /// `position offsets` or `normal offsets`.
        what: &'static str,
        /// Its count.
        actual: usize,
        /// The mesh's vertex count.
        expected: usize,
    },
    /// Names and default weights do not pair with the targets.
    #[error("{names} names and {weights} default weights for {targets} morph targets")]
    Counts {
        /// Target count.
        targets: usize,
        /// Names given.
        names: usize,
        /// Default weights given.
        weights: usize,
    },
    /// An offset or default weight is NaN or infinite.
    #[error("morph target {target} '{name}' has a non-finite value")]
    NonFinite {
        /// The target index.
        target: usize,
        /// Its name.
        name: String,
    },
}

/// The morph targets of one mesh: names, default weights, and per target the
/// position offsets (and normal offsets, when the mesh has normals).
#[derive(Clone, Debug, PartialEq)]
pub struct MorphTargets<M: MathBackend = GlamBackend> {
    names: Vec<String>,
    default_weights: Vec<f32>,
    positions: Vec<Vec<M::Vec3>>,
    normals: Option<Vec<Vec<M::Vec3>>>,
    vertex_count: usize,
}

impl<M: MathBackend> MorphTargets<M> {
    /// Checks the offsets against a mesh of `vertex_count` vertices.
    pub fn new(
        vertex_count: usize,
        names: Vec<String>,
        default_weights: Vec<f32>,
        positions: Vec<Vec<M::Vec3>>,
        normals: Option<Vec<Vec<M::Vec3>>>,
    ) -> Result<Self, MorphTargetsError> {
        let n = positions.len();
        if names.len() != n || default_weights.len() != n || normals.as_ref().is_some_and(|v| v.len() != n) {
            return Err(MorphTargetsError::Counts { targets: n, names: names.len(), weights: default_weights.len() });
        }
        for (t, p) in positions.iter().enumerate() {
            let name = || names[t].clone();
            if p.len() != vertex_count {
                return Err(MorphTargetsError::LengthMismatch { target: t, name: name(), what: "position offsets", actual: p.len(), expected: vertex_count });
            }
            if let Some(nrm) = normals.as_ref().map(|v| &v[t]) {
                if nrm.len() != vertex_count {
                    return Err(MorphTargetsError::LengthMismatch {
                        target: t,
                        name: name(),
                        what: "normal offsets",
                        actual: nrm.len(),
                        expected: vertex_count,
                    });
                }
            }
            let finite = p.iter().chain(normals.as_ref().map_or(&[][..], |v| &v[t][..])).all(|&v| crate::math::generic::vec3_is_finite::<M>(v))
                && default_weights[t].is_finite();
            if !finite {
                return Err(MorphTargetsError::NonFinite { target: t, name: name() });
            }
        }
        Ok(Self { names, default_weights, positions, normals, vertex_count })
    }
    /// Number of targets.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// True without targets.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
    /// Target names (glTF `extras.targetNames`, else the index).
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// The weights without animation (glTF `mesh.weights`, else 0).
    pub fn default_weights(&self) -> &[f32] {
        &self.default_weights
    }
    /// Position offsets of target `t`.
    pub fn position_offsets(&self, t: usize) -> &[M::Vec3] {
        &self.positions[t]
    }
    /// Vertex count of the mesh.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }
}

/// Morphs and skins a mesh in one pass: each vertex's bind position (and
/// normal) plus its targets' offsets × weights, then [`crate::CpuSkinningJob`]'s
/// linear blend skinning. Targets of weight 0 cost nothing.
///
/// Validation ([`MorphedSkinningJob::validate`]): `targets` belong to a mesh
/// of `mesh`'s vertex count; `weights` has one finite value per target;
/// every influencing joint has a skinning matrix; outputs have the vertex
/// count (normals: 0 when the mesh has none). Allocation-free.
pub struct MorphedSkinningJob<'a, M: MathBackend = GlamBackend> {
    /// Skinning matrices from [`crate::SkinningMatricesJob`].
    pub skinning_matrices: &'a [M::Mat4],
    /// The bind-pose mesh.
    pub mesh: &'a SkinnedVertices<M>,
    /// Its morph targets.
    pub targets: &'a MorphTargets<M>,
    /// One weight per target (e.g. the clip's morph curves this frame).
    pub weights: &'a [f32],
    /// Output positions, one per vertex.
    pub out_positions: &'a mut [M::Vec3],
    /// Output normals (one per vertex), or `None` to skip them.
    pub out_normals: Option<&'a mut [M::Vec3]>,
}

impl<M: MathBackend> MorphedSkinningJob<'_, M> {
    /// Checks the inputs (the rules are listed on the type).
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.mesh.vertex_count();
        let check = |what, actual: usize, expected: usize| if actual == expected { Ok(()) } else { Err(JobError::LengthMismatch { what, actual, expected }) };
        check("morph targets' vertex count", self.targets.vertex_count, n)?;
        check("morph weights", self.weights.len(), self.targets.len())?;
        if let Some(&value) = self.weights.iter().find(|w| !w.is_finite()) {
            return Err(JobError::NonFinite { what: "morph weight", value });
        }
        check("skinned positions output", self.out_positions.len(), n)?;
        if let Some(normals) = &self.out_normals {
            check("skinned normals output", normals.len(), if self.mesh.normals().is_some() { n } else { 0 })?;
        }
        if self.mesh.vertex_count() > 0 && self.mesh.max_joint() >= self.skinning_matrices.len() {
            return Err(JobError::LengthMismatch { what: "skinning matrices", actual: self.skinning_matrices.len(), expected: self.mesh.max_joint() + 1 });
        }
        Ok(())
    }

    /// Validates, then morphs and skins every vertex.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let (m, mesh, targets, weights) = (self.skinning_matrices, self.mesh, self.targets, self.weights);
        let active = || weights.iter().enumerate().filter(|(_, &w)| w != 0.0);
        for (v, out) in self.out_positions.iter_mut().enumerate() {
            let mut p = mesh.positions()[v];
            for (t, &w) in active() {
                p = M::vec3_add(p, M::vec3_scale(targets.positions[t][v], w));
            }
            *out = skin_point::<M>(m, &mesh.joints()[v], &mesh.weights()[v], p);
        }
        if let (Some(out_normals), Some(normals)) = (self.out_normals, mesh.normals()) {
            for (v, out) in out_normals.iter_mut().enumerate() {
                let mut n = normals[v];
                if let Some(offsets) = &targets.normals {
                    for (t, &w) in active() {
                        n = M::vec3_add(n, M::vec3_scale(offsets[t][v], w));
                    }
                }
                *out = skin_normal::<M>(m, &mesh.joints()[v], &mesh.weights()[v], n);
            }
        }
        Ok(())
    }
}
