//! Skeletons: the joint hierarchy, rest pose and inverse bind matrices.
//!
//! [`RawSkeleton`] is the editable, offline form (built by hand, by an importer or
//! deserialised); [`Skeleton`] is the validated, immutable runtime form in flat
//! joint-indexed arrays. Joints are ordered parents before children, so a single
//! forward pass over the arrays visits every parent before its children.

use crate::math::{generic, GlamBackend, MathBackend};
use crate::soa::SoaTransform;
use crate::transform::JointTransform;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Largest number of joints a skeleton may have (joint indices are `u16`).
pub const MAX_JOINTS: usize = u16::MAX as usize;

/// Why a [`RawSkeleton`] cannot become a [`Skeleton`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkeletonError {
    /// The skeleton has no joints. Add at least one joint.
    #[error("the skeleton has no joints; add at least one")]
    Empty,
    /// More than [`MAX_JOINTS`] joints. Split the character or drop unused joints.
    #[error("the skeleton has {count} joints; at most {MAX_JOINTS} are supported")]
    TooManyJoints {
        /// The number of joints given.
        count: usize,
    },
    /// A joint's parent index does not come before it. Order joints parents
    /// before children (this also rules out cycles).
    #[error("joint {joint} ('{name}') has parent {parent}, which does not come before it; order joints parents before children")]
    ParentNotBefore {
        /// The joint's index.
        joint: usize,
        /// The joint's name.
        name: String,
        /// The offending parent index.
        parent: usize,
    },
    /// Two joints share a name. Joint names must be unique because clips,
    /// masks and state machines refer to joints by name.
    #[error("joints {first} and {second} are both named '{name}'; joint names must be unique")]
    DuplicateName {
        /// The shared name.
        name: String,
        /// Index of the first joint with the name.
        first: usize,
        /// Index of the second joint with the name.
        second: usize,
    },
    /// A joint has an empty name. Give every joint a name.
    #[error("joint {joint} has an empty name")]
    EmptyName {
        /// The joint's index.
        joint: usize,
    },
    /// A rest transform or inverse bind matrix has a NaN or infinite component.
    #[error("joint {joint} ('{name}') has a non-finite {what}")]
    NonFinite {
        /// The joint's index.
        joint: usize,
        /// The joint's name.
        name: String,
        /// Which value: "rest transform" or "inverse bind matrix".
        what: &'static str,
    },
}

/// One joint of a [`RawSkeleton`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct RawJoint<M: MathBackend = GlamBackend> {
    /// Unique name (for glTF, the node name).
    pub name: String,
    /// Index of the parent joint, which must be smaller than this joint's index;
    /// `None` for a root. Several roots are allowed.
    pub parent: Option<usize>,
    /// Local rest (bind-time) transform relative to the parent.
    pub rest: JointTransform<M>,
    /// Inverse bind matrix: model space to this joint's bind space. Identity
    /// when `None` (glTF's rule for skins without `inverseBindMatrices`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inverse_bind: Option<M::Mat4>,
}

/// Editable skeleton description: a flat list of joints, parents first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct RawSkeleton<M: MathBackend = GlamBackend> {
    /// The joints, each parent before its children.
    pub joints: Vec<RawJoint<M>>,
}

impl<M: MathBackend> Default for RawSkeleton<M> {
    fn default() -> Self {
        Self { joints: Vec::new() }
    }
}

impl<M: MathBackend> RawSkeleton<M> {
    /// An empty skeleton to add joints to.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a joint and returns its index.
    pub fn add_joint(&mut self, name: impl Into<String>, parent: Option<usize>, rest: JointTransform<M>) -> usize {
        self.joints.push(RawJoint { name: name.into(), parent, rest, inverse_bind: None });
        self.joints.len() - 1
    }

    /// Checks the rules [`Skeleton`] relies on.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        if self.joints.is_empty() {
            return Err(SkeletonError::Empty);
        }
        if self.joints.len() > MAX_JOINTS {
            return Err(SkeletonError::TooManyJoints { count: self.joints.len() });
        }
        let mut seen: HashMap<&str, usize> = HashMap::with_capacity(self.joints.len());
        for (i, joint) in self.joints.iter().enumerate() {
            if joint.name.is_empty() {
                return Err(SkeletonError::EmptyName { joint: i });
            }
            if let Some(&first) = seen.get(joint.name.as_str()) {
                return Err(SkeletonError::DuplicateName { name: joint.name.clone(), first, second: i });
            }
            seen.insert(&joint.name, i);
            if let Some(parent) = joint.parent {
                if parent >= i {
                    return Err(SkeletonError::ParentNotBefore { joint: i, name: joint.name.clone(), parent });
                }
            }
            if !joint.rest.is_finite() {
                return Err(SkeletonError::NonFinite { joint: i, name: joint.name.clone(), what: "rest transform" });
            }
            if let Some(m) = &joint.inverse_bind {
                if !generic::mat4_is_finite::<M>(m) {
                    return Err(SkeletonError::NonFinite {
                        joint: i,
                        name: joint.name.clone(),
                        what: "inverse bind matrix",
                    });
                }
            }
        }
        Ok(())
    }

    /// Validates and builds the runtime skeleton.
    pub fn build(&self) -> Result<Skeleton<M>, SkeletonError> {
        self.validate()?;
        let n = self.joints.len();
        let mut skeleton = Skeleton {
            names: Vec::with_capacity(n),
            parents: Vec::with_capacity(n),
            rest_pose: Vec::with_capacity(n),
            rest_pose_soa: vec![SoaTransform::IDENTITY; crate::soa::soa_block_count(n)],
            inverse_bind_matrices: Vec::with_capacity(n),
            inverse_binds_affine: true,
            name_to_index: HashMap::with_capacity(n),
        };
        for (i, joint) in self.joints.iter().enumerate() {
            skeleton.names.push(joint.name.clone());
            skeleton.parents.push(joint.parent.map_or(NO_PARENT, |p| p as u16));
            let rest = &joint.rest;
            skeleton.rest_pose.push(JointTransform {
                translation: generic::vec3_flush_tiny::<M>(rest.translation),
                rotation: generic::quat_flush_tiny::<M>(rest.rotation),
                scale: generic::vec3_flush_tiny::<M>(rest.scale),
            });
            skeleton.inverse_bind_matrices.push(generic::mat4_flush_tiny::<M>(&joint.inverse_bind.unwrap_or_else(M::mat4_identity)));
            skeleton.name_to_index.insert(joint.name.clone(), i as u16);
        }
        crate::soa::fill_blocks(&skeleton.rest_pose, &mut skeleton.rest_pose_soa);
        skeleton.inverse_binds_affine = skeleton.inverse_bind_matrices.iter().all(|m| {
            let c = M::mat4_to_cols_array(m);
            [c[3], c[7], c[11], c[15]] == [0.0, 0.0, 0.0, 1.0]
        });
        Ok(skeleton)
    }
}

/// Parent index of a root joint in [`Skeleton::parents`].
pub const NO_PARENT: u16 = u16::MAX;

/// Immutable runtime skeleton: flat joint-indexed arrays, parents before children.
///
/// Serialises as its [`RawSkeleton`] and is validated again when deserialised.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "", into = "RawSkeleton<M>", try_from = "RawSkeleton<M>")]
pub struct Skeleton<M: MathBackend = GlamBackend> {
    names: Vec<String>,
    parents: Vec<u16>,
    rest_pose: Vec<JointTransform<M>>,
    /// The rest pose in blocks of four joints ([`crate::soa`]).
    rest_pose_soa: Vec<SoaTransform>,
    inverse_bind_matrices: Vec<M::Mat4>,
    /// Every inverse bind matrix has the bottom row `0 0 0 1`, so skinning
    /// matrices can use the affine product.
    inverse_binds_affine: bool,
    name_to_index: HashMap<String, u16>,
}

impl<M: MathBackend> From<Skeleton<M>> for RawSkeleton<M> {
    fn from(s: Skeleton<M>) -> Self {
        s.to_raw()
    }
}
impl<M: MathBackend> TryFrom<RawSkeleton<M>> for Skeleton<M> {
    type Error = SkeletonError;
    fn try_from(raw: RawSkeleton<M>) -> Result<Self, SkeletonError> {
        raw.build()
    }
}

impl<M: MathBackend> Skeleton<M> {
    /// Number of joints.
    #[inline]
    pub fn joint_count(&self) -> usize {
        self.names.len()
    }
    /// Joint names, by joint index.
    #[inline]
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }
    /// Parent index per joint ([`NO_PARENT`] for roots); each parent is smaller
    /// than its child.
    #[inline]
    pub fn parents(&self) -> &[u16] {
        &self.parents
    }
    /// The parent of `joint`, `None` for a root (or an out-of-range index).
    #[inline]
    pub fn parent(&self, joint: usize) -> Option<usize> {
        match self.parents.get(joint) {
            Some(&p) if p != NO_PARENT => Some(p as usize),
            _ => None,
        }
    }
    /// Number of ancestors of `joint` (0 for a root).
    pub fn depth(&self, joint: usize) -> usize {
        let mut depth = 0;
        let mut at = self.parent(joint);
        while let Some(p) = at {
            depth += 1;
            at = self.parent(p);
        }
        depth
    }
    /// The local rest pose, by joint index.
    #[inline]
    pub fn rest_pose(&self) -> &[JointTransform<M>] {
        &self.rest_pose
    }
    /// The rest pose in blocks of four joints ([`crate::soa`]; lanes past
    /// the last joint hold the identity).
    #[inline]
    pub fn rest_pose_soa(&self) -> &[SoaTransform] {
        &self.rest_pose_soa
    }
    /// Inverse bind matrices (model space to joint bind space), by joint index.
    #[inline]
    pub fn inverse_bind_matrices(&self) -> &[M::Mat4] {
        &self.inverse_bind_matrices
    }

    /// True when every inverse bind matrix is affine (bottom row `0 0 0 1`),
    /// as glTF exporters write them.
    #[inline]
    pub fn inverse_binds_affine(&self) -> bool {
        self.inverse_binds_affine
    }
    /// The index of the joint called `name`. Resolve names once, at load or bind
    /// time, and keep the index.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.name_to_index.get(name).map(|&i| i as usize)
    }
    /// True when `descendant` is `ancestor` or lies below it.
    pub fn is_descendant_of(&self, descendant: usize, ancestor: usize) -> bool {
        let mut j = descendant;
        loop {
            if j == ancestor {
                return true;
            }
            match self.parent(j) {
                Some(p) => j = p,
                None => return false,
            }
        }
    }
    /// Bytes this value occupies, counting `Vec` capacities: the inline
    /// struct, the joint-indexed arrays (names with their string bytes,
    /// parents, rest pose, inverse bind matrices) and the name lookup table.
    ///
    /// The lookup table is approximate: its capacity times the key and value
    /// sizes, plus the key strings (the hash map's bucket rounding and control
    /// bytes are not counted).
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        let strings = |it: &mut dyn Iterator<Item = &String>| it.map(String::capacity).sum::<usize>();
        size_of::<Self>()
            + self.names.capacity() * size_of::<String>()
            + strings(&mut self.names.iter())
            + self.parents.capacity() * size_of::<u16>()
            + self.rest_pose.capacity() * size_of::<JointTransform<M>>()
            + self.inverse_bind_matrices.capacity() * size_of::<M::Mat4>()
            + self.name_to_index.capacity() * (size_of::<String>() + size_of::<u16>())
            + strings(&mut self.name_to_index.keys())
    }
    /// The editable form of this skeleton.
    pub fn to_raw(&self) -> RawSkeleton<M> {
        RawSkeleton {
            joints: (0..self.joint_count())
                .map(|i| RawJoint {
                    name: self.names[i].clone(),
                    parent: self.parent(i),
                    rest: self.rest_pose[i],
                    inverse_bind: Some(self.inverse_bind_matrices[i]),
                })
                .collect(),
        }
    }
}
