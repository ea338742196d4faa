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

use crate::animator::{Bound, RootMotionTarget, TroMotionAnimator};
use bevy::asset::io::Reader;
use bevy::asset::{Asset, AssetEvent, AssetId, AssetLoadFailedEvent, AssetLoader, Assets, Handle, LoadContext};
use bevy::ecs::prelude::*;
use bevy::log::{error, info};
use bevy::math::{Affine3A, Mat4, Vec3};
use bevy::prelude::{ChildOf, GlobalTransform, Transform};
use bevy::reflect::TypePath;
use std::collections::HashMap;
use std::sync::Arc;
use tromotion_core::ik::rig::{Foot, IkChainId, IkRig, IkRigJob, IkTargets, RawIkRig};
use tromotion_core::state_machine::RonError;
use tromotion_core::{RootMotion, Skeleton};

// ------------------------------------------------------------------ ground

/// Where the ground is, in world space: the height and the (upward) normal of
/// the ground at `(x, z)`, or `None` where there is none (the foot is then
/// left as animated). Called twice per character per frame from the parallel
/// update, so keep it cheap and allocation-free (a heightfield lookup, a
/// raycast into a physics engine's read-only query structure).
///
/// Closures `Fn(f32, f32) -> Option<(f32, Vec3)>` implement it.
pub trait GroundQuery: Send + Sync + 'static {
    /// `(height, normal)` of the ground under `(x, z)`.
    fn ground(&self, x: f32, z: f32) -> Option<(f32, Vec3)>;
}

impl<F: Fn(f32, f32) -> Option<(f32, Vec3)> + Send + Sync + 'static> GroundQuery for F {
    fn ground(&self, x: f32, z: f32) -> Option<(f32, Vec3)> {
        self(x, z)
    }
}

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

/// A horizontal plane at `height`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlatGround {
    /// World-space height.
    pub height: f32,
}

impl GroundQuery for FlatGround {
    fn ground(&self, _x: f32, _z: f32) -> Option<(f32, Vec3)> {
        Some((self.height, Vec3::Y))
    }
}

/// A regular grid of heights, bilinearly interpolated. Sample `(i, j)` is at
/// `origin + (i * cell_size, heights[j * width + i], j * cell_size)`; outside
/// the grid there is no ground. The normal is the interpolated surface's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeightfieldGround {
    /// World position of sample `(0, 0)` (heights are added to `origin.y`).
    pub origin: Vec3,
    /// Distance between samples along x and z, metres.
    pub cell_size: f32,
    /// Samples along x.
    pub width: usize,
    /// Samples along z.
    pub depth: usize,
    /// `width * depth` heights, row by row along z (`j * width + i`).
    pub heights: Vec<f32>,
}

impl HeightfieldGround {
    /// A heightfield sampling `height(x, z)` (world x and z, height relative
    /// to `origin.y`) at every grid point.
    pub fn from_fn(origin: Vec3, cell_size: f32, width: usize, depth: usize, height: impl Fn(f32, f32) -> f32) -> Self {
        let heights = (0..depth).flat_map(|j| (0..width).map(move |i| (i, j))).map(|(i, j)| height(origin.x + i as f32 * cell_size, origin.z + j as f32 * cell_size)).collect();
        Self { origin, cell_size, width, depth, heights }
    }
    /// The interpolated world height at `(x, z)`, `None` outside the grid.
    pub fn height(&self, x: f32, z: f32) -> Option<f32> {
        self.ground(x, z).map(|(h, _)| h)
    }
}

impl GroundQuery for HeightfieldGround {
    fn ground(&self, x: f32, z: f32) -> Option<(f32, Vec3)> {
        let (w, d) = (self.width, self.depth);
        if w < 2 || d < 2 || self.heights.len() < w * d || !(self.cell_size > 0.0) {
            return None;
        }
        let fx = (x - self.origin.x) / self.cell_size;
        let fz = (z - self.origin.z) / self.cell_size;
        if !(fx >= 0.0 && fz >= 0.0 && fx <= (w - 1) as f32 && fz <= (d - 1) as f32) {
            return None;
        }
        let (i, j) = ((fx as usize).min(w - 2), (fz as usize).min(d - 2));
        let (u, v) = (fx - i as f32, fz - j as f32);
        let h = |i: usize, j: usize| self.heights[j * w + i];
        let (h00, h10, h01, h11) = (h(i, j), h(i + 1, j), h(i, j + 1), h(i + 1, j + 1));
        let height = (h00 * (1.0 - u) + h10 * u) * (1.0 - v) + (h01 * (1.0 - u) + h11 * u) * v;
        let dx = ((h10 - h00) * (1.0 - v) + (h11 - h01) * v) / self.cell_size;
        let dz = ((h01 - h00) * (1.0 - u) + (h11 - h10) * u) / self.cell_size;
        Some((self.origin.y + height, Vec3::new(-dx, 1.0, -dz).normalize()))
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
    /// Not valid UTF-8.
    #[error("{0}: the file is not UTF-8 text")]
    NotText(String),
    /// Not a valid rig (syntax, schema), with line and column.
    #[error(transparent)]
    Ron(#[from] RonError),
}

impl AssetLoader for IkRigLoader {
    type Asset = IkRigAsset;
    type Settings = ();
    type Error = IkRigLoadError;

    async fn load(&self, reader: &mut dyn Reader, _settings: &(), load_context: &mut LoadContext<'_>) -> Result<IkRigAsset, IkRigLoadError> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).await?;
        let path = load_context.path().to_string();
        let text = String::from_utf8(bytes).map_err(|_| IkRigLoadError::NotText(path.clone()))?;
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

/// What the IK aimed for and did to one foot in the last update, for
/// debugging and checks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootStatus {
    /// World height of the ground under the animated ankle; `None` without
    /// ground there.
    pub ground: Option<f32>,
    /// The ankle height above that ground foot placement aimed for:
    /// `max(animated ankle height, foot_height)` before the step limits.
    pub wanted_clearance: f32,
    /// World position of the ankle as animated (before the stage).
    pub animated_ankle: Vec3,
    /// World position of the ankle after the stage.
    pub ankle: Vec3,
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
    pub(crate) bound: Option<IkBound>,
    pub(crate) error: Option<String>,
    /// What the last bind attempt was for: (skeleton pointer, source key).
    attempted: Option<(usize, usize)>,
    frame: Frame,
}

/// A bound rig and this character's inputs.
pub(crate) struct IkBound {
    rig: Arc<IkRig>,
    skeleton: Arc<Skeleton>,
    targets: IkTargets,
    ids: Vec<IkChainId>,
    world_targets: Vec<Option<(Vec3, f32)>>,
    feet: [FootStatus; 2],
    /// The last stage error (logged once; compared without formatting).
    last_error: Option<tromotion_core::ik::IkError>,
    /// The rig's contact curves resolved against `curves_for` (the machine
    /// they were bound for; rebound when the machine is reloaded).
    curves: [Option<tromotion_core::state_machine::CurveBinding>; 2],
    curves_for: Option<Arc<tromotion_core::state_machine::StateMachine>>,
}

/// Inputs gathered before the parallel update.
#[derive(Clone, Copy, Default)]
struct Frame {
    parent: Affine3A,
    local: Option<Transform>,
    look: Option<(Vec3, f32)>,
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
        Self { rig, ground: None, foot_weight: 1.0, bound: None, error: None, attempted: None, frame: Frame::default() }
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
        self.bound.as_ref().map(|b| &*b.rig)
    }
    /// The model-space inputs of the last update.
    pub fn targets(&self) -> Option<&IkTargets> {
        self.bound.as_ref().map(|b| &b.targets)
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
        if let Some(slot) = self.bound.as_mut().and_then(|b| b.world_targets.get_mut(id.index())) {
            *slot = Some((world, weight));
        }
    }
    /// Turns a chain's target off (weight 0).
    pub fn clear_target(&mut self, id: IkChainId) {
        if let Some(b) = self.bound.as_mut() {
            if let Some(slot) = b.world_targets.get_mut(id.index()) {
                *slot = None;
                b.targets.set_weight(id, 0.0);
            }
        }
    }
    /// Both feet (`[left, right]`) in the last update, with foot placement.
    pub fn feet(&self) -> Option<[FootStatus; 2]> {
        let b = self.bound.as_ref()?;
        b.rig.foot_placement().map(|_| b.feet)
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
    fn install(&mut self, rig: Arc<IkRig>, skeleton: Arc<Skeleton>) {
        let ids: Vec<IkChainId> = rig.chain_ids().collect();
        // Targets set in code survive a reload when the chain keeps its name.
        let old = self.bound.take();
        let mut world_targets = vec![None; ids.len()];
        if let Some(old) = &old {
            for (i, t) in old.world_targets.iter().enumerate() {
                if let (Some(t), Some(id)) = (t, old.rig.chain_name(old.ids[i]).and_then(|n| rig.chain_id(n))) {
                    world_targets[id.index()] = Some(*t);
                }
            }
        }
        self.bound = Some(IkBound { targets: IkTargets::new(&rig), ids, world_targets, rig, skeleton, feet: [FootStatus::default(); 2], last_error: None, curves: [None, None], curves_for: None });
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
pub(crate) struct IkRigCache {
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

/// Builds rigs for newly bound characters, rebinds edited rigs (keeping the
/// last good one when the edit is broken) and reports failed loads.
pub(crate) fn bind_ik(
    mut modified: MessageReader<AssetEvent<IkRigAsset>>,
    mut failed: MessageReader<AssetLoadFailedEvent<IkRigAsset>>,
    assets: Res<Assets<IkRigAsset>>,
    mut cache: ResMut<IkRigCache>,
    mut characters: Query<(Entity, &TroMotionAnimator, &mut TroMotionIk)>,
) {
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
    for (entity, animator, mut ik) in &mut characters {
        let Some(b) = animator.bound.as_ref() else {
            if ik.bound.is_some() || ik.attempted.is_some() {
                ik.bound = None; // the character unbound (its glTF reloaded): bind again later
                ik.attempted = None;
            }
            continue;
        };
        let key = (Arc::as_ptr(&b.skeleton) as usize, ik.source_key());
        let reload = matches!(&ik.rig, IkRigSource::Asset(h) if edited.contains(&h.id()));
        if ik.attempted == Some(key) && !reload {
            continue;
        }
        let built = match &ik.rig {
            IkRigSource::Raw(raw) => raw.build(&b.skeleton).map(Arc::new).map_err(|e| format!("IK rig (code): {e}")),
            IkRigSource::Asset(handle) => match assets.get(handle) {
                Some(asset) => cache.get(handle.id(), asset, &b.skeleton),
                None => continue, // still loading
            },
        };
        ik.attempted = Some(key);
        match built {
            Ok(rig) => {
                if reload && ik.bound.is_some() {
                    info!("character {entity}: IK rig reloaded");
                }
                ik.install(rig, b.skeleton.clone());
                ik.error = None;
            }
            Err(message) => {
                let same_skeleton = ik.bound.as_ref().is_some_and(|s| Arc::ptr_eq(&s.skeleton, &b.skeleton));
                let message = if same_skeleton { format!("{message} (the last good IK rig keeps running)") } else { message };
                if !same_skeleton {
                    ik.bound = None;
                }
                error!("character {entity}: {message}");
                ik.error = Some(message);
            }
        }
    }
}

// ------------------------------------------------------------- every frame

/// Gathers what the parallel update cannot read itself: the character's
/// `Transform` and parent, the look-at target's position.
pub(crate) fn prepare_ik(mut characters: Query<(Entity, &mut TroMotionIk, Option<&Transform>, Option<&ChildOf>, Option<&LookAtTarget>)>, globals: Query<&GlobalTransform>) {
    characters.par_iter_mut().for_each(|(entity, mut ik, transform, parent, look)| {
        if ik.bound.is_none() {
            return;
        }
        let global = |e: Entity| globals.get(e).map(GlobalTransform::affine).ok();
        let frame = &mut ik.frame;
        frame.local = transform.copied();
        frame.parent = match (transform, parent) {
            (Some(_), Some(p)) => global(p.parent()).unwrap_or(Affine3A::IDENTITY),
            (Some(_), None) => Affine3A::IDENTITY,
            (None, _) => global(entity).unwrap_or(Affine3A::IDENTITY),
        };
        frame.look = look.and_then(|l| {
            let point = match l.target {
                LookAt::Point(p) => Some(p),
                LookAt::Entity(e) => globals.get(e).ok().map(GlobalTransform::translation),
            };
            point.map(|p| (p, l.weight))
        });
    });
}

/// The stage, inside the parallel character update: `b.model` holds the
/// model matrices of `b.pose`; both are corrected in place.
pub(crate) fn post_process(ik: &mut TroMotionIk, b: &mut Bound, root_motion: RootMotionTarget, ground: Option<&TroMotionGround>) {
    let TroMotionIk { bound, ground: own_ground, foot_weight, frame, .. } = ik;
    let Some(state) = bound.as_mut() else { return };
    if !Arc::ptr_eq(&state.skeleton, &b.skeleton) {
        return; // rebinding
    }
    // The world matrix this frame's pose is shown with.
    let local = match frame.local {
        Some(mut t) => {
            let delta = b.root_delta;
            if root_motion == RootMotionTarget::Transform && delta != RootMotion::identity() {
                t.translation += t.rotation * (t.scale * delta.translation);
                t.rotation = (t.rotation * delta.rotation).normalize();
            }
            t.compute_affine()
        }
        None => Affine3A::IDENTITY,
    };
    let world = Mat4::from(frame.parent * local);
    let inverse = world.inverse();
    let to_model = |p: Vec3| inverse.transform_point3(p);
    let weight = |w: f32| if w.is_finite() { w.clamp(0.0, 1.0) } else { 0.0 };

    let rig = &*state.rig;
    let targets = &mut state.targets;
    for (i, t) in state.world_targets.iter().enumerate() {
        if let Some((p, w)) = *t {
            if p.is_finite() {
                targets.set(state.ids[i], to_model(p), weight(w));
            }
        }
    }
    if let Some(id) = rig.look_at() {
        match frame.look {
            Some((p, w)) if p.is_finite() => targets.set(id, to_model(p), weight(w)),
            _ if state.world_targets[id.index()].is_none() => targets.set_weight(id, 0.0),
            _ => {}
        }
    }
    if let Some(foot) = rig.foot_placement() {
        targets.set_foot_weight(weight(*foot_weight));
        // Contact curves of the playing clips (base layer), resolved once per
        // machine; 1 (planted) where no playing clip has the curve.
        if let Some((left, right)) = foot.contact_curves() {
            // Rebound only when the machine changes (a hot reload): holding
            // the Arc makes the identity check exact.
            if !state.curves_for.as_ref().is_some_and(|m| Arc::ptr_eq(m, &b.machine)) {
                state.curves = [b.machine.bind_curve(left), b.machine.bind_curve(right)];
                state.curves_for = Some(b.machine.clone());
            }
            for (f, side) in [Foot::Left, Foot::Right].into_iter().enumerate() {
                let contact = state.curves[f].as_ref().and_then(|c| b.instance.curve_value(&b.machine, 0, c)).unwrap_or(1.0);
                targets.set_contact(side, weight(contact));
            }
        }
        let query = own_ground.as_deref().or(ground.map(|g| &*g.0));
        for (f, side) in [Foot::Left, Foot::Right].into_iter().enumerate() {
            let ankle = b.model[foot.ankles()[f]].w_axis.truncate();
            let at = world.transform_point3(ankle);
            let status = &mut state.feet[f];
            status.animated_ankle = at;
            status.wanted_clearance = ankle.y.max(foot.foot_height());
            status.ground = None;
            match query.and_then(|q| q.ground(at.x, at.z)) {
                Some((height, normal)) if height.is_finite() && normal.is_finite() => {
                    let on_ground = to_model(Vec3::new(at.x, height, at.z));
                    targets.set_ground(side, on_ground.y, inverse.transform_vector3(normal));
                    status.ground = Some(height);
                }
                _ => targets.clear_ground(side),
            }
        }
    }
    let result = IkRigJob { rig, skeleton: &b.skeleton, targets, pose: &mut b.pose, model: &mut b.model }.run();
    match result {
        Ok(()) => state.last_error = None,
        Err(e) => {
            if state.last_error.as_ref() != Some(&e) {
                error!("IK stage failed: {e}");
                state.last_error = Some(e);
            }
        }
    }
    if let Some(foot) = rig.foot_placement() {
        for f in 0..2 {
            state.feet[f].ankle = world.transform_point3(b.model[foot.ankles()[f]].w_axis.truncate());
        }
    }
}
