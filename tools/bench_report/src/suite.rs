//! What the TroMotion bench suite's groups mean: which are per joint, which
//! per vertex, per character, and the crowd groups.

use crate::criterion::Bench;

/// Groups whose throughput is the rig's joint count and whose id is the rig
/// name, in the order they appear in plots and tables.
pub const PER_JOINT_GROUPS: &[&str] = &[
    "sample_forward",
    "sample_reverse",
    "sample_seek",
    "blend_2",
    "blend_4",
    "additive",
    "masked_layer",
    "local_to_model",
    "skinning_matrices",
    "character_frame",
];

/// Per-vertex group (throughput = vertices, id = rig name).
pub const CPU_SKINNING: &str = "cpu_skinning";
/// Per-character group (ids like `update/1`, throughput = characters).
pub const STATE_MACHINE: &str = "state_machine";
/// Crowd groups (id = character count, throughput = total joints).
pub const CROWD_GROUPS: &[&str] = &["crowd_single_thread", "crowd_all_cores"];

/// Whether the tables and plots know what `group` measures.
pub fn is_known(group: &str) -> bool {
    PER_JOINT_GROUPS.contains(&group)
        || CROWD_GROUPS.contains(&group)
        || group == CPU_SKINNING
        || group == STATE_MACHINE
}

/// A rig (skeleton) that appears in the per-joint groups.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rig {
    /// Rig name, the benchmark id (`demo`, `Fox`, `gen256`...).
    pub name: String,
    /// Joints in its skeleton.
    pub joints: u64,
}

/// The rigs of the per-joint groups, sorted by joint count then name. A rig's
/// joint count is the throughput of its `local_to_model` entry, or of the
/// first per-joint group that has it.
pub fn rigs(benches: &[Bench]) -> Vec<Rig> {
    let mut rigs: Vec<Rig> = Vec::new();
    let per_joint = benches
        .iter()
        .filter(|b| PER_JOINT_GROUPS.contains(&b.group.as_str()));
    // local_to_model first so that its joint counts win.
    let (ltm, rest): (Vec<&Bench>, Vec<&Bench>) =
        per_joint.partition(|b| b.group == "local_to_model");
    for b in ltm.into_iter().chain(rest) {
        if let Some(joints) = b.elements() {
            if !rigs.iter().any(|r| r.name == b.id) {
                rigs.push(Rig {
                    name: b.id.clone(),
                    joints,
                });
            }
        }
    }
    rigs.sort_by(|a, b| (a.joints, &a.name).cmp(&(b.joints, &b.name)));
    rigs
}

/// The joint count of rig `name`, if it is in `rigs`.
pub fn joints_of(rigs: &[Rig], name: &str) -> Option<u64> {
    rigs.iter().find(|r| r.name == name).map(|r| r.joints)
}

/// The benchmarks of `group`.
pub fn in_group<'a>(benches: &'a [Bench], group: &'a str) -> impl Iterator<Item = &'a Bench> + 'a {
    benches.iter().filter(move |b| b.group == group)
}

/// The groups present in `benches`, in first-seen (sorted) order.
pub fn groups(benches: &[Bench]) -> Vec<&str> {
    let mut groups: Vec<&str> = Vec::new();
    for b in benches {
        if !groups.contains(&b.group.as_str()) {
            groups.push(&b.group);
        }
    }
    groups
}

/// One crowd measurement: `characters` characters per frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrowdPoint {
    /// Characters animated per frame (the benchmark id).
    pub characters: u64,
    /// Milliseconds per frame (mean).
    pub ms_per_frame: f64,
    /// Nanoseconds per joint (mean / total joints), if the throughput is set.
    pub ns_per_joint: Option<f64>,
}

/// The points of a crowd group, sorted by character count. Ids that are not a
/// number (or end in one, like `frame/100`) are skipped.
pub fn crowd_points(benches: &[Bench], group: &str) -> Vec<CrowdPoint> {
    let mut points: Vec<CrowdPoint> = in_group(benches, group)
        .filter_map(|b| {
            let characters = b.value.rsplit('/').next()?.parse().ok()?;
            Some(CrowdPoint {
                characters,
                ms_per_frame: b.mean_ns / 1e6,
                ns_per_joint: b.ns_per_element(),
            })
        })
        .collect();
    points.sort_by_key(|p| p.characters);
    points
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::criterion::Throughput;

    fn bench(group: &str, id: &str, elements: u64, mean_ns: f64) -> Bench {
        Bench {
            group: group.into(),
            function: None,
            value: id.into(),
            id: id.into(),
            throughput: Some(Throughput::Elements(elements)),
            mean_ns,
            median_ns: mean_ns,
            modified: None,
        }
    }

    #[test]
    fn rigs_prefer_local_to_model_and_sort_by_joints() {
        let benches = [
            bench("blend_2", "Fox", 99, 1.0),
            bench("local_to_model", "Fox", 24, 1.0),
            bench("sample_forward", "gen64", 64, 1.0),
            bench("local_to_model", "demo", 23, 1.0),
            bench("crowd_all_cores", "100", 2300, 4e6),
        ];
        let rigs = rigs(&benches);
        let names: Vec<(&str, u64)> = rigs.iter().map(|r| (r.name.as_str(), r.joints)).collect();
        assert_eq!(names, [("demo", 23), ("Fox", 24), ("gen64", 64)]);
        let crowd = crowd_points(&benches, "crowd_all_cores");
        assert_eq!(crowd[0].characters, 100);
        assert!((crowd[0].ms_per_frame - 4.0).abs() < 1e-12);
    }
}
