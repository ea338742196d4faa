//! [`RawIkRig::build`]: names to joint indices, chains checked, hinge axes
//! derived from the rest pose.

use super::{AimChain, Chain, FootPlacement, IkChainId, IkRig, IkRigError, RawIkChain, RawIkRig, TwoBoneChain, MAX_AIM_JOINTS};
use crate::ik::{AimChainSettings, AimSettings, IkError};
use crate::local_to_model::LocalToModelJob;
use crate::math::MathBackend;
use crate::skeleton::Skeleton;

fn vec3<M: MathBackend>(v: [f32; 3]) -> M::Vec3 {
    M::vec3(v[0], v[1], v[2])
}

fn finite3(what: &'static str, v: [f32; 3]) -> Result<(), IkError> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(IkError::NonFinite { what })
    }
}

impl<M: MathBackend> RawIkRig<M> {
    /// Resolves every joint and chain name against `skeleton` and checks the
    /// chains (joints linked root first, settings in range, foot placement
    /// consistent). Hinge axes not given are derived from the rest pose.
    pub fn build(&self, skeleton: &Skeleton<M>) -> Result<IkRig<M>, IkRigError> {
        let joint = |chain: &str, name: &str| {
            skeleton.joint_index(name).ok_or_else(|| IkRigError::UnknownJoint { chain: chain.to_owned(), joint: name.to_owned(), valid: skeleton.joint_names().to_vec() })
        };
        let linked = |chain: &str, joints: &[usize]| -> Result<(), IkRigError> {
            for pair in joints.windows(2) {
                if pair[0] == pair[1] || !skeleton.is_descendant_of(pair[1], pair[0]) {
                    let names = skeleton.joint_names();
                    return Err(IkRigError::NotLinked { chain: chain.to_owned(), joint: names[pair[1]].clone(), ancestor: names[pair[0]].clone() });
                }
            }
            Ok(())
        };
        fn settings_error(chain: &str) -> impl Fn(IkError) -> IkRigError + '_ {
            move |source| IkRigError::Settings { chain: chain.to_owned(), source }
        }

        // The rest pose's model matrices, for hinge axes.
        let mut rest = vec![M::mat4_identity(); skeleton.joint_count()];
        // (A built skeleton's rest pose always fits it: this cannot fail.)
        let _ = LocalToModelJob { skeleton, input: skeleton.rest_pose(), output: &mut rest }.run();
        if self.chains.len() > u16::MAX as usize {
            return Err(IkRigError::TooManyChains { count: self.chains.len() });
        }

        let mut names: Vec<String> = Vec::with_capacity(self.chains.len());
        let mut chains = Vec::with_capacity(self.chains.len());
        for raw in &self.chains {
            let name = raw.name();
            if names.iter().any(|n| n == name) {
                return Err(IkRigError::DuplicateChain { chain: name.to_owned() });
            }
            names.push(name.to_owned());
            chains.push(match raw {
                RawIkChain::TwoBone { start, mid, end, pole, settings, .. } => {
                    let joints = [joint(name, start)?, joint(name, mid)?, joint(name, end)?];
                    linked(name, &joints)?;
                    finite3("pole", *pole).map_err(settings_error(name))?;
                    settings.validate().map_err(settings_error(name))?;
                    let pole = vec3::<M>(*pole);
                    let mid_axis = settings.resolve_mid_axis(&rest[joints[0]], &rest[joints[1]], &rest[joints[2]], pole);
                    Chain::TwoBone(TwoBoneChain { joints, pole, mid_axis, settings: *settings })
                }
                RawIkChain::Aim { joints, weights, max_angles, forward, up, offset, pole, weight, twist_angle, .. } => {
                    if joints.is_empty() || joints.len() > MAX_AIM_JOINTS {
                        return Err(IkRigError::AimLength { chain: name.to_owned(), count: joints.len() });
                    }
                    let indices = joints.iter().map(|j| joint(name, j)).collect::<Result<Vec<_>, _>>()?;
                    linked(name, &indices)?;
                    for (what, v) in [("forward", *forward), ("up", *up), ("offset", *offset), ("pole", *pole)] {
                        finite3(what, v).map_err(settings_error(name))?;
                    }
                    let joint_weights = if weights.is_empty() { vec![1.0; joints.len()] } else { weights.clone() };
                    if joint_weights.len() != joints.len() {
                        return Err(IkRigError::Settings { chain: name.to_owned(), source: IkError::LengthMismatch { what: "aim chain weights", actual: weights.len(), expected: joints.len() } });
                    }
                    let settings = AimChainSettings {
                        aim: AimSettings { forward: vec3::<M>(*forward), up: vec3::<M>(*up), offset: vec3::<M>(*offset), twist_angle: *twist_angle, weight: *weight, max_angle: core::f32::consts::PI },
                        joint_weights,
                        max_angles: max_angles.clone(),
                    };
                    settings.validate().map_err(settings_error(name))?;
                    Chain::Aim(AimChain { joints: indices, pole: vec3::<M>(*pole), settings })
                }
            });
        }
        let of_kind = |kind: super::IkChainKind| -> Vec<String> {
            names.iter().zip(&chains).filter(|(_, c)| matches!((c, kind), (Chain::TwoBone(_), super::IkChainKind::TwoBone) | (Chain::Aim(_), super::IkChainKind::Aim))).map(|(n, _)| n.clone()).collect()
        };
        let find = |what: &'static str, name: &str, kind: super::IkChainKind| -> Result<IkChainId, IkRigError> {
            let valid = of_kind(kind);
            if valid.iter().any(|n| n == name) {
                Ok(IkChainId(names.iter().position(|n| n == name).unwrap_or(0) as u16))
            } else {
                let expected = if kind == super::IkChainKind::TwoBone { "TwoBone" } else { "Aim" };
                Err(IkRigError::UnknownChain { what, chain: name.to_owned(), expected, valid })
            }
        };

        let foot = match &self.foot_placement {
            None => None,
            Some(f) => {
                let legs = [find("foot_placement.left", &f.left, super::IkChainKind::TwoBone)?, find("foot_placement.right", &f.right, super::IkChainKind::TwoBone)?];
                if legs[0] == legs[1] {
                    return Err(IkRigError::FootPlacement(format!("left and right are the same chain '{}'", f.left)));
                }
                let pelvis = joint("foot_placement", &f.pelvis)?;
                let leg_joints = legs.map(|l| match &chains[l.index()] {
                    Chain::TwoBone(t) => t.joints,
                    Chain::Aim(_) => [0; 3],
                });
                for (leg, joints) in [&f.left, &f.right].into_iter().zip(leg_joints) {
                    if pelvis == joints[0] || !skeleton.is_descendant_of(joints[0], pelvis) {
                        return Err(IkRigError::FootPlacement(format!(
                            "the pelvis '{}' is not above leg '{leg}' (its start joint '{}' must be below the pelvis)",
                            f.pelvis,
                            skeleton.joint_names()[joints[0]]
                        )));
                    }
                }
                for (what, v) in [("foot_height", f.foot_height), ("max_step_up", f.max_step_up), ("max_step_down", f.max_step_down), ("max_foot_angle", f.max_foot_angle)] {
                    if !(v >= 0.0) || !v.is_finite() {
                        return Err(IkRigError::FootPlacement(format!("{what} is {v}; give a finite value >= 0")));
                    }
                }
                if !(0.0..=1.0).contains(&f.align_to_ground) {
                    return Err(IkRigError::FootPlacement(format!("align_to_ground is {}; give a value in 0..=1", f.align_to_ground)));
                }
                Some(FootPlacement {
                    legs,
                    ankles: leg_joints.map(|j| j[2]),
                    pelvis,
                    foot_height: f.foot_height,
                    max_step_up: f.max_step_up,
                    max_step_down: f.max_step_down,
                    contact_curves: f.contact_curves.clone(),
                    align_to_ground: f.align_to_ground,
                    max_foot_angle: f.max_foot_angle,
                })
            }
        };
        let look_at = match &self.look_at {
            Some(name) => Some(find("look_at", name, super::IkChainKind::Aim)?),
            None => chains.iter().position(|c| matches!(c, Chain::Aim(_))).map(|i| IkChainId(i as u16)),
        };
        Ok(IkRig { chains, names, foot, look_at, joint_count: skeleton.joint_count() })
    }
}
