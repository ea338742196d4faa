//! Skinning: per-joint skinning matrices and CPU linear-blend skinning.

use crate::math::{generic, GlamBackend, MathBackend};
use crate::sampling::JobError;
use crate::skeleton::Skeleton;
use serde::{Deserialize, Serialize};

/// Computes `skinning[i] = local_to_model[i] * inverse_bind[i]`: the matrix that
/// takes a bind-pose vertex straight to model space (what a GPU skinning
/// shader consumes).
pub struct SkinningMatricesJob<'a, M: MathBackend = GlamBackend> {
    /// Supplies the inverse bind matrices.
    pub skeleton: &'a Skeleton<M>,
    /// Model-space joint matrices from [`crate::LocalToModelJob`].
    pub local_to_model: &'a [M::Mat4],
    /// Output skinning matrices, one per joint.
    pub output: &'a mut [M::Mat4],
}

impl<M: MathBackend> SkinningMatricesJob<'_, M> {
    /// Checks the buffer lengths.
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.skeleton.joint_count();
        if self.local_to_model.len() != n {
            return Err(JobError::LengthMismatch { what: "skinning-matrices input", actual: self.local_to_model.len(), expected: n });
        }
        if self.output.len() != n {
            return Err(JobError::LengthMismatch { what: "skinning-matrices output", actual: self.output.len(), expected: n });
        }
        Ok(())
    }

    /// Validates, then computes the matrices.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let ibm = self.skeleton.inverse_bind_matrices();
        if self.skeleton.inverse_binds_affine() {
            for ((out, model), inv) in self.output.iter_mut().zip(self.local_to_model).zip(ibm) {
                *out = M::mat4_mul_affine(model, inv);
            }
        } else {
            for ((out, model), inv) in self.output.iter_mut().zip(self.local_to_model).zip(ibm) {
                *out = M::mat4_mul(model, inv);
            }
        }
        Ok(())
    }
}

/// Why [`SkinnedVertices::new`] rejected its data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkinnedVerticesError {
    /// Attribute arrays have different lengths; every attribute needs one entry per vertex.
    #[error("{what} has {actual} entries but there are {expected} vertices")]
    LengthMismatch {
        /// Which attribute.
        what: &'static str,
        /// Its length.
        actual: usize,
        /// The vertex count.
        expected: usize,
    },
    /// A vertex has a negative or non-finite weight, or all weights zero.
    #[error("vertex {vertex} has invalid weights {weights:?}; weights must be finite, >= 0 and not all zero")]
    BadWeights {
        /// The vertex index.
        vertex: usize,
        /// Its weights.
        weights: [f32; 4],
    },
    /// A position or normal is NaN or infinite.
    #[error("vertex {vertex} has a non-finite {what}")]
    NonFinite {
        /// The vertex index.
        vertex: usize,
        /// "position" or "normal".
        what: &'static str,
    },
}

/// Bind-pose vertex data for CPU skinning, with 4 influences per vertex.
/// Weights are renormalised to sum to 1 on construction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct SkinnedVertices<M: MathBackend = GlamBackend> {
    positions: Vec<M::Vec3>,
    normals: Option<Vec<M::Vec3>>,
    joints: Vec<[u16; 4]>,
    weights: Vec<[f32; 4]>,
    max_joint: u16,
}

impl<M: MathBackend> SkinnedVertices<M> {
    /// Validates the attributes and renormalises the weights.
    pub fn new(positions: Vec<M::Vec3>, normals: Option<Vec<M::Vec3>>, joints: Vec<[u16; 4]>, mut weights: Vec<[f32; 4]>) -> Result<Self, SkinnedVerticesError> {
        let n = positions.len();
        let check = |what, actual| if actual != n { Err(SkinnedVerticesError::LengthMismatch { what, actual, expected: n }) } else { Ok(()) };
        check("JOINTS_0", joints.len())?;
        check("WEIGHTS_0", weights.len())?;
        if let Some(normals) = &normals {
            check("NORMAL", normals.len())?;
            if let Some(vertex) = normals.iter().position(|&v| !generic::vec3_is_finite::<M>(v)) {
                return Err(SkinnedVerticesError::NonFinite { vertex, what: "normal" });
            }
        }
        if let Some(vertex) = positions.iter().position(|&v| !generic::vec3_is_finite::<M>(v)) {
            return Err(SkinnedVerticesError::NonFinite { vertex, what: "position" });
        }
        for (vertex, w) in weights.iter_mut().enumerate() {
            let sum: f32 = w.iter().sum();
            if w.iter().any(|x| !x.is_finite() || *x < 0.0) || !(sum > 0.0) || !sum.is_finite() {
                return Err(SkinnedVerticesError::BadWeights { vertex, weights: *w });
            }
            for x in w.iter_mut() {
                *x /= sum;
            }
        }
        // Joints with zero weight do not count (exporters often write 0 there).
        let max_joint = joints
            .iter()
            .zip(&weights)
            .flat_map(|(j, w)| j.iter().zip(w).filter(|(_, &w)| w > 0.0).map(|(&j, _)| j))
            .max()
            .unwrap_or(0);
        Ok(Self { positions, normals, joints, weights, max_joint })
    }
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    /// Bind-pose positions.
    pub fn positions(&self) -> &[M::Vec3] {
        &self.positions
    }
    /// Bind-pose normals, when the mesh has them.
    pub fn normals(&self) -> Option<&[M::Vec3]> {
        self.normals.as_deref()
    }
    /// Joint indices per vertex.
    pub fn joints(&self) -> &[[u16; 4]] {
        &self.joints
    }
    /// Normalised weights per vertex.
    pub fn weights(&self) -> &[[f32; 4]] {
        &self.weights
    }
    /// The largest joint index with a non-zero weight.
    pub fn max_joint(&self) -> usize {
        self.max_joint as usize
    }
}

/// Linear-blend skinning on the CPU: `p' = Σ wᵢ · skinning[jᵢ] · p` for positions
/// and the same with `w = 0` (then renormalised) for normals. Normals use the
/// skinning matrices' linear part, exact for rotation and uniform scale (the
/// usual GPU-skinning convention).
pub struct CpuSkinningJob<'a, M: MathBackend = GlamBackend> {
    /// Skinning matrices from [`SkinningMatricesJob`].
    pub skinning_matrices: &'a [M::Mat4],
    /// The bind-pose mesh.
    pub mesh: &'a SkinnedVertices<M>,
    /// Output positions, one per vertex.
    pub out_positions: &'a mut [M::Vec3],
    /// Output normals (one per vertex), or `None` to skip them.
    pub out_normals: Option<&'a mut [M::Vec3]>,
}

impl<M: MathBackend> CpuSkinningJob<'_, M> {
    /// Checks lengths and that every influencing joint has a matrix.
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.mesh.vertex_count();
        if self.out_positions.len() != n {
            return Err(JobError::LengthMismatch { what: "skinned positions output", actual: self.out_positions.len(), expected: n });
        }
        if let Some(normals) = &self.out_normals {
            let expected = if self.mesh.normals.is_some() { n } else { 0 };
            if normals.len() != expected {
                return Err(JobError::LengthMismatch { what: "skinned normals output", actual: normals.len(), expected });
            }
        }
        if n > 0 && self.mesh.max_joint() >= self.skinning_matrices.len() {
            return Err(JobError::JointOutOfRange {
                what: "skinned mesh JOINTS_0",
                joint: self.mesh.max_joint(),
                joint_count: self.skinning_matrices.len(),
            });
        }
        Ok(())
    }

    /// Validates, then skins every vertex.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let m = self.skinning_matrices;
        let mesh = self.mesh;
        for (v, out) in self.out_positions.iter_mut().enumerate() {
            *out = skin_point::<M>(m, &mesh.joints[v], &mesh.weights[v], mesh.positions[v]);
        }
        if let (Some(out_normals), Some(normals)) = (self.out_normals, &mesh.normals) {
            for (v, out) in out_normals.iter_mut().enumerate() {
                *out = skin_normal::<M>(m, &mesh.joints[v], &mesh.weights[v], normals[v]);
            }
        }
        Ok(())
    }
}

/// Linear blend skinning of one bind-space point: `Σ w_k · M[j_k] · p`.
#[inline]
pub(crate) fn skin_point<M: MathBackend>(m: &[M::Mat4], j: &[u16; 4], w: &[f32; 4], p: M::Vec3) -> M::Vec3 {
    let mut acc = M::vec3(0.0, 0.0, 0.0);
    for k in 0..4 {
        if w[k] > 0.0 {
            acc = M::vec3_add(acc, M::vec3_scale(M::mat4_transform_point(&m[j[k] as usize], p), w[k]));
        }
    }
    acc
}

/// Linear blend skinning of one bind-space normal, renormalised.
#[inline]
pub(crate) fn skin_normal<M: MathBackend>(m: &[M::Mat4], j: &[u16; 4], w: &[f32; 4], n: M::Vec3) -> M::Vec3 {
    let mut acc = M::vec3(0.0, 0.0, 0.0);
    for k in 0..4 {
        if w[k] > 0.0 {
            acc = M::vec3_add(acc, M::vec3_scale(M::mat4_transform_vector(&m[j[k] as usize], n), w[k]));
        }
    }
    M::vec3_normalize_or_zero(acc)
}
