//! IK post-process for characters: a [`TroMotionIk`] component names an IK
//! rig (a `.ik.ron` asset, hot-reloaded, or a [`RawIkRig`] built in code);
//! it is bound to the character's skeleton when the character binds and runs
//! every frame inside the parallel character update, after the state machine
//! and before skinning: foot placement on the ground a [`GroundQuery`]
//! reports, then the rig's other chains ([`LookAtTarget`] drives its look-at
//! chain, [`TroMotionIk::set_target`] any chain).
//!
//! World to model space: the stage needs the character's world matrix before
//! transform propagation has run for this frame. It uses the character's
//! `Transform` as it is after gameplay systems ran, with this frame's root
//! motion applied the way [`RootMotionTarget::Transform`] will apply it, under
//! the parent's `GlobalTransform` of the previous frame. So an unparented
//! character (or one under a parent that did not move this frame) is exact; a
//! character under a moving parent, a [`LookAt::Entity`] target and a
//! character moved after `TroMotionSystems::Update` (a physics controller
//! with [`RootMotionTarget::Report`]) are one frame behind.

use crate::animator::TroMotionAnimator;
use crate::runtime::TroMotionRuntime;
use bevy::asset::io::Reader;
use bevy::asset::{Asset, AssetEvent, AssetId, AssetLoadFailedEvent, AssetLoader, Assets, Handle, LoadContext};
use bevy::ecs::prelude::*;
use bevy::log::{error, info};
use bevy::math::Vec3;
use bevy::reflect::TypePath;
use std::collections::HashMap;
use std::sync::Arc;
use tromotion_core::character::CharacterIk;
use tromotion_core::ik::rig::{IkChainId, IkRig, IkTargets, RawIkRig};
use tromotion_core::state_machine::RonError;
use tromotion_core::Skeleton;

pub use tromotion_core::character::FootStatus;
pub use tromotion_core::ground::{FlatGround, GroundQuery, HeightfieldGround};

/// The ground every character with foot placement uses (unless its
/// [`TroMotionIk::ground`] overrides it). Without this resource and without
/// a per-character ground, foot placement does nothing.
#[derive(Resource, Clone)]
pub struct TroMotionGround(pub Arc<dyn GroundQuery>);

impl TroMotionGround {
    /// Wraps a ground query.
    pub fn new(ground: impl GroundQuery) -> Self {
        Self(Arc::new(ground))
    }
}

// ------------------------------------------------------------------- asset

/// An IK rig loaded from a `.ik.ron` file (schema: `docs/ik.md`). Bound to
/// each character's skeleton when the character binds, and again when the
/// file is edited.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct IkRigAsset {
    /// The parsed rig.
    pub raw: Arc<RawIkRig>,
    /// The file it came from.
    pub path: String,
}

/// Loads [`IkRigAsset`] from `.ik.ron`.
#[derive(Default, TypePath)]
pub struct IkRigLoader;

/// Why an IK rig file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum IkRigLoadError {
    /// Reading the file failed.
    #[error("cannot read the IK rig: {0}")]
    Io(#[from] std::io::Error),
    /// Not a valid rig (syntax, schema), with line and column.
    #[error(transparent)]
    Ron(#[from] RonError),
}

impl AssetLoader for IkRigLoader {
    type Asset = IkRigAsset;
    type Settings = ();
    type Error = IkRigLoadError;

    async fn load(&self, reader: &mut dyn Reader, _settings: &(), load_context: &mut LoadContext<'_>) -> Result<IkRigAsset, IkRigLoadError> {
        // At most one byte past the RON size limit is read (a device or a
        // huge file cannot exhaust memory); the limit and UTF-8 are checked
        // with the file's position in the error.
        let bytes = crate::assets::read_at_most(reader, tromotion_core::ron_file::MAX_RON_BYTES as u64).await?;
        let path = load_context.path().to_string();
        let text = tromotion_core::ron_file::text_from_bytes(bytes, &path)?;
        let raw = RawIkRig::from_ron(&text, &path)?;
        Ok(IkRigAsset { raw: Arc::new(raw), path })
    }

    fn extensions(&self) -> &[&str] {
        &["ik.ron"]
    }
}

// --------------------------------------------------------------- component

/// Where a character's IK rig comes from.
#[derive(Clone, Debug)]
pub enum IkRigSource {
    /// A `.ik.ron` asset (hot-reloaded).
    Asset(Handle<IkRigAsset>),
    /// A rig written in code.
    Raw(Arc<RawIkRig>),
}

/// Adds the IK post-process stage to a character (an entity with a
/// [`TroMotionAnimator`]).
///
/// ```ignore
/// commands.spawn((
///     character_scene, animator,
///     TroMotionIk::new(asset_server.load("demo/character.ik.ron")),
///     LookAtTarget::point(Vec3::new(2.0, 1.5, 3.0)),
/// ));
/// commands.insert_resource(TroMotionGround::new(FlatGround { height: 0.0 }));
/// ```
#[derive(Component)]
pub struct TroMotionIk {
    /// The rig. Replacing it rebinds the character's IK.
    pub rig: IkRigSource,
    /// This character's ground, overriding the [`TroMotionGround`] resource.
    pub ground: Option<Arc<dyn GroundQuery>>,
    /// Foot placement amount in `0..=1` (0: off). Default 1.
    pub foot_weight: f32,
    /// World-space targets by chain index (kept until changed).
    world_targets: Vec<Option<(Vec3, f32)>>,
    /// The rig built for the character's skeleton (set by the plugin).
    pub(crate) bound: Option<(Arc<IkRig>, Arc<Skeleton>)>,
    pub(crate) error: Option<String>,
    /// What the last bind attempt was for: (skeleton pointer, source key).
    attempted: Option<(usize, usize)>,
}

impl TroMotionIk {
    /// IK from a `.ik.ron` asset.
    pub fn new(rig: Handle<IkRigAsset>) -> Self {
        Self::with_source(IkRigSource::Asset(rig))
    }
    /// IK from a rig written in code.
    pub fn from_raw(rig: RawIkRig) -> Self {
        Self::with_source(IkRigSource::Raw(Arc::new(rig)))
    }
    fn with_source(rig: IkRigSource) -> Self {
        Self { rig, ground: None, foot_weight: 1.0, world_targets: Vec::new(), bound: None, error: None, attempted: None }
    }
    /// Uses `ground` for this character instead of the [`TroMotionGround`] resource.
    pub fn with_ground(mut self, ground: impl GroundQuery) -> Self {
        self.ground = Some(Arc::new(ground));
        self
    }
    /// True once the rig is built for the character's skeleton.
    pub fn is_bound(&self) -> bool {
        self.bound.is_some()
    }
    /// Why the rig could not be loaded, built or reloaded (the last good one
    /// keeps running after a failed reload).
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
    /// The bound rig.
    pub fn rig(&self) -> Option<&IkRig> {
        self.bound.as_ref().map(|b| &*b.0)
    }
    /// A chain's id (resolve once after binding, then use it every frame).
    pub fn chain_id(&self, name: &str) -> Option<IkChainId> {
        self.rig().and_then(|r| r.chain_id(name))
    }
    /// Gives a chain a world-space target (two-bone: where its end joint goes;
    /// aim: the point to look at) and a weight in `0..=1`, kept until changed.
    /// For the look-at chain a [`LookAtTarget`] component takes precedence.
    /// Foot placement's legs ignore targets. No effect before binding.
    pub fn set_target(&mut self, id: IkChainId, world: Vec3, weight: f32) {
        if let Some(slot) = self.world_targets.get_mut(id.index()) {
            *slot = Some((world, weight));
        }
    }
    /// Turns a chain's target off (weight 0).
    pub fn clear_target(&mut self, id: IkChainId) {
        if let Some(slot) = self.world_targets.get_mut(id.index()) {
            *slot = None;
        }
    }
    /// True when [`bind_ik`] has not tried the current rig source yet.
    pub(crate) fn source_changed(&self) -> bool {
        self.attempted.map(|(_, source)| source) != Some(self.source_key())
    }
    fn source_key(&self) -> usize {
        match &self.rig {
            IkRigSource::Asset(h) => {
                use std::hash::{Hash, Hasher};
                let mut hasher = std::collections::hash_map::DefaultHasher::new();
                h.id().hash(&mut hasher);
                hasher.finish() as usize
            }
            IkRigSource::Raw(r) => Arc::as_ptr(r) as usize,
        }
    }
    /// Copies the settings and targets into the character's IK stage.
    pub(crate) fn apply_to(&self, ik: &mut CharacterIk) {
        ik.set_foot_weight(self.foot_weight);
        for (i, t) in self.world_targets.iter().enumerate() {
            let Some(id) = ik.rig().chain_ids().nth(i) else { break };
            match *t {
                Some((p, w)) => ik.set_target(id, p, w),
                None => ik.clear_target(id),
            }
        }
    }
}

/// Points a character's look-at chain (the rig's `look_at`) at a world
/// position or at an entity (its `GlobalTransform` of the previous frame).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct LookAtTarget {
    /// What to look at.
    pub target: LookAt,
    /// Amount in `0..=1` (0: off; animate it to fade the look in and out).
    pub weight: f32,
}

/// A [`LookAtTarget`]'s target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LookAt {
    /// A world-space point.
    Point(Vec3),
    /// An entity's position.
    Entity(Entity),
}

impl LookAtTarget {
    /// Look at a world point, weight 1.
    pub fn point(point: Vec3) -> Self {
        Self { target: LookAt::Point(point), weight: 1.0 }
    }
    /// Look at an entity, weight 1.
    pub fn entity(entity: Entity) -> Self {
        Self { target: LookAt::Entity(entity), weight: 1.0 }
    }
    /// With weight `weight`.
    pub fn with_weight(mut self, weight: f32) -> Self {
        self.weight = weight;
        self
    }
}

// ------------------------------------------------------------------ binding

/// Built rigs, shared by every character with the same (rig asset, skeleton).
#[derive(Resource, Default)]
pub struct IkRigCache {
    rigs: HashMap<(AssetId<IkRigAsset>, usize), (Arc<Skeleton>, Result<Arc<IkRig>, String>)>,
}

impl IkRigCache {
    fn get(&mut self, id: AssetId<IkRigAsset>, asset: &IkRigAsset, skeleton: &Arc<Skeleton>) -> Result<Arc<IkRig>, String> {
        let key = (id, Arc::as_ptr(skeleton) as usize);
        if let Some((s, built)) = self.rigs.get(&key) {
            if Arc::ptr_eq(s, skeleton) {
                return built.clone();
            }
        }
        let built = asset.raw.build(skeleton).map(Arc::new).map_err(|e| format!("{}: {e}", asset.path));
        self.rigs.insert(key, (skeleton.clone(), built.clone()));
        built
    }
}

/// Characters whose IK must be (re)bound: a [`TroMotionIk`] inserted or
/// changed, a character with one bound or unbound. Filled by observers and
/// by the update (which visits every character anyway), so [`bind_ik`] runs
/// only when there is something to do, never per frame for a bound crowd.
#[derive(Resource, Default)]
pub struct IkBindRequests(pub(crate) Vec<Entity>);

impl IkBindRequests {
    /// Run condition: some character's IK must be (re)bound.
    pub fn pending(requests: Res<IkBindRequests>) -> bool {
        !requests.0.is_empty()
    }
}

/// A [`TroMotionIk`] was inserted (or replaced).
pub(crate) fn ik_added(event: On<Insert, TroMotionIk>, mut requests: ResMut<IkBindRequests>) {
    requests.0.push(event.entity);
}

/// A character was bound (or rebound): its IK needs the rig again.
pub(crate) fn runtime_inserted(event: On<Insert, TroMotionRuntime>, with_ik: Query<(), With<TroMotionIk>>, mut requests: ResMut<IkBindRequests>) {
    if with_ik.contains(event.entity) {
        requests.0.push(event.entity);
    }
}

/// A character lost its runtime: its IK binds again later.
pub(crate) fn runtime_removed(event: On<Remove, TroMotionRuntime>, with_ik: Query<(), With<TroMotionIk>>, mut requests: ResMut<IkBindRequests>) {
    if with_ik.contains(event.entity) {
        requests.0.push(event.entity);
    }
}

/// Builds rigs for newly bound characters, rebinds edited rigs (keeping the
/// last good one when the edit is broken) and reports failed loads. Runs
/// only on [`IkBindRequests`] and IK rig asset events.
pub fn bind_ik(
    mut modified: MessageReader<AssetEvent<IkRigAsset>>,
    mut failed: MessageReader<AssetLoadFailedEvent<IkRigAsset>>,
    assets: Res<Assets<IkRigAsset>>,
    mut cache: ResMut<IkRigCache>,
    mut requests: ResMut<IkBindRequests>,
    mut characters: Query<(Entity, Option<&mut TroMotionRuntime>, &mut TroMotionIk), With<TroMotionAnimator>>,
) {
    requests.0.clear();
    let mut edited: Vec<AssetId<IkRigAsset>> = Vec::new();
    for event in modified.read() {
        if let AssetEvent::Modified { id } = *event {
            cache.rigs.retain(|k, _| k.0 != id);
            edited.push(id);
        }
    }
    for event in failed.read() {
        let reason = event.error.to_string();
        let reason = reason.lines().next().unwrap_or_default().trim_end().to_owned();
        error!("{}: IK rig reload failed, the last good version keeps running: {reason}", event.path);
        for (_, _, mut ik) in &mut characters {
            if matches!(&ik.rig, IkRigSource::Asset(h) if h.id() == event.id) {
                ik.error = Some(format!("reload failed, the last good version keeps running: {reason}"));
            }
        }
    }
    for (entity, runtime, mut ik) in &mut characters {
        let Some(mut runtime) = runtime else {
            if ik.bound.is_some() || ik.attempted.is_some() {
                ik.bound = None; // the character unbound (its glTF reloaded): bind again later
                ik.attempted = None;
            }
            continue;
        };
        let skeleton = runtime.character.skeleton().clone();
        let key = (Arc::as_ptr(&skeleton) as usize, ik.source_key());
        let reload = matches!(&ik.rig, IkRigSource::Asset(h) if edited.contains(&h.id()));
        // A runtime without a stage (just rebound) needs the rig again.
        let missing = ik.bound.is_some() && runtime.character.ik().is_none();
        if ik.attempted == Some(key) && !reload && !missing {
            continue;
        }
        let built = match &ik.rig {
            IkRigSource::Raw(raw) => raw.build(&skeleton).map(Arc::new).map_err(|e| format!("IK rig (code): {e}")),
            IkRigSource::Asset(handle) => match assets.get(handle) {
                Some(asset) => cache.get(handle.id(), asset, &skeleton),
                None => continue, // still loading
            },
        };
        ik.attempted = Some(key);
        match built {
            Ok(rig) => {
                if reload && ik.bound.is_some() {
                    info!("character {entity}: IK rig reloaded");
                }
                // Targets set in code survive a reload when the chain keeps its name.
                let stage = match runtime.character.ik() {
                    Some(old) => old.with_rig(rig.clone()),
                    None => CharacterIk::new(rig.clone()),
                };
                let mut targets = vec![None; rig.chain_count()];
                if let Some((old, _)) = &ik.bound {
                    for (i, t) in ik.world_targets.iter().enumerate() {
                        let renamed = old.chain_ids().nth(i).and_then(|id| old.chain_name(id)).and_then(|n| rig.chain_id(n));
                        if let (Some(t), Some(id)) = (t, renamed) {
                            targets[id.index()] = Some(*t);
                        }
                    }
                }
                ik.world_targets = targets;
                ik.bound = Some((rig, skeleton));
                ik.error = None;
                let mut stage = stage;
                ik.apply_to(&mut stage);
                runtime.character.set_ik(Some(stage));
            }
            Err(message) => {
                let same_skeleton = ik.bound.as_ref().is_some_and(|s| Arc::ptr_eq(&s.1, &skeleton));
                let message = if same_skeleton { format!("{message} (the last good IK rig keeps running)") } else { message };
                if !same_skeleton {
                    ik.bound = None;
                    runtime.character.set_ik(None);
                }
                error!("character {entity}: {message}");
                ik.error = Some(message);
            }
        }
    }
}

/// The model-space IK inputs of a character's last update.
pub fn ik_targets(runtime: &TroMotionRuntime) -> Option<&IkTargets> {
    runtime.character.ik().map(CharacterIk::targets)
}
