//! Serialisable IK configuration, for post-process stages authored in RON or
//! in code. Every field has a default, so a RON file only lists what it
//! changes (`(soften: 0.97)`).

use super::{check_angle_limit, check_finite, check_unit_range, IkError};
use crate::math::{generic, GlamBackend, MathBackend};
use serde::{Deserialize, Serialize};

/// The per-chain constants of a [`TwoBoneIkJob`](super::TwoBoneIkJob)
/// (the per-frame target and pole come from the game).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "", default, deny_unknown_fields)]
pub struct TwoBoneIkSettings<M: MathBackend = GlamBackend> {
    /// See [`TwoBoneIkJob::soften`](super::TwoBoneIkJob::soften). Default 1
    /// (no softening).
    pub soften: f32,
    /// See [`TwoBoneIkJob::weight`](super::TwoBoneIkJob::weight). Default 1.
    pub weight: f32,
    /// See [`TwoBoneIkJob::twist_angle`](super::TwoBoneIkJob::twist_angle).
    /// Default 0.
    pub twist_angle: f32,
    /// The mid joint's hinge axis in its local space; `None` (the default)
    /// derives it from the rest pose with
    /// [`hinge_axis_from_pose`](super::hinge_axis_from_pose).
    pub mid_axis: Option<M::Vec3>,
}

impl<M: MathBackend> Default for TwoBoneIkSettings<M> {
    fn default() -> Self {
        Self { soften: 1.0, weight: 1.0, twist_angle: 0.0, mid_axis: None }
    }
}

impl<M: MathBackend> TwoBoneIkSettings<M> {
    /// The checks [`TwoBoneIkJob::validate`](super::TwoBoneIkJob::validate)
    /// makes on these values, done once at load time.
    pub fn validate(&self) -> Result<(), IkError> {
        check_unit_range("soften", self.soften)?;
        check_unit_range("weight", self.weight)?;
        check_finite("twist_angle", self.twist_angle)?;
        if let Some(axis) = self.mid_axis {
            if !generic::vec3_is_finite::<M>(axis) {
                return Err(IkError::NonFinite { what: "mid_axis" });
            }
            if super::math::len2::<M>(super::math::normalize::<M>(axis)) == 0.0 {
                return Err(IkError::ZeroAxis { what: "mid_axis" });
            }
        }
        Ok(())
    }

    /// `mid_axis`, or the hinge axis of the given (rest) pose matrices.
    pub fn resolve_mid_axis(&self, start_joint: &M::Mat4, mid_joint: &M::Mat4, end_joint: &M::Mat4, pole_vector: M::Vec3) -> M::Vec3 {
        self.mid_axis.unwrap_or_else(|| super::hinge_axis_from_pose::<M>(start_joint, mid_joint, end_joint, pole_vector))
    }
}

/// The per-joint constants of an [`AimIkJob`](super::AimIkJob) (also the
/// shared part of an [`AimChainSettings`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "", default, deny_unknown_fields)]
pub struct AimSettings<M: MathBackend = GlamBackend> {
    /// Joint-local axis to point at the target. Default `+Z` (glTF's
    /// forward); rigs differ, check the head joint's axes.
    pub forward: M::Vec3,
    /// Joint-local up axis. Default `+Y`.
    pub up: M::Vec3,
    /// Joint-local aiming point (eyes). Default zero.
    pub offset: M::Vec3,
    /// Extra rotation about the aim direction, radians. Default 0.
    pub twist_angle: f32,
    /// Amount of aim in `0..=1`. Default 1.
    pub weight: f32,
    /// Largest correction angle in radians. Default `PI` (no limit).
    pub max_angle: f32,
}

impl<M: MathBackend> Default for AimSettings<M> {
    fn default() -> Self {
        Self {
            forward: M::vec3(0.0, 0.0, 1.0),
            up: M::vec3(0.0, 1.0, 0.0),
            offset: M::vec3(0.0, 0.0, 0.0),
            twist_angle: 0.0,
            weight: 1.0,
            max_angle: core::f32::consts::PI,
        }
    }
}

impl<M: MathBackend> AimSettings<M> {
    /// The checks the aim jobs make on these values, done once at load time.
    pub fn validate(&self) -> Result<(), IkError> {
        for (what, v) in [("forward", self.forward), ("up", self.up), ("offset", self.offset)] {
            if !generic::vec3_is_finite::<M>(v) {
                return Err(IkError::NonFinite { what });
            }
        }
        for (what, v) in [("forward", self.forward), ("up", self.up)] {
            if super::math::len2::<M>(super::math::normalize::<M>(v)) == 0.0 {
                return Err(IkError::ZeroAxis { what });
            }
        }
        check_finite("twist_angle", self.twist_angle)?;
        check_unit_range("weight", self.weight)?;
        check_angle_limit("max_angle", self.max_angle)
    }
}

/// The constants of an [`AimChainJob`](super::AimChainJob): the aim of the
/// last joint plus per-joint shares and limits (`aim.max_angle` is not used
/// by the chain; `max_angles` is).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "", default, deny_unknown_fields)]
pub struct AimChainSettings<M: MathBackend = GlamBackend> {
    /// Forward, up, offset (in the last joint's space), twist and weight.
    pub aim: AimSettings<M>,
    /// Each joint's share of the turn, first to last (e.g. `[0.2, 0.3, 0.5]`).
    pub joint_weights: Vec<f32>,
    /// Each joint's angle limit in radians; empty for none.
    pub max_angles: Vec<f32>,
}

impl<M: MathBackend> Default for AimChainSettings<M> {
    fn default() -> Self {
        Self { aim: AimSettings::default(), joint_weights: Vec::new(), max_angles: Vec::new() }
    }
}

impl<M: MathBackend> AimChainSettings<M> {
    /// The checks [`AimChainJob::validate`](super::AimChainJob::validate)
    /// makes on these values (for a chain of `joint_weights.len()` joints).
    pub fn validate(&self) -> Result<(), IkError> {
        let n = self.joint_weights.len();
        if n == 0 {
            return Err(IkError::EmptyChain);
        }
        if !self.max_angles.is_empty() && self.max_angles.len() != n {
            return Err(IkError::LengthMismatch { what: "aim chain max_angles", actual: self.max_angles.len(), expected: n });
        }
        for &w in &self.joint_weights {
            check_finite("aim chain joint weight", w)?;
            if w < 0.0 {
                return Err(IkError::OutOfRange { what: "aim chain joint weight", value: w, min: 0.0, max: f32::INFINITY });
            }
        }
        for &a in &self.max_angles {
            check_angle_limit("aim chain max angle", a)?;
        }
        let mut aim = self.aim;
        aim.max_angle = 0.0;
        aim.validate()
    }
}
