//! Humanoid name matching: joint names of common rigs (Mixamo, Unreal,
//! Blender / Rigify, 3ds Max Biped, RobotExpressive-style glued sides, …)
//! normalised onto canonical humanoid bones.
//!
//! A name is split into words at separators (`_ . - : | /` and spaces), at
//! lower-to-upper case changes (`UpperLegL` → `Upper Leg L`) and at digits,
//! then lower-cased. Rig prefixes (`mixamorig`, `Armature`, `DEF`, `Bip01`,
//! `ValveBiped`, `CC_Base`, …) and filler words (`joint`, `jnt`, `bone`) are
//! dropped, a side word (`L`/`Left`, `R`/`Right`, in any position) is taken
//! out, and the rest, joined, is looked up in a synonym table (e.g. `upleg`,
//! `upperleg`, `thigh` → upper leg; `leg`, `lowerleg`, `shin`, `calf` → lower
//! leg). Spine bones (`spine`, `spine_01`, `Spine1`, `chest`, `abdomen`,
//! `torso`, `LowerSpine`, …) are ordered by depth: the highest is
//! [`HumanoidBone::Spine`], the lowest [`HumanoidBone::Chest`] (with three
//! or more, the second is [`HumanoidBone::Spine1`]). The hips are the
//! common ancestor of the two upper legs when both are found (the joint the
//! legs hang from, whatever its name), else the joint with a hips-like name.

use super::raw::RawRetargetMap;
use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use serde::{Deserialize, Serialize};

/// A canonical humanoid bone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[allow(missing_docs)]
pub enum HumanoidBone {
    Hips,
    Spine,
    Spine1,
    /// The top spine bone (`Spine2`, `chest`, `spine_03`, `Torso`, …).
    Chest,
    Neck,
    Head,
    LeftShoulder,
    LeftUpperArm,
    LeftLowerArm,
    LeftHand,
    RightShoulder,
    RightUpperArm,
    RightLowerArm,
    RightHand,
    LeftUpperLeg,
    LeftLowerLeg,
    LeftFoot,
    LeftToes,
    RightUpperLeg,
    RightLowerLeg,
    RightFoot,
    RightToes,
}

use HumanoidBone::*;

impl HumanoidBone {
    /// Every bone, hips first.
    pub const ALL: [HumanoidBone; 22] = [
        Hips, Spine, Spine1, Chest, Neck, Head, LeftShoulder, LeftUpperArm, LeftLowerArm, LeftHand, RightShoulder, RightUpperArm, RightLowerArm, RightHand, LeftUpperLeg,
        LeftLowerLeg, LeftFoot, LeftToes, RightUpperLeg, RightLowerLeg, RightFoot, RightToes,
    ];
    fn index(self) -> usize {
        self as usize
    }
}

/// Which part a name denotes, before sides and spine ordering.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Hips,
    Spine,
    Neck,
    Head,
    Shoulder,
    UpperArm,
    LowerArm,
    Hand,
    UpperLeg,
    LowerLeg,
    Foot,
    Toes,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

const PREFIXES: &[&str] = &["mixamorig", "armature", "def", "bip", "biped", "valvebiped", "cc", "rig", "org", "skel"];
const FILLERS: &[&str] = &["joint", "jnt", "bone", "bn"];

/// Splits at separators, case changes and digit boundaries; lower-cased.
fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    for piece in name.split(['_', '.', '-', ':', '|', '/', ' ']) {
        let chars: Vec<char> = piece.chars().collect();
        let mut start = 0;
        for i in 1..chars.len() {
            let (prev, c) = (chars[i - 1], chars[i]);
            let next_lower = chars.get(i + 1).is_some_and(|n| n.is_lowercase());
            let boundary = (c.is_uppercase() && prev.is_lowercase())
                || (c.is_uppercase() && prev.is_uppercase() && next_lower)
                || (c.is_ascii_digit() != prev.is_ascii_digit());
            if boundary {
                out.push(chars[start..i].iter().collect::<String>().to_lowercase());
                start = i;
            }
        }
        if start < chars.len() {
            out.push(chars[start..].iter().collect::<String>().to_lowercase());
        }
    }
    out
}

fn part_of(key: &str) -> Option<Part> {
    Some(match key {
        "hips" | "hip" | "pelvis" => Part::Hips,
        "spine" | "chest" | "upperchest" | "abdomen" | "torso" | "lowerspine" | "upperspine" | "midspine" | "middlespine" | "lowerback" | "upperback" => Part::Spine,
        "neck" | "lowerneck" | "upperneck" => Part::Neck,
        "head" => Part::Head,
        "shoulder" | "clavicle" | "collar" | "collarbone" => Part::Shoulder,
        "upperarm" | "arm" | "uparm" | "humerus" => Part::UpperArm,
        "lowerarm" | "forearm" | "loarm" | "lowarm" | "elbow" => Part::LowerArm,
        "hand" | "palm" | "wrist" => Part::Hand,
        "upperleg" | "upleg" | "thigh" | "femur" => Part::UpperLeg,
        "lowerleg" | "leg" | "shin" | "calf" | "knee" | "loleg" | "lowleg" => Part::LowerLeg,
        "foot" | "ankle" => Part::Foot,
        "toe" | "toes" | "toebase" | "ball" => Part::Toes,
        _ => return None,
    })
}

/// The part and side a joint name denotes, if any.
fn classify_name(name: &str) -> Option<(Part, Option<Side>)> {
    let mut kept: Vec<String> = Vec::new();
    let mut side = None;
    let mut after_prefix = false;
    // A side glued to a lower-case word (`Lefthand`, `rightfoot`) is split off.
    let split: Vec<String> = words(name)
        .into_iter()
        .flat_map(|w| match ["left", "right"].iter().find(|s| w.len() > s.len() && w.starts_with(*s) && part_of(&w[s.len()..]).is_some()) {
            Some(side) => vec![side.to_string(), w[side.len()..].to_owned()],
            None => vec![w],
        })
        .collect();
    for w in split {
        let is_number = w.chars().all(|c| c.is_ascii_digit());
        if PREFIXES.contains(&w.as_str()) || (after_prefix && (is_number || w == "base")) {
            after_prefix = true;
            continue;
        }
        after_prefix = false;
        if FILLERS.contains(&w.as_str()) {
            continue;
        }
        let this_side = match w.as_str() {
            "l" | "left" | "lft" => Some(Side::Left),
            "r" | "right" | "rgt" | "rt" => Some(Side::Right),
            _ => None,
        };
        match this_side {
            Some(s) if side.is_some_and(|o| o != s) => return None,
            Some(s) => side = Some(s),
            None => kept.push(w),
        }
    }
    let number = kept.last().filter(|w| w.chars().all(|c| c.is_ascii_digit())).cloned();
    if number.is_some() {
        kept.pop();
    }
    let key = kept.concat();
    // A sided hip joint is where the thigh turns (mocap's `LeftHip`, `RHipJoint`).
    let part = if key == "hip" && side.is_some() { Part::UpperLeg } else { part_of(&key)? };
    if let Some(n) = number {
        let allowed = matches!(key.as_str(), "spine" | "neck" | "chest") || (part == Part::Toes && n.trim_start_matches('0').is_empty());
        if !allowed {
            return None;
        }
    }
    let sided = !matches!(part, Part::Hips | Part::Spine | Part::Neck | Part::Head);
    (sided == side.is_some()).then_some((part, side))
}

fn sided_bone(part: Part, side: Side) -> HumanoidBone {
    let left = side == Side::Left;
    match (part, left) {
        (Part::Shoulder, true) => LeftShoulder,
        (Part::Shoulder, false) => RightShoulder,
        (Part::UpperArm, true) => LeftUpperArm,
        (Part::UpperArm, false) => RightUpperArm,
        (Part::LowerArm, true) => LeftLowerArm,
        (Part::LowerArm, false) => RightLowerArm,
        (Part::Hand, true) => LeftHand,
        (Part::Hand, false) => RightHand,
        (Part::UpperLeg, true) => LeftUpperLeg,
        (Part::UpperLeg, false) => RightUpperLeg,
        (Part::LowerLeg, true) => LeftLowerLeg,
        (Part::LowerLeg, false) => RightLowerLeg,
        (Part::Foot, true) => LeftFoot,
        (Part::Foot, false) => RightFoot,
        (_, true) => LeftToes,
        (_, false) => RightToes,
    }
}

/// The canonical humanoid bones found in one skeleton.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct HumanoidRig {
    bones: [Option<usize>; 22],
    /// Other joints whose names also denote a bone already taken by a higher
    /// joint (e.g. a second neck bone, twist bones named like the limb).
    pub extra: Vec<(HumanoidBone, usize)>,
    /// True when the hips are the common ancestor of the upper legs and no
    /// joint of that name looks like hips (the hips-named joint, if any, is
    /// then in [`HumanoidRig::extra`]).
    pub hips_from_structure: bool,
}

impl HumanoidRig {
    /// The joint of `bone`, if found.
    #[inline]
    pub fn get(&self, bone: HumanoidBone) -> Option<usize> {
        self.bones[bone.index()]
    }
    /// The bones found, with their joints, in [`HumanoidBone::ALL`] order.
    pub fn found(&self) -> Vec<(HumanoidBone, usize)> {
        HumanoidBone::ALL.iter().filter_map(|&b| self.get(b).map(|j| (b, j))).collect()
    }
    /// The bones not found.
    pub fn missing(&self) -> Vec<HumanoidBone> {
        HumanoidBone::ALL.iter().copied().filter(|&b| self.get(b).is_none()).collect()
    }
}

/// Finds the canonical humanoid bones of `skeleton` by name (see the module docs).
pub fn classify_humanoid<M: MathBackend>(skeleton: &Skeleton<M>) -> HumanoidRig {
    let depth = |j: usize| skeleton.depth(j);
    let mut rig = HumanoidRig::default();
    let mut spines = Vec::new();
    let mut candidates: Vec<(HumanoidBone, usize)> = Vec::new();
    for (j, name) in skeleton.joint_names().iter().enumerate() {
        match classify_name(name) {
            Some((Part::Spine, _)) => spines.push(j),
            Some((Part::Hips, _)) => candidates.push((Hips, j)),
            Some((Part::Neck, _)) => candidates.push((Neck, j)),
            Some((Part::Head, _)) => candidates.push((Head, j)),
            Some((part, Some(side))) => candidates.push((sided_bone(part, side), j)),
            _ => {}
        }
    }
    spines.sort_by_key(|&j| (depth(j), j));
    let last = spines.len().saturating_sub(1);
    for (i, &j) in spines.iter().enumerate() {
        let bone = match (i, spines.len()) {
            (0, _) => Some(Spine),
            (_, 2) => Some(Chest),
            (1, _) => Some(Spine1),
            (i, _) if i == last => Some(Chest),
            _ => None,
        };
        match bone {
            Some(b) => rig.bones[b.index()] = Some(j),
            None => rig.extra.push((Spine1, j)),
        }
    }
    candidates.sort_by_key(|&(b, j)| (b, depth(j), j));
    for (bone, j) in candidates {
        if rig.bones[bone.index()].is_none() {
            rig.bones[bone.index()] = Some(j);
        } else {
            rig.extra.push((bone, j));
        }
    }
    // Joint-named limbs (mocap's `LeftCollar` → `LeftShoulder` → `LeftElbow`,
    // `LHipJoint` → `LeftHip` → `LeftKnee`): the bone above the elbow or knee
    // is its parent, when the parent's name denotes that bone or the one above.
    for (lower, upper, above) in [(LeftLowerArm, LeftUpperArm, LeftShoulder), (RightLowerArm, RightUpperArm, RightShoulder), (LeftLowerLeg, LeftUpperLeg, LeftUpperLeg), (RightLowerLeg, RightUpperLeg, RightUpperLeg)] {
        let Some(parent) = rig.get(lower).and_then(|j| skeleton.parent(j)) else { continue };
        if rig.get(upper) == Some(parent) {
            continue;
        }
        let Some(k) = rig.extra.iter().position(|&(b, j)| j == parent && (b == upper || b == above)) else { continue };
        rig.extra.remove(k);
        if let Some(previous) = rig.bones[upper.index()] {
            rig.extra.push((upper, previous));
        }
        rig.bones[upper.index()] = Some(parent);
    }
    // The hips are the joint the legs hang from: the upper legs' common
    // ancestor, when it is not another bone (RobotExpressive's legs hang from
    // `Body`, the parent of its `Hips`, which carries only the spine).
    if let (Some(l), Some(r)) = (rig.get(LeftUpperLeg), rig.get(RightUpperLeg)) {
        let mut a = skeleton.parent(l);
        while let Some(x) = a {
            if skeleton.is_descendant_of(r, x) {
                break;
            }
            a = skeleton.parent(x);
        }
        let named = rig.get(Hips);
        if let Some(h) = a.filter(|&h| named != Some(h) && !rig.bones.contains(&Some(h))) {
            if let Some(named) = named {
                rig.extra.push((Hips, named));
            }
            rig.bones[Hips.index()] = Some(h);
            rig.hips_from_structure = true;
        }
    }
    rig
}

/// One canonical bone both skeletons have.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HumanoidMatch {
    /// The bone.
    pub bone: HumanoidBone,
    /// The source joint's name.
    pub source: String,
    /// The target joint's name.
    pub target: String,
}

/// What [`humanoid`] matched and what it did not.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct HumanoidReport {
    /// The pairs made, in [`HumanoidBone::ALL`] order.
    pub matched: Vec<HumanoidMatch>,
    /// Canonical bones the source lacks (the target has them or not).
    pub missing_in_source: Vec<HumanoidBone>,
    /// Canonical bones the target lacks.
    pub missing_in_target: Vec<HumanoidBone>,
    /// Source joints in no pair, in joint order.
    pub unmatched_source: Vec<String>,
    /// Target joints in no pair (they keep their rest pose), in joint order.
    pub unmatched_target: Vec<String>,
}

impl core::fmt::Display for HumanoidReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        writeln!(f, "{} humanoid bones matched:", self.matched.len())?;
        for m in &self.matched {
            writeln!(f, "  {:?}: {} -> {}", m.bone, m.source, m.target)?;
        }
        writeln!(f, "missing in source: {:?}", self.missing_in_source)?;
        writeln!(f, "missing in target: {:?}", self.missing_in_target)?;
        writeln!(f, "unmatched source joints: {}", self.unmatched_source.join(", "))?;
        write!(f, "unmatched target joints: {}", self.unmatched_target.join(", "))
    }
}

/// Pairs the canonical humanoid bones `source` and `target` both have (see
/// the module docs for the name rules) into a [`RawRetargetMap`] with the
/// target hips set, and reports what matched. Add pairs or enable
/// `match_names` on the result for other joints (fingers, props).
pub fn humanoid<M: MathBackend>(source: &Skeleton<M>, target: &Skeleton<M>) -> (RawRetargetMap, HumanoidReport) {
    let (a, b) = (classify_humanoid(source), classify_humanoid(target));
    let mut map = RawRetargetMap::new();
    let mut report = HumanoidReport::default();
    for bone in HumanoidBone::ALL {
        match (a.get(bone), b.get(bone)) {
            (Some(s), Some(t)) => {
                let (s, t) = (source.joint_names()[s].clone(), target.joint_names()[t].clone());
                if bone == Hips {
                    map.hips = Some(t.clone());
                }
                map.pairs.push((s.clone(), t.clone()));
                report.matched.push(HumanoidMatch { bone, source: s, target: t });
            }
            (s, t) => {
                if s.is_none() {
                    report.missing_in_source.push(bone);
                }
                if t.is_none() {
                    report.missing_in_target.push(bone);
                }
            }
        }
    }
    let unmatched = |skeleton: &Skeleton<M>, side: fn(&HumanoidMatch) -> &String| {
        skeleton.joint_names().iter().filter(|n| !report.matched.iter().any(|m| side(m) == *n)).cloned().collect::<Vec<_>>()
    };
    report.unmatched_source = unmatched(source, |m| &m.source);
    report.unmatched_target = unmatched(target, |m| &m.target);
    (map, report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_of_common_rigs() {
        type Expected = Option<(Part, Option<Side>)>;
        let cases: &[(&str, Expected)] = &[
            ("mixamorig:LeftUpLeg", Some((Part::UpperLeg, Some(Side::Left)))),
            ("mixamorig1:RightForeArm", Some((Part::LowerArm, Some(Side::Right)))),
            ("thigh_l", Some((Part::UpperLeg, Some(Side::Left)))),
            ("DEF-thigh.L", Some((Part::UpperLeg, Some(Side::Left)))),
            ("UpperLegL", Some((Part::UpperLeg, Some(Side::Left)))),
            ("Bip01 R Calf", Some((Part::LowerLeg, Some(Side::Right)))),
            ("Bip01 Pelvis", Some((Part::Hips, None))),
            ("spine_03", Some((Part::Spine, None))),
            ("LeftToeBase", Some((Part::Toes, Some(Side::Left)))),
            ("CC_Base_L_Thigh", Some((Part::UpperLeg, Some(Side::Left)))),
            ("LeftToe_End", None),
            ("HeadTop_End", None),
            ("Foot.L_end", None),
            ("IKLegPole.L", None),
            ("Palm2.L", None),
            ("leg_joint_L_1", None),
            ("upperarm_twist_01_l", None),
            ("thigh", None),
            ("Hips.L", None),
            // CMU / 3ds Max mocap names.
            ("LeftHip", Some((Part::UpperLeg, Some(Side::Left)))),
            ("RHipJoint", Some((Part::UpperLeg, Some(Side::Right)))),
            ("LeftKnee", Some((Part::LowerLeg, Some(Side::Left)))),
            ("RightAnkle", Some((Part::Foot, Some(Side::Right)))),
            ("LeftCollar", Some((Part::Shoulder, Some(Side::Left)))),
            ("RightElbow", Some((Part::LowerArm, Some(Side::Right)))),
            ("LeftWrist", Some((Part::Hand, Some(Side::Left)))),
            ("lowerback", Some((Part::Spine, None))),
            ("lowerneck", Some((Part::Neck, None))),
            ("Chest2", Some((Part::Spine, None))),
            ("Lefthand", Some((Part::Hand, Some(Side::Left)))),
            ("rightfoot", Some((Part::Foot, Some(Side::Right)))),
        ];
        for (name, expected) in cases {
            assert_eq!(classify_name(name), *expected, "{name}: words {:?}", words(name));
        }
    }
}
