//! Per-joint masks: which joints a layer affects, and how much.
//!
//! [`RawMask`] names joints (serialisable, hand-written in RON); it resolves
//! against a skeleton once into a [`JointMask`], a flat per-joint weight array.

use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use serde::{Deserialize, Serialize};

/// Why a mask cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaskError {
    /// A mask names a joint the skeleton does not have.
    #[error("mask names joint '{name}', which the skeleton does not have; valid joints: {}", valid.join(", "))]
    UnknownJoint {
        /// The unknown name.
        name: String,
        /// The skeleton's joint names.
        valid: Vec<String>,
    },
    /// A weight is negative, NaN or above 1.
    #[error("mask weight {weight} for '{joint}' is invalid; use a value in 0..=1")]
    BadWeight {
        /// The joint (name or index).
        joint: String,
        /// The weight.
        weight: f32,
    },
    /// A mask's weight array does not match the skeleton.
    #[error("mask has {actual} weights but the skeleton has {expected} joints")]
    LengthMismatch {
        /// Weights given.
        actual: usize,
        /// Joints in the skeleton.
        expected: usize,
    },
}

/// One entry of a [`RawMask`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaskEntry {
    /// The joint's name.
    pub joint: String,
    /// Apply to the joint's whole subtree (default) or to the joint alone.
    #[serde(default = "yes")]
    pub subtree: bool,
    /// Weight in `0..=1` (default 1). Later entries override earlier ones.
    #[serde(default = "one")]
    pub weight: f32,
}

fn yes() -> bool {
    true
}
fn one() -> f32 {
    1.0
}

/// A mask by joint names: e.g. "UpperBody" = `spine_01` and below.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMask {
    /// Entries applied in order (later ones override earlier ones).
    pub entries: Vec<MaskEntry>,
}

impl RawMask {
    /// A mask of the subtrees under each of `joints` (weight 1).
    pub fn subtrees(joints: &[&str]) -> Self {
        Self { entries: joints.iter().map(|j| MaskEntry { joint: (*j).into(), subtree: true, weight: 1.0 }).collect() }
    }
    /// Resolves names against `skeleton`.
    pub fn build<M: MathBackend>(&self, skeleton: &Skeleton<M>) -> Result<JointMask, MaskError> {
        let mut weights = vec![0.0; skeleton.joint_count()];
        for e in &self.entries {
            let root = skeleton
                .joint_index(&e.joint)
                .ok_or_else(|| MaskError::UnknownJoint { name: e.joint.clone(), valid: skeleton.joint_names().to_vec() })?;
            if !(0.0..=1.0).contains(&e.weight) {
                return Err(MaskError::BadWeight { joint: e.joint.clone(), weight: e.weight });
            }
            if e.subtree {
                for (j, w) in weights.iter_mut().enumerate() {
                    if skeleton.is_descendant_of(j, root) {
                        *w = e.weight;
                    }
                }
            } else {
                weights[root] = e.weight;
            }
        }
        Ok(JointMask { weights })
    }
}

/// Per-joint weights in `0..=1`, by joint index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointMask {
    weights: Vec<f32>,
}

impl JointMask {
    /// All joints at `weight`.
    pub fn uniform(joint_count: usize, weight: f32) -> Self {
        Self { weights: vec![weight; joint_count] }
    }
    /// Explicit per-joint weights for `skeleton`.
    pub fn from_weights<M: MathBackend>(skeleton: &Skeleton<M>, weights: Vec<f32>) -> Result<Self, MaskError> {
        if weights.len() != skeleton.joint_count() {
            return Err(MaskError::LengthMismatch { actual: weights.len(), expected: skeleton.joint_count() });
        }
        if let Some(j) = weights.iter().position(|w| !(0.0..=1.0).contains(w)) {
            return Err(MaskError::BadWeight { joint: skeleton.joint_names()[j].clone(), weight: weights[j] });
        }
        Ok(Self { weights })
    }
    /// Exactly the named joints (weight 1), not their children.
    pub fn from_joints<M: MathBackend>(skeleton: &Skeleton<M>, joints: &[&str]) -> Result<Self, MaskError> {
        RawMask { entries: joints.iter().map(|j| MaskEntry { joint: (*j).into(), subtree: false, weight: 1.0 }).collect() }.build(skeleton)
    }
    /// The subtree under `joint` (weight 1).
    pub fn from_subtree<M: MathBackend>(skeleton: &Skeleton<M>, joint: &str) -> Result<Self, MaskError> {
        RawMask::subtrees(&[joint]).build(skeleton)
    }
    /// `1 - w` per joint: e.g. the lower body from an upper-body mask.
    pub fn inverted(&self) -> Self {
        Self { weights: self.weights.iter().map(|w| 1.0 - w).collect() }
    }
    /// The weights, by joint index.
    #[inline]
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }
    /// Number of joints covered.
    #[inline]
    pub fn len(&self) -> usize {
        self.weights.len()
    }
    /// True when the mask covers no joints.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }
}
