//! # tromotion_bevy
//!
//! The Bevy 0.19 plugin of TroMotion: glTF characters driven by RON state
//! machines.
//!
//! - [`TroMotionPlugin`] registers the assets ([`TroMotionGltf`],
//!   [`StateMachineAsset`] with hot reload), messages and the ordered system
//!   sets [`TroMotionSystems`] in `PostUpdate`, around transform propagation.
//! - [`TroMotionAnimator`] on a character entity (the one spawning the glTF
//!   scene) names the glTF and the state machine and holds the settings;
//!   gameplay code sets variables on it (`set_float("speed", 3.0)`,
//!   `set_trigger("jump")`). When the character binds, the plugin inserts a
//!   [`TroMotionRuntime`] beside it (the bevy_rapier shape: a user component
//!   for settings and commands, a runtime component the plugin owns): read
//!   the state there (`current_state(layer)`, `transition(layer)`, matrices).
//! - Every character runs the core's per-frame path
//!   ([`CharacterRuntime::run_frame`](tromotion_core::character::CharacterRuntime::run_frame))
//!   in parallel. Joint matrices reach Bevy's GPU skinning straight through
//!   its skin uniforms with the skeleton kept out of transform propagation
//!   ([`WritebackMode::SkinMatrices`], default, fastest), through joint
//!   `GlobalTransform`s written after propagation
//!   ([`WritebackMode::GlobalTransforms`]) or through joint `Transform`s
//!   ([`WritebackMode::Transforms`], as bevy_animation).
//! - IK after the animation ([`TroMotionIk`]): foot placement on a
//!   [`GroundQuery`] ([`TroMotionGround`], [`FlatGround`],
//!   [`HeightfieldGround`]), look-at ([`LookAtTarget`]) and two-bone chains,
//!   from a hot-reloaded `.ik.ron` rig ([`IkRigAsset`]) or one built in code
//!   (see `docs/ik.md`).
//! - Retargeting: [`TroMotionAnimator::with_retarget_from`] plays a state
//!   machine and clips authored for another character (humanoid and
//!   same-name joint matching, clips baked onto this skeleton).
//! - Events arrive as [`AnimationEventMessage`] messages and [`AnimationEvent`]
//!   observer events; root motion moves the character's `Transform` or is
//!   reported ([`RootMotionTarget`]).
//!
//! ## Where the data comes from
//! A [`TroMotionGltf`] is the core's import of the glTF file
//! ([`tromotion_core::gltf`]), made in one of two ways, with the same result
//! (a test checks that on the demo character and on shared assets):
//!
//! - `asset_server.load::<TroMotionGltf>("x.glb")`: [`TroMotionGltfLoader`],
//!   picked by the requested type (it registers no extension). It reads the
//!   file, parses it **once** ([`GltfSource::parse`](tromotion_core::gltf::GltfSource::parse)),
//!   reads the external buffers the parsed document names through the asset
//!   server, and imports; Bevy's glTF loader, spawning the scene, reads and
//!   parses the file on its own.
//! - `asset_server.load(TroMotionGltf::sub_asset("x.glb"))` (`"x.glb#TroMotion"`):
//!   a labeled sub-asset of **Bevy's own** glTF load, made by
//!   [`TroMotionGltfExtension`] (a Bevy `GltfExtensionHandler` the plugin
//!   registers) from the document Bevy parsed and the buffers Bevy read: one
//!   read and one parse of the file in all (only loads for which
//!   `#TroMotion` was requested do this work). Bevy 0.19 runs its whole glTF
//!   load again for every label requested before a first load of the file
//!   finished, so this saves work only when the rest of the file comes from
//!   the same load (the `Gltf` root's `scenes`, or labels requested once it
//!   is loaded); `#Scene0` and `#TroMotion` requested in the same frame
//!   make Bevy load the file twice, more than the first way costs.
//!
//! | data | source | why |
//! | --- | --- | --- |
//! | clips (keys, times, interpolation) | the core's import of the file (one parse) | Bevy's `AnimationClip` curves cannot be read back as keys, and Bevy's glTF loader skips animations without `bevy_animation` |
//! | skeleton: joints, parents, rest pose, inverse binds, joint order | the core's import, the same parse | the clip import binds channels to joints through the core's own node tree and skeleton, so that parse builds the skeleton anyway (converting Bevy's would be a second copy, not a saving); and Bevy's `Gltf` loses information in general: `Gltf::skins` holds only skins some node uses (not in index order), an unnamed node is called `GltfNode{i}` exactly like a node named so, matrix nodes are decomposed by glam rather than by `gltf`, and `GltfPlugin`'s optional coordinate conversion changes nodes and inverse binds but not clips. The reference test checks the core's import; a test checks that Bevy's `Gltf` agrees with it (skin joints, names, inverse binds, rest transforms, parents) on the demo character and robot and five shared assets |
//! | joint and mesh entities | Bevy's spawned scene, matched by node name (as Bevy names nodes) and path at bind time | the entities exist only there (no component stores the glTF node index) |
//! | skinned meshes' joints and inverse bindposes | Bevy's `SkinnedMesh` and `SkinnedMeshInverseBindposes` on the spawned meshes | what Bevy's skinning uses; a mesh whose inverse binds differ from the skeleton's keeps its own |
//! | skin uniforms, per-joint mesh bounds | Bevy's (`SkinUniforms`, `Mesh::skinned_mesh_bounds`), overwritten with TroMotion's matrices | Bevy's GPU skinning and frustum culling read them |
//!
//! ## Threads
//! The update runs on Bevy's compute task pool. On a 2-core machine Bevy's
//! default pool sizes give the compute pool a single thread; a game that
//! wants every core for animation sets
//! `TaskPoolPlugin { task_pool_options: TaskPoolOptions { compute: TaskPoolThreadAssignmentPolicy { min_threads: n, max_threads: n, percent: 1.0, .. }, .. } }`
//! (the benchmarks use all cores for both sides alike).
//!
//! Conventions are the core's: Bevy's `Vec3` / `Quat` / `Mat4` are the core's
//! math types (glam 0.32), Y up, right-handed, seconds.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

mod animator;
mod assets;
mod clock;
mod diagnostics;
pub mod inspector;
mod binding;
#[cfg(feature = "debug_draw")]
mod debug_draw;
mod events;
pub mod compression;
mod hot_reload;
mod ik;
mod lod;
mod morph;
mod quantized;
mod root_motion;
mod runtime;
mod update;
pub mod writeback;

pub use animator::{JointOf, ParkedTransform, RetargetSource, RootMotionDelta, RootMotionTarget, Socket, TroMotionAnimator, WritebackMode};
pub use assets::{
    GltfLoadError, MotionDatabaseAsset, MotionDatabaseLoader, StateMachineAsset, StateMachineLoadError, StateMachineLoader, TroMotionGltf, TroMotionGltfExtension, TroMotionGltfLoader,
};
pub use clock::TroMotionClock;
pub use diagnostics::TroMotionDiagnostics;
pub use inspector::{Inspector, InspectorCommand, InspectorSystems, TroMotionInspectorPlugin};
pub use binding::{bind_characters, binding_needed, child_attached, child_detached, refresh_sockets, socket_marked, socket_unmarked, unbind_on_removal, MachineCache, RespawnCheck, SocketRefresh};
#[cfg(feature = "debug_draw")]
pub use debug_draw::{draw_skeletons, DrawSkeleton};
pub use events::{send_events, AnimationEvent, AnimationEventMessage, RootMotionMessage, StateMachineErrorMessage, StateMachineReloaded};
pub use hot_reload::reload_state_machines;
pub use ik::{bind_ik, ik_targets, IkBindRequests, FlatGround, FootStatus, GroundQuery, HeightfieldGround, IkRigAsset, IkRigCache, IkRigLoadError, IkRigLoader, IkRigSource, LookAt, LookAtTarget, TroMotionGround, TroMotionIk};
pub use lod::{update_lod, AnimationLod, LodSettings, LodViewer};
pub use morph::{write_morph_weights, WriteMorphWeights};
pub use quantized::{register_dequantizing_asset_source, DequantizingAssetReader};
pub use root_motion::apply_root_motion;
pub use runtime::TroMotionRuntime;
pub use tromotion_core as core;
/// The egui integration the inspector draws with (for apps that add their own panels).
#[cfg(feature = "inspector")]
pub use bevy_egui;
pub use update::update_characters;
pub use writeback::{TroMotionSkin, WriteJointGlobal, WriteJointTransform};

use bevy::app::{AnimationSystems, App, Plugin, PostUpdate};
use bevy::asset::{AssetApp, AssetEvent, AssetLoadFailedEvent};
use bevy::ecs::schedule::common_conditions::{any_with_component, on_message};
use bevy::ecs::schedule::SystemCondition;
use bevy::ecs::schedule::{InternedScheduleLabel, IntoScheduleConfigs, ScheduleLabel, SystemSet};
use bevy::transform::TransformSystems;

/// Everything a Bevy app using TroMotion usually needs:
/// `use tromotion_bevy::prelude::*;`.
pub mod prelude {
    pub use crate::{
        AnimationEvent, AnimationEventMessage, AnimationLod, FlatGround, GroundQuery, HeightfieldGround, LodSettings, LodViewer, LookAtTarget, RootMotionDelta, RootMotionMessage, RootMotionTarget, Socket, StateMachineAsset,
        StateMachineErrorMessage, StateMachineReloaded, InspectorCommand, TroMotionAnimator, TroMotionClock, TroMotionDiagnostics, TroMotionGltf, TroMotionInspectorPlugin, TroMotionGround, TroMotionIk, TroMotionPlugin, TroMotionRuntime, TroMotionSystems, WritebackMode,
    };
}

/// The ordered stages of TroMotion's frame, in the plugin's schedule
/// (`PostUpdate` by default): after Bevy's own `AnimationSystems` and, except
/// `WriteGlobals`, before transform propagation.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TroMotionSystems {
    /// New characters bind to their joints and machines; edited machines
    /// reload. Once every character is bound no system of this stage runs,
    /// and no run condition visits bound characters: they read lists that
    /// observers fill ([`RespawnCheck`], [`SocketRefresh`],
    /// [`IkBindRequests`]), message cursors and archetype tests.
    Bind,
    /// The per-frame path of every character (parallel): variables, state
    /// machine, sampling, blending, local-to-model, IK;
    /// joints set up for a new writeback mode.
    Update,
    /// Events become messages / observer events; root motion moves characters.
    Events,
    /// Joint `Transform`s are written (all joints, or only sockets), and
    /// morph target weights (`MorphWeights`).
    WriteTransforms,
    /// After propagation: joint `GlobalTransform`s (GlobalTransforms mode),
    /// or world-space skinning matrices, skinned-mesh bounds and socket
    /// `GlobalTransform`s (SkinMatrices mode).
    WriteGlobals,
}

/// Adds TroMotion to an app. Works with or without Bevy's `AnimationPlugin`:
/// bound joints are removed from bevy_animation's control (with the
/// `bevy_animation` feature), so the two never fight over a joint.
///
/// `TroMotionPlugin::default()` runs in `PostUpdate`, where Bevy propagates
/// transforms; [`TroMotionPlugin::in_schedule`] picks another schedule
/// (`WriteGlobals` must still run after the app's transform propagation).
#[derive(Debug, Clone, Copy)]
pub struct TroMotionPlugin {
    /// The schedule TroMotion's systems run in.
    pub schedule: InternedScheduleLabel,
    /// With `Some` (the default: [`CompressionSettings::default`], 0.01 cm
    /// at 3 cm shells), state machines sample compressed clips
    /// ([`tromotion_core::compress`]). Each machine is compiled on exact
    /// clips, characters bind to it at once, and its clips are compressed
    /// on the async compute pool (once per machine, model and skin; again
    /// after a hot reload), with shells at each joint's farthest skinned
    /// vertex so the bound holds on the mesh. When that finishes, every
    /// character moves to the compressed machine, keeping its state, and
    /// the machine frees the exact pose keys
    /// ([`tromotion_core::state_machine::StateMachine::drop_exact_tracks`]).
    /// A clip whose compression misses the bound or grows stays exact
    /// ([`compression`]). `None`: exact clips (exact playback, tests
    /// comparing poses bit for bit, editing tools).
    ///
    /// [`CompressionSettings::default`]: tromotion_core::compress::CompressionSettings::default
    pub compressed_clips: Option<tromotion_core::compress::CompressionSettings>,
}

impl Default for TroMotionPlugin {
    fn default() -> Self {
        Self { schedule: PostUpdate.intern(), compressed_clips: Some(Default::default()) }
    }
}

impl TroMotionPlugin {
    /// TroMotion's systems in `schedule`.
    pub fn in_schedule(schedule: impl ScheduleLabel) -> Self {
        Self { schedule: schedule.intern(), ..Default::default() }
    }
    /// State machines on compressed clips with `settings` (see
    /// [`TroMotionPlugin::compressed_clips`]).
    pub fn with_compressed_clips(mut self, settings: tromotion_core::compress::CompressionSettings) -> Self {
        self.compressed_clips = Some(settings);
        self
    }
    /// State machines on exact clips (no compression; see
    /// [`TroMotionPlugin::compressed_clips`]).
    pub fn with_exact_clips(mut self) -> Self {
        self.compressed_clips = None;
        self
    }
}

impl Plugin for TroMotionPlugin {
    fn build(&self, app: &mut App) {
        let schedule = self.schedule;
        app.init_asset::<TroMotionGltf>()
            .init_asset::<StateMachineAsset>()
            .init_asset::<MotionDatabaseAsset>()
            .init_asset::<IkRigAsset>()
            .register_asset_loader(TroMotionGltfLoader)
            .register_asset_loader(StateMachineLoader)
            .register_asset_loader(MotionDatabaseLoader)
            .register_asset_loader(IkRigLoader)
            .init_resource::<IkRigCache>()
            .insert_resource(MachineCache { compression: self.compressed_clips, ..Default::default() })
            .init_resource::<SocketRefresh>()
            .init_resource::<RespawnCheck>()
            .init_resource::<IkBindRequests>()
            .add_observer(ik::ik_added)
            .add_observer(ik::runtime_inserted)
            .add_observer(ik::runtime_removed)
            .add_observer(child_attached)
            .add_observer(child_detached)
            .add_observer(socket_marked)
            .add_observer(socket_unmarked)
            .add_observer(unbind_on_removal)
            .add_observer(writeback::restore_on_removal)
            .init_resource::<LodSettings>()
            .init_resource::<TroMotionClock>()
            .init_resource::<TroMotionDiagnostics>()
            .add_message::<AnimationEventMessage>()
            .add_message::<RootMotionMessage>()
            .add_message::<StateMachineErrorMessage>()
            .add_message::<StateMachineReloaded>();
        app.configure_sets(
            schedule,
            (TroMotionSystems::Bind, TroMotionSystems::Update, TroMotionSystems::Events, TroMotionSystems::WriteTransforms)
                .chain()
                .after(AnimationSystems)
                .before(TransformSystems::Propagate),
        );
        app.configure_sets(schedule, TroMotionSystems::WriteGlobals.after(TransformSystems::Propagate).after(TroMotionSystems::WriteTransforms));
        app.configure_sets(schedule, TroMotionSystems::WriteGlobals.before(bevy::camera::visibility::VisibilitySystems::CalculateBounds));
        app.add_systems(
            schedule,
            (
                // Run conditions keep the bound crowd from paying for idle
                // systems (each system that runs costs a task wake-up).
                (
                    reload_state_machines.run_if(on_message::<AssetEvent<StateMachineAsset>>.or_eager(on_message::<AssetEvent<TroMotionGltf>>).or_eager(on_message::<AssetLoadFailedEvent<StateMachineAsset>>)),
                    compression::finish_clip_compression.run_if(compression::compression_pending),
                    bind_characters.run_if(binding_needed),
                    refresh_sockets.run_if(SocketRefresh::pending),
                    bind_ik.run_if(IkBindRequests::pending.or_eager(on_message::<AssetEvent<IkRigAsset>>).or_eager(on_message::<AssetLoadFailedEvent<IkRigAsset>>)),
                )
                    // One sync point after the stage instead of one after
                    // every system with `Commands` (each is a barrier for the
                    // whole executor): what one system inserts (a runtime, joint
                    // markers) reaches the next systems of the stage a frame later.
                    .chain_ignore_deferred()
                    .in_set(TroMotionSystems::Bind),
                (update_lod.run_if(any_with_component::<AnimationLod>), update_characters).chain().in_set(TroMotionSystems::Update),
                (send_events, apply_root_motion).in_set(TroMotionSystems::Events),
                // Sockets flagged during Update (a prop attached by gameplay) count this frame.
                (refresh_sockets.run_if(SocketRefresh::pending), writeback::write_joint_transforms.run_if(any_with_component::<WriteJointTransform>)).chain().in_set(TroMotionSystems::WriteTransforms),
                write_morph_weights.run_if(any_with_component::<WriteMorphWeights>).in_set(TroMotionSystems::WriteTransforms),
                (
                    writeback::write_sockets.run_if(any_with_component::<TroMotionSkin>),
                    writeback::write_joint_globals.run_if(any_with_component::<WriteJointGlobal>),
                    (writeback::world_skinning, writeback::update_skinned_bounds).chain().run_if(any_with_component::<TroMotionSkin>),
                )
                    .in_set(TroMotionSystems::WriteGlobals),
            ),
        );
        // Only where gizmos exist (a minimal app may leave GizmoPlugin out).
        #[cfg(feature = "debug_draw")]
        app.add_systems(schedule, draw_skeletons.after(TroMotionSystems::WriteGlobals).run_if(bevy::ecs::schedule::common_conditions::resource_exists::<bevy::gizmos::config::GizmoConfigStore>));
    }

    fn finish(&self, app: &mut App) {
        // `x.glb#TroMotion` from Bevy's own glTF loads (the handlers are
        // shared with the loader, so registering after `GltfPlugin` finished
        // still counts; no load runs yet, so the lock is free).
        if let Some(handlers) = app.world().get_resource::<bevy::gltf::extensions::GltfExtensionHandlers>() {
            match handlers.0.try_write() {
                Some(mut handlers) => handlers.push(Box::new(TroMotionGltfExtension::default())),
                None => bevy::log::warn!("glTF extension handlers are locked: no #{} sub-assets", TroMotionGltf::LABEL),
            }
        }
        // The render world exists only with rendering; there, TroMotion's
        // skinning matrices overwrite Bevy's after `extract_skins`.
        #[cfg(feature = "render")]
        if let Some(render_app) = app.get_sub_app_mut(bevy::render::RenderApp) {
            render_app.add_systems(bevy::render::ExtractSchedule, writeback::copy_skin_matrices.after(bevy::pbr::extract_skins));
        }
    }
}
