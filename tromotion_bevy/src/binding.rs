//! Binding characters: once a character's glTF scene, TroMotion import and
//! state machine are loaded, its skeleton joints are matched to the spawned
//! joint entities (by name, walking the hierarchy so duplicate names in other
//! branches cannot be confused) and its state machine is compiled for the
//! skeleton — once per (machine, glTF, skin), shared by every character.

use crate::animator::{JointOf, Pending, Socket, TroMotionAnimator};
use crate::assets::{StateMachineAsset, TroMotionGltf};
use crate::events::StateMachineErrorMessage as ErrorMessage;
use crate::runtime::{SkinMesh, TroMotionRuntime};
use bevy::asset::{AssetId, Assets};
use bevy::ecs::prelude::*;
use bevy::log::{error, warn};
use bevy::math::Mat4;
use bevy::ecs::lifecycle::{Add, Discard, Insert, Remove};
use bevy::prelude::{ChildOf, Children, Name};
use std::collections::{HashMap, VecDeque};
use std::sync::Arc;
use tromotion_core::character::{CharacterRuntime, SkinningOutput};
use tromotion_core::compress::CompressionSettings;
use tromotion_core::state_machine::StateMachine;

/// (machine, glTF, skin, retarget source glTF and skin).
pub type MachineKey = (AssetId<StateMachineAsset>, AssetId<TroMotionGltf>, usize, Option<(AssetId<TroMotionGltf>, usize, bool)>);

/// Compiled state machines, shared by every character with the same
/// (machine, glTF, skin, retarget source).
#[derive(Resource, Default)]
pub struct MachineCache {
    pub(crate) machines: HashMap<MachineKey, Result<Arc<StateMachine>, String>>,
    /// With `Some`, the clips of every machine compiled from now on are
    /// compressed in the background ([`StateMachine::compress_clips_with_shells`],
    /// shells at each joint's farthest skinned vertex; see
    /// [`crate::compression`]): set by [`crate::TroMotionPlugin::compressed_clips`].
    pub compression: Option<CompressionSettings>,
    /// Machines whose clips are being compressed.
    pub(crate) compressing: HashMap<MachineKey, crate::compression::Compressing>,
}

impl MachineCache {
    /// True while a compression, finished or running, has not been
    /// collected yet ([`crate::compression::finish_clip_compression`]
    /// collects them the frame after they finish).
    pub fn compression_pending(&self) -> bool {
        !self.compressing.is_empty()
    }
    /// True while some machine's clips are still being compressed on the
    /// async compute pool (its characters play the exact clips until the
    /// frame after it finishes). For tools and tests that wait for it.
    pub fn compression_running(&self) -> bool {
        self.compressing.values().any(|c| !c.task.is_finished())
    }
    /// Forgets every compiled version of `machine` (it was edited).
    pub(crate) fn forget(&mut self, machine: AssetId<StateMachineAsset>) {
        self.machines.retain(|k, _| k.0 != machine);
        self.compressing.retain(|k, _| k.0 != machine);
    }
    /// Forgets every machine compiled for `gltf` (it was reloaded).
    pub(crate) fn forget_gltf(&mut self, gltf: AssetId<TroMotionGltf>) {
        self.machines.retain(|k, _| k.1 != gltf && k.3.is_none_or(|s| s.0 != gltf));
        self.compressing.retain(|k, _| k.1 != gltf && k.3.is_none_or(|s| s.0 != gltf));
    }
    /// Compiles (or reuses) the machine for a skin.
    pub(crate) fn get(
        &mut self,
        machine_id: AssetId<StateMachineAsset>,
        machine: &StateMachineAsset,
        gltf_id: AssetId<TroMotionGltf>,
        gltf: &TroMotionGltf,
        skin: usize,
        source: Option<(AssetId<TroMotionGltf>, &TroMotionGltf, usize, bool)>,
    ) -> Result<Arc<StateMachine>, String> {
        let key = (machine_id, gltf_id, skin, source.map(|(id, _, s, align)| (id, s, align)));
        if let Some(known) = self.machines.get(&key) {
            // Failures are cached too, so a broken machine is not recompiled every frame.
            return known.clone();
        }
        let compiled = compile_machine(machine, gltf, skin, source);
        if let (Ok(exact), Some(settings)) = (&compiled, self.compression) {
            // Shells at the farthest skinned vertex, so the bound holds on the mesh.
            match tromotion_core::gltf::shell_distances(&gltf.import, skin, settings.shell_distance_m) {
                Ok(shells) => {
                    let skeleton = gltf.skeletons[skin].clone();
                    self.compressing.insert(key, crate::compression::start(exact.clone(), skeleton, shells, settings, machine.path.clone()));
                }
                Err(e) => warn!("{}: clips not compressed: {e}", machine.path),
            }
        }
        self.machines.insert(key, compiled.clone());
        compiled
    }
}

/// Compiles `machine` for `gltf`'s skin `skin` on exact clips (retargeted
/// from `source` when given), logging its warnings.
fn compile_machine(
    machine: &StateMachineAsset,
    gltf: &TroMotionGltf,
    skin: usize,
    source: Option<(AssetId<TroMotionGltf>, &TroMotionGltf, usize, bool)>,
) -> Result<Arc<StateMachine>, String> {
    let skeleton = gltf.skeletons.get(skin).ok_or_else(|| format!("the glTF has {} skins; skin {skin} does not exist", gltf.skeletons.len()))?;
    let databases: Vec<(&str, Arc<tromotion_core::motion_matching::MotionDatabase>)> = machine.databases.iter().map(|(n, d)| (n.as_str(), d.clone())).collect();
    let own = &gltf.clips[skin];
    let with_extra: Vec<tromotion_core::Clip>;
    let clips = if machine.extra_clips.is_empty() {
        &own[..]
    } else {
        with_extra = own.iter().chain(machine.extra_clips.iter().filter(|c| own.iter().all(|o| o.name() != c.name()))).cloned().collect();
        with_extra.as_slice()
    };
    let compiled = match source {
        None => StateMachine::with_databases((*machine.definition).clone(), skeleton, clips, &databases),
        Some((_, source, source_skin, align)) => {
            let from = source.skeletons.get(source_skin).ok_or_else(|| format!("retarget source: the glTF has {} skins; skin {source_skin} does not exist", source.skeletons.len()))?;
            let retargeted = tromotion_core::retarget::retarget_machine(&machine.definition, from, &source.clips[source_skin], skeleton, align).map_err(|e| e.to_string())?;
            if !retargeted.report.unmatched_target.is_empty() {
                bevy::log::info!("retargeting: {} target joints keep their rest pose: {}", retargeted.report.unmatched_target.len(), retargeted.report.unmatched_target.join(", "));
            }
            StateMachine::with_databases(retargeted.definition, skeleton, &retargeted.clips, &databases)
        }
    }
    .map_err(|e| format!("{}: {e}", machine.path))?;
    for w in compiled.warnings() {
        warn!("{}: {w}", machine.path);
    }
    Ok(Arc::new(compiled))
}

/// Names Bevy gives glTF node `index` (its own name, or `GltfNode{index}`).
fn bevy_names(import: &tromotion_core::gltf::GltfImport, node: usize) -> [String; 2] {
    let ours = import.nodes[node].name.clone();
    let unnamed = format!("node_{node}");
    if ours == unnamed {
        [format!("GltfNode{node}"), ours]
    } else {
        [ours.clone(), ours]
    }
}

/// Finds the joint entities of `skin` below `root`, parents first.
fn find_joints(
    root: Entity,
    gltf: &TroMotionGltf,
    skin: usize,
    names: &Query<&Name>,
    children: &Query<&Children>,
) -> Result<Vec<Entity>, String> {
    let imported = &gltf.import.skeletons[skin];
    let skeleton = &imported.skeleton;
    let mut found: Vec<Entity> = Vec::with_capacity(skeleton.joint_count());
    let matches = |e: Entity, wanted: &[String; 2]| names.get(e).is_ok_and(|n| n.as_str() == wanted[0] || n.as_str() == wanted[1]);
    for j in 0..skeleton.joint_count() {
        let wanted = bevy_names(&gltf.import, imported.joint_nodes[j]);
        let entity = match skeleton.parent(j) {
            Some(p) => children.get(found[p]).ok().and_then(|c| c.iter().find(|&e| matches(e, &wanted))),
            None => {
                // Breadth-first below the character: the shallowest match.
                let mut queue = VecDeque::from([root]);
                let mut hit = None;
                while let Some(e) = queue.pop_front() {
                    if e != root && matches(e, &wanted) {
                        hit = Some(e);
                        break;
                    }
                    if let Ok(c) = children.get(e) {
                        queue.extend(c.iter());
                    }
                }
                hit
            }
        };
        match entity {
            Some(e) => found.push(e),
            None => return Err(format!("joint '{}' (glTF node {}) has no entity below the character", wanted[0], imported.joint_nodes[j])),
        }
    }
    Ok(found)
}

/// Binds characters whose assets are loaded and whose scene has spawned,
/// and rebinds characters whose scene respawned. A bound character costs
/// nothing here: only characters without a runtime, or whose children
/// changed ([`RespawnCheck`], filled by observers), are visited.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn bind_characters(
    mut commands: Commands,
    mut unbound: Query<(Entity, &mut TroMotionAnimator), Without<TroMotionRuntime>>,
    mut respawn: ResMut<RespawnCheck>,
    runtimes: Query<&TroMotionRuntime>,
    gltfs: Res<Assets<TroMotionGltf>>,
    machines: Res<Assets<StateMachineAsset>>,
    mut cache: ResMut<MachineCache>,
    names: Query<&Name>,
    children: Query<&Children>,
    sockets: Query<(), With<Socket>>,
    skinned: Query<&bevy::mesh::skinning::SkinnedMesh>,
    skinned_marker: Query<(), With<bevy::mesh::skinning::SkinnedMesh>>,
    bindposes: Res<Assets<bevy::mesh::skinning::SkinnedMeshInverseBindposes>>,
    morph_weights: Query<(), With<bevy::mesh::morph::MorphWeights>>,
    mut errors: MessageWriter<ErrorMessage>,
) {
    // The scene was respawned (e.g. its glTF was reloaded): bind again.
    respawn.0.sort_unstable();
    respawn.0.dedup();
    for entity in respawn.0.drain(..) {
        let Ok(runtime) = runtimes.get(entity) else { continue };
        if runtime.joints.first().is_some_and(|&j| names.get(j).is_err()) {
            bevy::log::info!("character {entity}: joint entities are gone; binding again");
            commands.entity(entity).remove::<TroMotionRuntime>();
        }
    }
    for (entity, mut animator) in &mut unbound {
        let (Some(gltf), Some(machine_asset)) = (gltfs.get(&animator.gltf), machines.get(&animator.machine)) else { continue };
        let source = match &animator.retarget_from {
            None => None,
            Some(r) => match gltfs.get(&r.gltf) {
                Some(g) => Some((r.gltf.id(), g, r.skeleton, r.align_bone_directions)),
                None => continue, // wait for the source glTF
            },
        };
        // Wait for the scene to spawn below the character.
        if children.get(entity).is_err() {
            continue;
        }
        let skin = animator.skeleton;
        let fail = |animator: &mut Mut<TroMotionAnimator>, errors: &mut MessageWriter<ErrorMessage>, message: String| {
            if animator.error.as_deref() != Some(message.as_str()) {
                error!("character {entity}: {message}");
                errors.write(ErrorMessage { entity: Some(entity), path: machine_asset.path.clone(), message: message.clone() });
                animator.error = Some(message);
            }
        };
        if skin >= gltf.skeletons.len() {
            fail(&mut animator, &mut errors, format!("the glTF has {} skins; skin {skin} does not exist", gltf.skeletons.len()));
            continue;
        }
        let joints = match find_joints(entity, gltf, skin, &names, &children) {
            Ok(j) => j,
            Err(e) => {
                // The scene may still be spawning; keep the reason for `error()`.
                if animator.error.as_deref() != Some(e.as_str()) {
                    animator.error = Some(e);
                }
                continue;
            }
        };
        let machine = match cache.get(animator.machine.id(), machine_asset, animator.gltf.id(), gltf, skin, source) {
            Ok(m) => m,
            Err(e) => {
                fail(&mut animator, &mut errors, e);
                continue;
            }
        };
        let skeleton = gltf.skeletons[skin].clone();
        // No skinning-matrix buffer in the core: `writeback::world_skinning`
        // makes its rows from the model matrices and inverse binds at once.
        let mut character = CharacterRuntime::with_state_machine(skeleton.clone(), machine.clone()).with_skinning(SkinningOutput::None);
        // Changes queued before binding, checked now.
        if let Some((machine, instance)) = character.state_machine_mut() {
            for change in std::mem::take(&mut animator.pending) {
                let result = match change {
                    Pending::Named(name, value) => machine.check_value(&name, value).and_then(|id| instance.set_by_id(id, value)),
                    Pending::Id(id, value) => instance.set_by_id(id, value),
                };
                if let Err(e) = result {
                    warn!("character {entity}: {e}");
                }
            }
        }
        // Joints that are animated nodes of their own (props, cameras): no
        // skin joint and no ancestor of one. Their Transforms are always written.
        let mut props = vec![true; skeleton.joint_count()];
        for &j in &gltf.import.skeletons[skin].skin_joints {
            let mut k = Some(j as usize);
            while let Some(i) = k {
                if !props[i] {
                    break;
                }
                props[i] = false;
                k = skeleton.parent(i);
            }
        }
        let (socket, socket_list) = socket_joints(&skeleton, &joints, &props, &children, &sockets, &skinned_marker);
        let mut meshes = Vec::new();
        let mut queue = VecDeque::from([entity]);
        while let Some(e) = queue.pop_front() {
            if let Ok(mesh) = skinned.get(e) {
                // Ours when every skin joint is one of our joints.
                let map: Option<Vec<u16>> = mesh.joints.iter().map(|j| joints.iter().position(|x| x == j).map(|i| i as u16)).collect();
                // Bevy skins with the mesh's own inverse binds: keep them
                // when they are not the skeleton's.
                let ours = skeleton.inverse_bind_matrices();
                let inverse_binds = map.as_ref().and_then(|map| {
                    bindposes.get(&mesh.inverse_bindposes).and_then(|own| {
                        let differs = own.len() != map.len() || own.iter().zip(map).any(|(m, &j)| !m.abs_diff_eq(ours[j as usize], 1e-5));
                        differs.then(|| (0..map.len()).map(|k| own.get(k).copied().unwrap_or(Mat4::IDENTITY)).collect())
                    })
                });
                meshes.push(SkinMesh { entity: e, joints: map, inverse_binds, dynamic_bounds: false });
            }
            if let Ok(c) = children.get(e) {
                queue.extend(c.iter());
            }
        }
        for (j, &e) in joints.iter().enumerate() {
            commands.entity(e).insert(JointOf { character: entity, joint: j as u16 });
            #[cfg(feature = "bevy_animation")]
            commands.entity(e).remove::<bevy::animation::AnimatedBy>();
        }
        // Mesh nodes with morph targets whose curves the machine's clips have.
        let mut morphs = Vec::new();
        for node in &gltf.import.morph_nodes {
            let curves: Vec<_> = node.targets.iter().map(|t| machine.bind_curve(&tromotion_core::morph_curve_name(&node.name, t))).collect();
            if curves.iter().all(Option::is_none) {
                continue;
            }
            let wanted = bevy_names(&gltf.import, node.node);
            let mut queue = VecDeque::from([entity]);
            while let Some(e) = queue.pop_front() {
                if morph_weights.contains(e) && names.get(e).is_ok_and(|n| wanted.iter().any(|w| w == n.as_str())) {
                    // The nearest joint above the mesh node (its own, for a joint).
                    let nodes = &gltf.import.skeletons[skin].joint_nodes;
                    let mut at = Some(node.node);
                    let mut joint = None;
                    while let Some(n) = at {
                        if let Some(j) = nodes.iter().position(|&x| x == n) {
                            joint = Some(j);
                            break;
                        }
                        at = gltf.import.nodes[n].parent;
                    }
                    morphs.push(crate::morph::MorphBinding { entity: e, values: vec![f32::NAN; curves.len()], changed: false, curves: curves.clone(), defaults: node.default_weights.clone(), joint });
                    break;
                }
                if let Ok(c) = children.get(e) {
                    queue.extend(c.iter());
                }
            }
        }
        if morphs.is_empty() {
            commands.entity(entity).remove::<crate::morph::WriteMorphWeights>();
        } else {
            commands.entity(entity).insert(crate::morph::WriteMorphWeights);
        }
        animator.compiled = Some(machine);
        if animator.error.is_some() {
            animator.error = None;
        }
        commands.entity(entity).insert(TroMotionRuntime { character, joints, socket, sockets: socket_list, meshes, updated: false, socket_generation: 0, shape: None, root_position: None, morphs, props, frame_cost_seconds: 0.0 });
    }
}

/// Skinned meshes and nodes that hold only skinned meshes: they ignore their
/// own transform (the skin matrices place them), so a joint above them needs
/// no socket treatment.
pub(crate) fn mesh_only(e: Entity, children: &Query<&Children>, skinned: &Query<(), With<bevy::mesh::skinning::SkinnedMesh>>) -> bool {
    skinned.contains(e) || children.get(e).is_ok_and(|c| !c.is_empty() && c.iter().all(|k| skinned.contains(k)))
}

/// Joints with non-joint children (other than skinned meshes, see
/// [`mesh_only`]) or a [`Socket`] marker, plus their ancestors (whose
/// `Transform`s the sockets' propagation needs), parents first.
pub(crate) fn socket_joints(
    skeleton: &tromotion_core::Skeleton,
    joints: &[Entity],
    props: &[bool],
    children: &Query<&Children>,
    sockets: &Query<(), With<Socket>>,
    skinned: &Query<(), With<bevy::mesh::skinning::SkinnedMesh>>,
) -> (Vec<bool>, Vec<u16>) {
    let mut keep = vec![false; joints.len()];
    for (j, &e) in joints.iter().enumerate() {
        if props.get(j).copied().unwrap_or(false) || sockets.contains(e) || children.get(e).is_ok_and(|c| c.iter().any(|child| !joints.contains(&child) && !mesh_only(child, children, skinned))) {
            let mut k = Some(j);
            while let Some(i) = k {
                if keep[i] {
                    break;
                }
                keep[i] = true;
                k = skeleton.parent(i);
            }
        }
    }
    let list = keep.iter().enumerate().filter(|(_, &k)| k).map(|(j, _)| j as u16).collect();
    (keep, list)
}

/// Characters whose sockets must be re-detected: something was parented to
/// or removed from one of their joints, or a joint got a [`Socket`] marker.
/// Filled by observers, so there is no per-frame scan of joint entities.
#[derive(Resource, Default)]
pub struct SocketRefresh(Vec<Entity>);

impl SocketRefresh {
    /// Run condition: some character's sockets must be re-detected.
    pub fn pending(refresh: Res<SocketRefresh>) -> bool {
        !refresh.0.is_empty()
    }
}

/// Bound characters whose children changed (their scene may have been
/// respawned, e.g. after a glTF reload): [`bind_characters`] checks them.
/// Filled by observers, so a bound crowd is never scanned for it.
#[derive(Resource, Default)]
pub struct RespawnCheck(Vec<Entity>);

/// Run condition of [`bind_characters`]: a character waits for binding, or
/// a bound character's children changed ([`RespawnCheck`]). Neither visits
/// bound characters (the first is an archetype test, the second a list).
pub fn binding_needed(unbound: Query<(), (With<TroMotionAnimator>, Without<TroMotionRuntime>)>, respawn: Res<RespawnCheck>) -> bool {
    !respawn.0.is_empty() || !unbound.is_empty()
}

fn parent_changed(child: Entity, parents: &Query<&ChildOf>, joints: &Query<&JointOf>, characters: &Query<(), With<TroMotionRuntime>>, refresh: &mut SocketRefresh, respawn: &mut RespawnCheck) {
    let Ok(parent) = parents.get(child).map(ChildOf::parent) else { return };
    if let Ok(j) = joints.get(parent) {
        refresh.0.push(j.character);
    }
    if characters.contains(parent) {
        respawn.0.push(parent);
    }
}

/// A child was parented to an entity (maybe a joint, or a bound character:
/// its scene respawning).
pub fn child_attached(event: On<Insert, ChildOf>, parents: Query<&ChildOf>, joints: Query<&JointOf>, characters: Query<(), With<TroMotionRuntime>>, mut refresh: ResMut<SocketRefresh>, mut respawn: ResMut<RespawnCheck>) {
    parent_changed(event.entity, &parents, &joints, &characters, &mut refresh, &mut respawn);
}

/// A child is leaving its parent (maybe a joint, or a bound character); it
/// still has its `ChildOf`.
pub fn child_detached(event: On<Discard, ChildOf>, parents: Query<&ChildOf>, joints: Query<&JointOf>, characters: Query<(), With<TroMotionRuntime>>, mut refresh: ResMut<SocketRefresh>, mut respawn: ResMut<RespawnCheck>) {
    parent_changed(event.entity, &parents, &joints, &characters, &mut refresh, &mut respawn);
}

/// A joint was marked as a socket.
pub fn socket_marked(event: On<Add, Socket>, joints: Query<&JointOf>, mut refresh: ResMut<SocketRefresh>) {
    if let Ok(j) = joints.get(event.entity) {
        refresh.0.push(j.character);
    }
}

/// A joint's socket marker was removed.
pub fn socket_unmarked(event: On<Remove, Socket>, joints: Query<&JointOf>, mut refresh: ResMut<SocketRefresh>) {
    if let Ok(j) = joints.get(event.entity) {
        refresh.0.push(j.character);
    }
}

/// Re-detects the sockets of the characters the observers flagged.
pub fn refresh_sockets(
    mut refresh: ResMut<SocketRefresh>,
    mut runtimes: Query<&mut TroMotionRuntime>,
    children: Query<&Children>,
    sockets: Query<(), With<Socket>>,
    skinned: Query<(), With<bevy::mesh::skinning::SkinnedMesh>>,
) {
    if refresh.0.is_empty() {
        return;
    }
    refresh.0.sort_unstable();
    refresh.0.dedup();
    for character in refresh.0.drain(..) {
        if let Ok(mut runtime) = runtimes.get_mut(character) {
            let (socket, list) = socket_joints(runtime.character.skeleton(), &runtime.joints, &runtime.props, &children, &sockets, &skinned);
            if runtime.sockets != list {
                runtime.socket = socket;
                runtime.sockets = list;
                runtime.socket_generation = runtime.socket_generation.wrapping_add(1);
            }
        }
    }
}

/// An animator removed from a character takes its runtime with it.
pub fn unbind_on_removal(event: On<Remove, TroMotionAnimator>, runtimes: Query<(), With<TroMotionRuntime>>, mut commands: Commands) {
    if runtimes.contains(event.entity) {
        commands.entity(event.entity).try_remove::<TroMotionRuntime>();
    }
}
