//! Shared setup for the plugin's headless `App` tests: the plugin set from
//! `notes/bevy-0.19.md` ("Headless tests"), character spawning, binding, a
//! frame recorder and a pure-core reference simulation.
#![allow(dead_code)]

use bevy::asset::{AssetPlugin, AssetServer};
use bevy::gltf::{GltfAssetLabel, GltfPlugin};
use bevy::image::{CompressedImageFormatSupport, CompressedImageFormats, ImagePlugin};
use bevy::mesh::MeshPlugin;
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy::transform::TransformPlugin;
use bevy::world_serialization::{WorldAssetRoot, WorldSerializationPlugin};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;
use tromotion_bevy::{StateMachineAsset, TroMotionAnimator, TroMotionGltf, TroMotionPlugin, TroMotionRuntime, TroMotionSystems};
use tromotion_core::character::{CharacterRuntime, FrameInput};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::{StateMachine, StateMachineInstance};
use tromotion_core::{GlamBackend, JointTransform as Pose, RootMotion, Skeleton};

/// The frame time every test app uses.
pub const DT: f64 = 1.0 / 60.0;
/// Matrix / transform tolerance.
pub const EPS: f32 = 1e-4;

/// The workspace's `assets/` directory (absolute).
pub fn assets_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets").canonicalize().expect("workspace assets/ directory")
}

/// A headless app with the TroMotion plugin, assets read from `assets/`.
pub fn app() -> App {
    app_with(&assets_dir(), false)
}

/// A headless app reading assets from `root`, optionally watching it.
pub fn app_with(root: &Path, watch: bool) -> App {
    app_with_source(root, watch, false)
}

/// Like [`app_with`]; with `dequantize`, the default asset source reads
/// quantised GLB files with float attributes
/// (`tromotion_bevy::register_dequantizing_asset_source`).
pub fn app_with_source(root: &Path, watch: bool, dequantize: bool) -> App {
    app_with_plugin(root, watch, dequantize, TroMotionPlugin::default())
}

/// Like [`app_with_source`] with the plugin configured as `plugin`.
pub fn app_with_plugin(root: &Path, watch: bool, dequantize: bool, plugin: TroMotionPlugin) -> App {
    app_with_extra(root, watch, dequantize, plugin, |_| {})
}

/// Like [`app_with_plugin`]; `extra` adds more plugins before the app finishes.
pub fn app_with_extra(root: &Path, watch: bool, dequantize: bool, plugin: TroMotionPlugin, extra: impl FnOnce(&mut App)) -> App {
    let mut app = App::new();
    if dequantize {
        tromotion_bevy::register_dequantizing_asset_source(&mut app, &root.to_string_lossy());
    }
    app.add_plugins((
        MinimalPlugins,
        AssetPlugin { file_path: root.to_string_lossy().into_owned(), watch_for_changes_override: Some(watch), ..default() },
        TransformPlugin,
        ImagePlugin::default(),
        MeshPlugin,
        WorldSerializationPlugin,
        // No AnimationPlugin: TroMotion needs none (Bevy's glTF loader only
        // wants one with the `bevy_animation` feature, which loads its clips).
        GltfPlugin::default(),
        plugin,
    ))
    .insert_resource(CompressedImageFormatSupport(CompressedImageFormats::NONE))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(DT)));
    app.add_systems(PostUpdate, record_frames.after(TroMotionSystems::Update).before(TroMotionSystems::Events));
    extra(&mut app);
    app.finish();
    app.cleanup();
    app
}

/// Spawns a character from `glb` (scene 0) driven by the machine at `machine`;
/// `configure` adjusts the animator (writeback, root motion, queued variables).
pub fn spawn_character(app: &mut App, glb: &str, machine: &str, transform: Transform, configure: impl FnOnce(&mut TroMotionAnimator)) -> Entity {
    let server = app.world().resource::<AssetServer>().clone();
    let machine: Handle<StateMachineAsset> = server.load(machine.to_owned());
    spawn_with_machine(app, glb, machine, transform, configure)
}

/// Like [`spawn_character`] with an already created machine handle.
pub fn spawn_with_machine(
    app: &mut App,
    glb: &str,
    machine: Handle<StateMachineAsset>,
    transform: Transform,
    configure: impl FnOnce(&mut TroMotionAnimator),
) -> Entity {
    let server = app.world().resource::<AssetServer>().clone();
    let scene = server.load(GltfAssetLabel::Scene(0).from_asset(glb.to_owned()));
    let gltf: Handle<TroMotionGltf> = server.load(glb.to_owned());
    let mut animator = TroMotionAnimator::new(gltf, machine);
    configure(&mut animator);
    app.world_mut().spawn((WorldAssetRoot(scene), animator, transform, Recorded::default())).id()
}

/// The demo character with the demo machine.
pub fn spawn_demo(app: &mut App, transform: Transform, configure: impl FnOnce(&mut TroMotionAnimator)) -> Entity {
    spawn_character(app, "demo/character.glb", "demo/character.sm.ron", transform, configure)
}

/// Updates until every character is bound, then waits until its clips are
/// compressed (the plugin's default: compression runs on the async compute
/// pool; the bind frame plays exact clips, and the characters move to the
/// compressed machine at the start of the next frame, so tests see one
/// machine from then on); panics with the animators' errors after 200 frames.
pub fn bind(app: &mut App, characters: &[Entity]) {
    for _ in 0..200 {
        app.update();
        if characters.iter().all(|&e| animator(app, e).is_bound()) {
            wait_for_compression(app);
            return;
        }
    }
    let server = app.world().resource::<AssetServer>();
    let errors: Vec<String> = characters
        .iter()
        .map(|&e| {
            let a = animator(app, e);
            let scene = app.world().get::<Children>(e).is_some();
            format!(
                "{e}: error {:?}, glTF {:?}, machine {:?}, scene spawned {scene}",
                a.error(),
                server.load_state(a.gltf.id()),
                server.load_state(a.machine.id())
            )
        })
        .collect();
    panic!("characters not bound after 200 frames: {}", errors.join("; "));
}

/// Waits (without advancing the app's time) until no machine's clips are
/// being compressed: characters move to the compressed machines at the
/// start of the next frame.
pub fn wait_for_compression(app: &mut App) {
    let started = std::time::Instant::now();
    let running = |app: &App| app.world().resource::<tromotion_bevy::MachineCache>().compression_running();
    if !app.world().resource::<tromotion_bevy::MachineCache>().compression_pending() {
        return;
    }
    while running(app) {
        assert!(started.elapsed().as_secs() < 300, "clip compression still running after 300 s");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Runs `n` frames.
pub fn run(app: &mut App, n: usize) {
    for _ in 0..n {
        app.update();
    }
}

pub fn animator(app: &App, e: Entity) -> &TroMotionAnimator {
    app.world().get::<TroMotionAnimator>(e).expect("character has a TroMotionAnimator")
}

/// The runtime of a bound character.
pub fn runtime(app: &App, e: Entity) -> &TroMotionRuntime {
    app.world().get::<TroMotionRuntime>(e).expect("character is bound (has a TroMotionRuntime)")
}

/// World-space skinning matrices of a character in SkinMatrices mode.
pub fn world_skinning(app: &App, e: Entity) -> Option<&[Mat4]> {
    app.world().get::<tromotion_bevy::TroMotionSkin>(e).map(|s| s.world_skinning_matrices()).filter(|w| !w.is_empty())
}

/// Foot placement's feet in the last update.
pub fn feet(app: &App, e: Entity) -> Option<[tromotion_bevy::FootStatus; 2]> {
    runtime(app, e).character().ik().and_then(|ik| ik.feet())
}

pub fn animator_mut(app: &mut App, e: Entity) -> Mut<'_, TroMotionAnimator> {
    app.world_mut().get_mut::<TroMotionAnimator>(e).expect("character has a TroMotionAnimator")
}

pub fn global(app: &App, e: Entity) -> GlobalTransform {
    *app.world().get::<GlobalTransform>(e).expect("entity has a GlobalTransform")
}

pub fn local(app: &App, e: Entity) -> Transform {
    *app.world().get::<Transform>(e).expect("entity has a Transform")
}

/// The joint entity named `name` of a bound character.
pub fn joint_entity(app: &App, character: Entity, name: &str) -> Entity {
    let r = runtime(app, character);
    let j = r.skeleton().joint_index(name).unwrap_or_else(|| panic!("no joint '{name}'"));
    r.joint_entities()[j]
}

/// Largest element difference of two matrices.
pub fn mat_diff(a: Mat4, b: Mat4) -> f32 {
    a.to_cols_array().iter().zip(b.to_cols_array().iter()).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

pub fn assert_mat_eq(a: Mat4, b: Mat4, what: &str) {
    let d = mat_diff(a, b);
    assert!(d < EPS, "{what}: matrices differ by {d}\n  got  {a:?}\n  want {b:?}");
}

pub fn pose_matrix(t: &Pose) -> Mat4 {
    Mat4::from_scale_rotation_translation(t.scale, t.rotation, t.translation)
}

/// What each bound character's update used, frame by frame (recorded right
/// after the update): the frame's `Time` delta and the `speed` variable.
#[derive(Component, Default, Debug, Clone)]
pub struct Recorded {
    pub frames: Vec<RecordedFrame>,
}

#[derive(Debug, Clone, Copy)]
pub struct RecordedFrame {
    pub dt: f32,
    pub speed: Option<f32>,
}

fn record_frames(time: Res<Time>, mut q: Query<(&TroMotionRuntime, &mut Recorded)>) {
    for (runtime, mut rec) in &mut q {
        let speed = match runtime.get("speed") {
            Some(tromotion_core::state_machine::Value::Float(x)) => Some(x),
            _ => None,
        };
        rec.frames.push(RecordedFrame { dt: time.delta_secs(), speed });
    }
}

pub fn recorded(app: &App, e: Entity) -> Vec<RecordedFrame> {
    app.world().get::<Recorded>(e).unwrap().frames.clone()
}

/// The demo character and machine run by the core alone (the core's
/// per-frame path, `CharacterRuntime::run_frame`): the reference the plugin
/// must reproduce.
pub struct CoreSim {
    pub character: CharacterRuntime,
}

impl CoreSim {
    /// The machine on compressed clips, as the plugin plays it by default
    /// (same settings, shells at the farthest skinned vertex, exact tracks
    /// dropped): the same bits as the plugin's.
    pub fn new(glb: &Path, machine_ron: &str) -> Self {
        Self::with_compression(glb, machine_ron, Some(tromotion_core::compress::CompressionSettings::default()))
    }

    /// The machine on exact clips.
    pub fn new_exact(glb: &Path, machine_ron: &str) -> Self {
        Self::with_compression(glb, machine_ron, None)
    }

    fn with_compression(glb: &Path, machine_ron: &str, compression: Option<tromotion_core::compress::CompressionSettings>) -> Self {
        let import = import_file::<GlamBackend>(glb, &ImportOptions::default()).expect("import");
        let skeleton = import.skeletons[0].skeleton.clone();
        let clips: Vec<_> = import.clips.iter().filter(|c| c.skeleton == 0).map(|c| c.clip.clone()).collect();
        let mut machine = StateMachine::from_ron(machine_ron, "character.sm.ron", &skeleton, &clips).unwrap_or_else(|e| panic!("{e}"));
        if let Some(settings) = compression {
            let shells = tromotion_core::gltf::shell_distances(&import, 0, settings.shell_distance_m).expect("shell distances");
            machine.compress_clips_with_shells(&skeleton, &settings, &shells).expect("compress");
            machine.drop_exact_tracks();
        }
        Self { character: CharacterRuntime::with_state_machine(Arc::new(skeleton), Arc::new(machine)) }
    }

    /// The demo character on compressed clips (the plugin's default).
    pub fn demo() -> Self {
        let dir = assets_dir().join("demo");
        let ron = std::fs::read_to_string(dir.join("character.sm.ron")).unwrap();
        Self::new(&dir.join("character.glb"), &ron)
    }

    /// The demo character on exact clips.
    pub fn demo_exact() -> Self {
        let dir = assets_dir().join("demo");
        let ron = std::fs::read_to_string(dir.join("character.sm.ron")).unwrap();
        Self::new_exact(&dir.join("character.glb"), &ron)
    }

    pub fn skeleton(&self) -> &Skeleton {
        self.character.skeleton()
    }
    pub fn machine(&self) -> &StateMachine {
        self.character.state_machine().unwrap().0
    }
    pub fn instance(&self) -> &StateMachineInstance {
        self.character.state_machine().unwrap().1
    }
    pub fn pose(&self) -> &[Pose] {
        self.character.local_pose()
    }
    pub fn model(&self) -> &[Mat4] {
        self.character.local_to_model()
    }
    pub fn set_float(&mut self, name: &str, value: f32) {
        let (machine, instance) = self.character.state_machine_mut().unwrap();
        instance.set_float(machine, name, value).unwrap();
    }
    pub fn set_trigger(&mut self, name: &str) {
        let (machine, instance) = self.character.state_machine_mut().unwrap();
        instance.set_trigger(machine, name).unwrap();
    }

    /// One frame as the plugin runs it (variables already set).
    pub fn step(&mut self, dt: f32) -> RootMotion {
        self.character.run_frame(&FrameInput::new(dt)).unwrap().root_motion
    }

    /// Replays what the app recorded: per frame, set `speed`, then step.
    pub fn replay(&mut self, frames: &[RecordedFrame]) {
        for f in frames {
            if let Some(s) = f.speed {
                self.set_float("speed", s);
            }
            self.step(f.dt);
        }
    }
}

/// Without `../shared`: a printed notice, or under `CI=true` (CI always has
/// `../shared` beside the checkout) a failure, so a broken reference check
/// cannot pass silently.
pub fn missing_shared(what: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but {what} is missing: CI must run with ../shared beside the checkout");
    }
    println!("SKIPPED: {what} not found (../shared is optional outside CI)");
}

/// `/work/shared/assets` (next to the workspace), if present.
pub fn shared_assets() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/assets");
    p.is_dir().then(|| p.canonicalize().unwrap())
}

/// A fresh temporary directory (removed by the caller or left for inspection).
pub fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
    let p = std::env::temp_dir().join(format!("tromotion_bevy_{tag}_{}_{nanos}", std::process::id()));
    std::fs::create_dir_all(&p).unwrap();
    p
}

/// Collects every message of type `M` into a resource.
#[derive(Resource)]
pub struct Collected<M: Clone + Send + Sync + 'static>(pub Vec<M>);

impl<M: Clone + Send + Sync + 'static> Default for Collected<M> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

pub fn collect<M: Message + Clone>(app: &mut App) {
    app.init_resource::<Collected<M>>();
    app.add_systems(Last, |mut reader: MessageReader<M>, mut out: ResMut<Collected<M>>| out.0.extend(reader.read().cloned()));
}

pub fn collected<M: Message + Clone>(app: &App) -> Vec<M> {
    app.world().resource::<Collected<M>>().0.clone()
}

/// The GLB at `path` with its JSON and BIN chunk edited by `edit` (for tests
/// that add morph targets, animated nodes, …, to the demo character).
pub fn edit_glb(path: &Path, edit: impl FnOnce(&mut serde_json::Value, &mut Vec<u8>)) -> Vec<u8> {
    let glb = std::fs::read(path).unwrap();
    let u32_at = |at: usize| u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    let json_len = u32_at(12);
    let mut json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let mut bin = glb[20 + json_len + 8..20 + json_len + 8 + u32_at(20 + json_len)].to_vec();
    edit(&mut json, &mut bin);
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    json["buffers"][0]["byteLength"] = serde_json::json!(bin.len());
    let mut text = serde_json::to_vec(&json).unwrap();
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + text.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// Appends `floats` to the BIN chunk as a new buffer view and accessor
/// (`accessor` without its `bufferView`); returns the accessor index.
pub fn push_f32_accessor(json: &mut serde_json::Value, bin: &mut Vec<u8>, floats: &[f32], mut accessor: serde_json::Value) -> usize {
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let views = json["bufferViews"].as_array_mut().unwrap();
    views.push(serde_json::json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": floats.len() * 4 }));
    bin.extend(floats.iter().flat_map(|x| x.to_le_bytes()));
    accessor["bufferView"] = serde_json::json!(views.len() - 1);
    let list = json["accessors"].as_array_mut().unwrap();
    list.push(accessor);
    list.len() - 1
}

/// Adds a sampler (keys `times`, values `values` of glTF type `ty`) and a
/// channel on `node`'s `path` to the animation named `animation`.
pub fn add_channel(json: &mut serde_json::Value, bin: &mut Vec<u8>, animation: &str, node: usize, path: &str, times: &[f32], ty: &str, values: &[f32]) {
    let max = times.iter().cloned().fold(0.0, f32::max);
    let input =
        push_f32_accessor(json, bin, times, serde_json::json!({ "componentType": 5126, "count": times.len(), "type": "SCALAR", "min": [0.0], "max": [max] }));
    let count = if ty == "SCALAR" { values.len() } else { values.len() / if ty == "VEC4" { 4 } else { 3 } };
    let output = push_f32_accessor(json, bin, values, serde_json::json!({ "componentType": 5126, "count": count, "type": ty }));
    let anim = json["animations"].as_array_mut().unwrap().iter_mut().find(|a| a["name"] == animation).unwrap();
    let samplers = anim["samplers"].as_array_mut().unwrap();
    samplers.push(serde_json::json!({ "input": input, "output": output }));
    let s = samplers.len() - 1;
    anim["channels"].as_array_mut().unwrap().push(serde_json::json!({ "sampler": s, "target": { "node": node, "path": path } }));
}
