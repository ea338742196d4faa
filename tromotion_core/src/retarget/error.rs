//! Retargeting errors.

use crate::job_error::JobError;

fn names(list: &[String]) -> String {
    if list.is_empty() {
        "(none)".to_owned()
    } else {
        list.join(", ")
    }
}

/// Why a retarget map cannot be built or a clip cannot be retargeted. Each
/// variant names the offending joint (or clip) and, for unknown names, the
/// closest valid names first and then every valid one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetError {
    /// No target joint follows any source joint. Add `(source, target)` pairs,
    /// use [`super::RawRetargetMap::by_name`] when the names are identical, an
    /// alias table, or [`super::RawRetargetMap::humanoid`].
    #[error("the retarget map maps no target joint to a source joint ({source_joints} source and {target_joints} target joints); add (source, target) pairs, match identical names (RawRetargetMap::by_name), add aliases, or use RawRetargetMap::humanoid")]
    EmptyMap {
        /// Joints in the source skeleton.
        source_joints: usize,
        /// Joints in the target skeleton.
        target_joints: usize,
    },
    /// A name the source skeleton does not have. Fix the spelling (names are
    /// case-sensitive) or remove the entry.
    #[error("{context}: the source skeleton has no joint '{name}'; closest: {}; valid source joints: {}", names(closest), names(valid))]
    UnknownSourceJoint {
        /// The unknown name.
        name: String,
        /// Where it was used, e.g. `pair ("Hip", "hips")`.
        context: String,
        /// Up to three valid names closest to it.
        closest: Vec<String>,
        /// Every source joint name.
        valid: Vec<String>,
    },
    /// A name the target skeleton does not have. Fix the spelling (names are
    /// case-sensitive) or remove the entry.
    #[error("{context}: the target skeleton has no joint '{name}'; closest: {}; valid target joints: {}", names(closest), names(valid))]
    UnknownTargetJoint {
        /// The unknown name.
        name: String,
        /// Where it was used, e.g. `pair ("Hips", "hip")` or `root`.
        context: String,
        /// Up to three valid names closest to it.
        closest: Vec<String>,
        /// Every target joint name.
        valid: Vec<String>,
    },
    /// Two pairs drive the same target joint. Keep one of them: a target joint
    /// follows exactly one source joint.
    #[error("target joint '{target}' is mapped twice, from '{first_source}' and from '{second_source}'; keep one pair")]
    DuplicateTarget {
        /// The target joint.
        target: String,
        /// The source joint of the first pair.
        first_source: String,
        /// The source joint of the second pair.
        second_source: String,
    },
    /// The root or hips joint does not follow any source joint. Map it, or
    /// name a mapped joint.
    #[error("the {what} joint '{name}' is not mapped to a source joint; map it or choose one of the mapped target joints: {}", names(mapped))]
    NotMapped {
        /// "root" or "hips".
        what: &'static str,
        /// The joint.
        name: String,
        /// The mapped target joints.
        mapped: Vec<String>,
    },
    /// The hips must be the root or lie below it (the translated chain runs
    /// from the root down to the hips). Choose a root above the hips.
    #[error("the hips joint '{hips}' is not the root joint '{root}' or below it; choose a root that is an ancestor of the hips")]
    HipsNotBelowRoot {
        /// The hips joint.
        hips: String,
        /// The root joint.
        root: String,
    },
    /// The hip scale is not a finite positive number.
    #[error("hip_scale is {value}; use a finite value > 0 (or leave it unset to compute it from the leg heights)")]
    BadHipScale {
        /// The value given.
        value: f32,
    },
    /// The leg heights could not be measured (the hips or upper legs are not
    /// above the lowest foot, e.g. a rig lying along another axis than +Y).
    /// Set [`super::RawRetargetMap::hip_scale`] explicitly.
    #[error("cannot compute the hip scale: the source leg height is {source_height} and the target leg height {target_height} (model space +Y, hips or upper legs above the lowest foot); set hip_scale explicitly")]
    DegenerateHipHeight {
        /// The source's measured height.
        source_height: f32,
        /// The target's measured height.
        target_height: f32,
    },
    /// A skeleton does not have the joint count the map was built for. Use the
    /// skeletons given to [`super::RawRetargetMap::build`].
    #[error("the {what} skeleton has {actual} joints but the retarget map was built for {expected}; pass the skeletons the map was built with")]
    SkeletonMismatch {
        /// "source" or "target".
        what: &'static str,
        /// Joints the map expects.
        expected: usize,
        /// Joints the skeleton has.
        actual: usize,
    },
    /// The clip was built for another skeleton than the source.
    #[error("clip '{clip}' was built for {clip_joints} joints but the source skeleton has {skeleton_joints}; retarget clips of the source skeleton")]
    ClipMismatch {
        /// The clip.
        clip: String,
        /// Joints the clip expects.
        clip_joints: usize,
        /// Joints of the source skeleton.
        skeleton_joints: usize,
    },
    /// Additive clips hold differences, not poses. Retarget the clip before
    /// making it additive ([`crate::RawClip::make_additive`] on the target).
    #[error("clip '{clip}' is additive; retarget the non-additive clip, then make the result additive on the target skeleton")]
    AdditiveClip {
        /// The clip.
        clip: String,
    },
    /// The bake frame rate is not a finite number in `(0, 1000]`.
    #[error("bake frame rate {fps} is invalid; use a finite value in (0, 1000], or None to keep the source key times")]
    BadFrameRate {
        /// The value given.
        fps: f32,
    },
    /// A state machine mask names a joint the map does not carry to the target.
    #[error("mask '{mask}' names source joint '{joint}', which no target joint follows; map it, or edit the mask (mapped source joints: {})", names(mapped))]
    UnmappedMaskJoint {
        /// The mask.
        mask: String,
        /// The joint name.
        joint: String,
        /// The source joints the map carries.
        mapped: Vec<String>,
    },
    /// Sampling the source clip failed (an internal inconsistency).
    #[error("sampling the source clip failed: {0}")]
    Sampling(#[from] JobError),
}

/// Up to three names of `valid` closest to `name` (case-insensitive edit distance).
pub(crate) fn closest_names(name: &str, valid: &[String]) -> Vec<String> {
    let name = name.to_lowercase();
    let mut scored: Vec<(usize, &String)> = valid.iter().map(|v| (edit_distance(&name, &v.to_lowercase()), v)).collect();
    scored.sort_by_key(|&(d, _)| d);
    scored.into_iter().take(3).map(|(_, v)| v.clone()).collect()
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (k, &cb) in b.iter().enumerate() {
            let above = row[k + 1];
            row[k + 1] = (above + 1).min(row[k] + 1).min(diagonal + usize::from(ca != cb));
            diagonal = above;
        }
    }
    row[b.len()]
}
