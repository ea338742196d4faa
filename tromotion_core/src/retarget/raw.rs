//! The offline joint map: [`RawRetargetMap`] and its builders.

use super::error::{closest_names, RetargetError};
use super::runtime::RetargetMap;
use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use serde::{Deserialize, Serialize};

/// Which target joint follows which source joint, plus the root / hips joint
/// and the hip-height scale. Serialisable; in RON:
///
/// ```ron
/// (
///     pairs: [("mixamorig:Hips", "hips"), ("mixamorig:LeftUpLeg", "thigh.L")],
///     match_names: true,
///     aliases: [("spine", ["Spine", "spine_01"])],
///     hips: "hips",
/// )
/// ```
///
/// Resolution, per target joint: an explicit pair naming it wins; otherwise,
/// with `match_names`, the source joint of the same name, else of a name in the
/// same alias group (first listed first); otherwise the joint is unmapped and
/// keeps its rest pose. [`RawRetargetMap::build`] checks every name.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRetargetMap {
    /// Explicit `(source joint name, target joint name)` pairs.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pairs: Vec<(String, String)>,
    /// Map target joints without a pair to the source joint of the same name
    /// (or of an alias of it).
    #[serde(default)]
    pub match_names: bool,
    /// Alias groups `(name, alternative names)`: names in one group denote the
    /// same joint when matching names. Names neither skeleton has are ignored.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub aliases: Vec<(String, Vec<String>)>,
    /// The target root joint: the top of the translated chain (default: the
    /// highest mapped ancestor of the hips, else the highest mapped joint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root: Option<String>,
    /// The target hips joint: the bottom of the translated chain (default: the
    /// mapped joint humanoid matching recognises as hips, else the root).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hips: Option<String>,
    /// Scale applied to the translated chain's displacement (default: target
    /// leg height / source leg height, measured on the rest poses).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hip_scale: Option<f32>,
    /// Align the bones first (for rigs whose rest poses differ, e.g. knees
    /// bent one way in A and the other in B, A-pose against T-pose): each
    /// mapped target joint with exactly one mapped child is turned, at build
    /// time, by the shortest arc that makes it point at that child as the
    /// source's rest bone does, parents first. Rotations are then transferred
    /// relative to that aligned pose ([`RetargetMap::reference_rotation`]),
    /// so B's bones follow A's bone *directions* rather than A's rotations
    /// away from rest. Default off: relative to B's own rest pose.
    #[serde(default, skip_serializing_if = "core::ops::Not::not")]
    pub align_bone_directions: bool,
    /// Morph meshes `(source node name, target node name)`: baked clips'
    /// morph curves (`morph:<node>/<target>`) of a source mesh are renamed to
    /// the target mesh's; target names carry over as they are (meshes that
    /// share a blend-shape set, e.g. ARKit names). Other curves are kept.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub morph_meshes: Vec<(String, String)>,
}

impl RawRetargetMap {
    /// Renames the morph curves of source mesh node `source` to target mesh node `target` when baking.
    pub fn with_morph_mesh(mut self, source: impl Into<String>, target: impl Into<String>) -> Self {
        self.morph_meshes.push((source.into(), target.into()));
        self
    }
    /// An empty map (add pairs, or enable name matching).
    pub fn new() -> Self {
        Self::default()
    }
    /// Every target joint follows the source joint of the same name.
    pub fn by_name() -> Self {
        Self { match_names: true, ..Self::default() }
    }
    /// Adds alias groups and enables name matching (they apply to it):
    /// `RawRetargetMap::by_name().with_aliases(vec![("hips".into(), vec!["pelvis".into()])])`.
    pub fn with_aliases(mut self, aliases: Vec<(String, Vec<String>)>) -> Self {
        self.match_names = true;
        self.aliases.extend(aliases);
        self
    }
    /// Adds an explicit `(source, target)` pair.
    pub fn with_pair(mut self, source: impl Into<String>, target: impl Into<String>) -> Self {
        self.pairs.push((source.into(), target.into()));
        self
    }
    /// Sets the target root joint.
    pub fn with_root(mut self, target_joint: impl Into<String>) -> Self {
        self.root = Some(target_joint.into());
        self
    }
    /// Sets the target hips joint.
    pub fn with_hips(mut self, target_joint: impl Into<String>) -> Self {
        self.hips = Some(target_joint.into());
        self
    }
    /// Sets the displacement scale of the root-to-hips chain.
    pub fn with_hip_scale(mut self, scale: f32) -> Self {
        self.hip_scale = Some(scale);
        self
    }
    /// Enables [`RawRetargetMap::align_bone_directions`].
    pub fn with_bone_alignment(mut self) -> Self {
        self.align_bone_directions = true;
        self
    }
    /// Humanoid name matching (see [`super::humanoid`]): the canonical
    /// humanoid bones both skeletons have, paired, plus a report of what
    /// matched and what did not.
    pub fn humanoid<M: MathBackend>(source: &Skeleton<M>, target: &Skeleton<M>) -> (Self, super::HumanoidReport) {
        super::humanoid(source, target)
    }

    /// Parses RON text (`file` names the source in errors). `Some` may be
    /// omitted around the optional fields.
    #[cfg(feature = "ron")]
    pub fn from_ron(text: &str, file: &str) -> Result<Self, crate::ron_file::RonError> {
        crate::ron_file::parse(text, file)
    }

    /// Resolves the names: the source joint of each target joint.
    pub(crate) fn resolve<M: MathBackend>(&self, source: &Skeleton<M>, target: &Skeleton<M>) -> Result<Vec<Option<u16>>, RetargetError> {
        let mut map: Vec<Option<u16>> = vec![None; target.joint_count()];
        for (s, t) in &self.pairs {
            let context = format!("pair (\"{s}\", \"{t}\")");
            let sj = source_joint(source, s, &context)?;
            let tj = target_joint(target, t, &context)?;
            if let Some(first) = map[tj] {
                return Err(RetargetError::DuplicateTarget {
                    target: t.clone(),
                    first_source: source.joint_names()[first as usize].clone(),
                    second_source: s.clone(),
                });
            }
            map[tj] = Some(sj as u16);
        }
        if self.match_names {
            for (tj, slot) in map.iter_mut().enumerate() {
                if slot.is_some() {
                    continue;
                }
                let name = &target.joint_names()[tj];
                let groups = self.aliases.iter().filter(|(canonical, alts)| canonical == name || alts.contains(name));
                let candidates = std::iter::once(name).chain(groups.flat_map(|(canonical, alts)| std::iter::once(canonical).chain(alts)));
                *slot = candidates.filter_map(|n| source.joint_index(n)).next().map(|j| j as u16);
            }
        }
        if map.iter().all(Option::is_none) {
            return Err(RetargetError::EmptyMap { source_joints: source.joint_count(), target_joints: target.joint_count() });
        }
        Ok(map)
    }

    /// Checks every name and computes the runtime map for playing `source`'s
    /// poses on `target`.
    pub fn build<M: MathBackend>(&self, source: &Skeleton<M>, target: &Skeleton<M>) -> Result<RetargetMap<M>, RetargetError> {
        if let Some(k) = self.hip_scale {
            if !(k.is_finite() && k > 0.0) {
                return Err(RetargetError::BadHipScale { value: k });
            }
        }
        let sources = self.resolve(source, target)?;
        let named = |name: &Option<String>, what: &'static str| -> Result<Option<usize>, RetargetError> {
            let Some(name) = name else { return Ok(None) };
            let j = target_joint(target, name, what)?;
            if sources[j].is_none() {
                let mapped = (0..target.joint_count()).filter(|&t| sources[t].is_some()).map(|t| target.joint_names()[t].clone()).collect();
                return Err(RetargetError::NotMapped { what, name: name.clone(), mapped });
            }
            Ok(Some(j))
        };
        let root = named(&self.root, "root")?;
        let hips = named(&self.hips, "hips")?;
        let mut map = super::build::build_map(source, target, sources, root, hips, self.hip_scale, self.align_bone_directions)?;
        map.morph_meshes = self.morph_meshes.clone();
        Ok(map)
    }
}

pub(crate) fn source_joint<M: MathBackend>(skeleton: &Skeleton<M>, name: &str, context: &str) -> Result<usize, RetargetError> {
    skeleton.joint_index(name).ok_or_else(|| RetargetError::UnknownSourceJoint {
        name: name.to_owned(),
        context: context.to_owned(),
        closest: closest_names(name, skeleton.joint_names()),
        valid: skeleton.joint_names().to_vec(),
    })
}

pub(crate) fn target_joint<M: MathBackend>(skeleton: &Skeleton<M>, name: &str, context: &str) -> Result<usize, RetargetError> {
    skeleton.joint_index(name).ok_or_else(|| RetargetError::UnknownTargetJoint {
        name: name.to_owned(),
        context: context.to_owned(),
        closest: closest_names(name, skeleton.joint_names()),
        valid: skeleton.joint_names().to_vec(),
    })
}
