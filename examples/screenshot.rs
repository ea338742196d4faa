//! Renders the demo character headlessly (no window; works without a GPU on
//! Mesa's lavapipe software Vulkan) into a 640x480 image at a few moments of a
//! scripted run — idle, walking mid-stride, jump apex, waving — saves them as
//! PNGs, then checks the pictures: the character lies inside the frame, and the
//! poses differ from the idle picture (the skinned mesh really deforms).
//! Prints the numbers and exits non-zero when a check fails.
//!
//! `cargo run --features render --example screenshot -- [--out DIR] [--writeback globals|skin-matrices|transforms]`
//! (`skin-matrices` checks the render-world path that writes Bevy's skin
//! uniforms directly)
//! (default `target/screenshots/`), or `tools/screenshots.sh`.
//!
//! Time is a fixed manual step, so every run renders the same frames. Root
//! motion is reported, not applied, so the walking character stays in frame.
//! Each picture is taken with the animator paused for a few frames, so the
//! captured frame shows exactly the pose that was measured.

use bevy::app::PluginsState;
use bevy::camera::RenderTarget;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::light::CascadeShadowConfigBuilder;
use bevy::prelude::*;
use bevy::render::pipelined_rendering::PipelinedRenderingPlugin;
use bevy::render::render_resource::TextureFormat;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::render::RenderPlugin;
use bevy::time::TimeUpdateStrategy;
use bevy::window::ExitCondition;
use bevy::winit::WinitPlugin;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use tromotion::bevy::{AnimationLod, LodSettings, RootMotionTarget, TroMotionAnimator, TroMotionPlugin, TroMotionRuntime, WritebackMode};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
/// Fixed simulation step (seconds).
const DT: f32 = 1.0 / 60.0;
/// Clear colour: a pale sky blue, distinct from the character's colours.
const CLEAR: Color = Color::srgb(0.62, 0.74, 0.86);
/// A pixel "differs" when its summed |ΔR|+|ΔG|+|ΔB| (0..765) exceeds this.
const PIXEL_THRESHOLD: u32 = 30;
/// Minimum fraction of pixels that must change between idle and another pose.
const MIN_POSE_DIFF: f64 = 0.01;
/// Give up after this much wall-clock time.
const WALL_LIMIT: Duration = Duration::from_secs(600);

/// One captured picture (RGB8, row-major).
struct Shot {
    name: String,
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

#[derive(Resource, Default)]
struct Shots(Vec<Shot>);

/// The render target every camera frame goes to.
#[derive(Resource)]
struct Target(Handle<Image>);

#[derive(Component)]
struct Character;

/// A second character outside the camera's view (for `pause_when_hidden`).
#[derive(Component)]
struct Offscreen;

fn main() -> ExitCode {
    let (out, mode) = match parse_args() {
        Ok(parsed) => parsed,
        Err(e) => {
            eprintln!("{e}\nusage: screenshot [--out DIR] [--writeback globals|skin-matrices|transforms]");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("cannot create {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    match run(&out, mode) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn parse_args() -> Result<(PathBuf, WritebackMode), String> {
    let mut out = PathBuf::from("target/screenshots");
    let mut mode = WritebackMode::default();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = args.next().ok_or("--out needs a directory")?.into(),
            "--writeback" => {
                mode = match args.next().as_deref() {
                    Some("globals") => WritebackMode::GlobalTransforms,
                    Some("skin-matrices") => WritebackMode::SkinMatrices,
                    Some("transforms") => WritebackMode::Transforms,
                    other => return Err(format!("--writeback: unknown mode {other:?} (globals, skin-matrices, transforms)")),
                }
            }
            "-h" | "--help" => return Err("renders the demo character headlessly and checks the pictures".into()),
            other => return Err(format!("unknown argument '{other}'")),
        }
    }
    Ok((out, mode))
}

fn build_app() -> App {
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .build()
            .set(AssetPlugin { file_path: concat!(env!("CARGO_MANIFEST_DIR"), "/assets").into(), watch_for_changes_override: Some(false), ..default() })
            // No window at all: the camera renders into an image.
            .set(WindowPlugin { primary_window: None, exit_condition: ExitCondition::DontExit, ..default() })
            // Otherwise the first frames render nothing while pipelines compile.
            .set(RenderPlugin { synchronous_pipeline_compilation: true, ..default() })
            .disable::<WinitPlugin>()
            // Render each frame within its own `app.update()`: what is captured is
            // the state the main world had in that update.
            .disable::<PipelinedRenderingPlugin>(),
    )
    .add_plugins(TroMotionPlugin::default())
    .insert_resource(ClearColor(CLEAR))
    .insert_resource(GlobalAmbientLight { color: Color::WHITE, brightness: 250.0, ..default() })
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f32(DT)))
    .init_resource::<Shots>();
    // What `App::run` would do before the first update (the renderer starts
    // asynchronously).
    while app.plugins_state() == PluginsState::Adding {
        bevy::tasks::tick_global_task_pools_on_main_thread();
    }
    app.finish();
    app.cleanup();
    app
}

fn spawn_stage(world: &mut World) {
    let target = world.resource_mut::<Assets<Image>>().add(Image::new_target_texture(WIDTH, HEIGHT, TextureFormat::Rgba8UnormSrgb, None));
    world.insert_resource(Target(target.clone()));
    let ground = world.resource_mut::<Assets<Mesh>>().add(Plane3d::default().mesh().size(8.0, 8.0));
    let ground_material = world.resource_mut::<Assets<StandardMaterial>>().add(StandardMaterial { base_color: Color::srgb(0.42, 0.45, 0.40), perceptual_roughness: 0.95, ..default() });
    world.spawn((Mesh3d(ground), MeshMaterial3d(ground_material)));
    world.spawn((
        DirectionalLight { illuminance: 4_000.0, shadow_maps_enabled: true, ..default() },
        CascadeShadowConfigBuilder { num_cascades: 1, minimum_distance: 0.1, maximum_distance: 12.0, ..default() }.build(),
        Transform::from_xyz(2.0, 6.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    // The character is ~1.8 m tall and faces +Z: a three-quarter front view
    // with room above for the jump and the raised arm.
    world.spawn((
        Camera3d::default(),
        // The default (TonyMcMapface) needs the `tonemapping_luts` feature.
        Tonemapping::None,
        RenderTarget::from(target),
        Transform::from_xyz(2.0, 1.4, 3.1).looking_at(Vec3::new(0.0, 1.05, 0.0), Vec3::Y),
    ));
}

fn spawn_character(world: &mut World, mode: WritebackMode) {
    let assets = world.resource::<AssetServer>().clone();
    world.spawn((
        Character,
        WorldAssetRoot(assets.load(GltfAssetLabel::Scene(0).from_asset("demo/character.glb"))),
        TroMotionAnimator::new(assets.load("demo/character.glb"), assets.load("demo/character.sm.ron")).with_root_motion(RootMotionTarget::Report).with_writeback(mode),
        Transform::default(),
    ));
}

/// Drives the app one fixed step at a time.
struct Driver {
    app: App,
    out: PathBuf,
    frames: u64,
    started: Instant,
    /// Simulated seconds since the character bound.
    t: f32,
}

impl Driver {
    fn step(&mut self) -> Result<(), String> {
        self.app.update();
        self.frames += 1;
        if self.started.elapsed() > WALL_LIMIT {
            return Err(format!("gave up after {:?} ({} frames)", WALL_LIMIT, self.frames));
        }
        Ok(())
    }

    fn animator(&mut self) -> Mut<'_, TroMotionAnimator> {
        let world = self.app.world_mut();
        let mut q = world.query_filtered::<&mut TroMotionAnimator, With<Character>>();
        q.single_mut(world).expect("one character")
    }

    /// The character's model matrices (`None` until bound).
    fn model_matrices(&mut self) -> Option<Vec<Mat4>> {
        let world = self.app.world_mut();
        let mut q = world.query_filtered::<&TroMotionRuntime, With<Character>>();
        q.single(world).ok().map(|r| r.model_matrices().to_vec())
    }

    /// Advances the animation one step.
    fn advance(&mut self) -> Result<(), String> {
        self.step()?;
        self.t += DT;
        Ok(())
    }

    fn advance_for(&mut self, seconds: f32) -> Result<(), String> {
        let end = self.t + seconds;
        while self.t + DT * 0.5 < end {
            self.advance()?;
        }
        Ok(())
    }

    /// A joint's position in the character's frame.
    fn joint_position(&mut self, name: &str) -> Vec3 {
        let world = self.app.world_mut();
        let mut q = world.query_filtered::<&TroMotionRuntime, With<Character>>();
        let Ok(runtime) = q.single(world) else { return Vec3::ZERO };
        runtime.skeleton().joint_index(name).map_or(Vec3::ZERO, |j| runtime.model_matrices()[j].w_axis.truncate())
    }

    /// Advances until `metric` passes a local maximum (after `min_time`
    /// seconds), or `max_time` seconds have passed. Returns whether a maximum
    /// was found; the pose is then one step past it.
    fn advance_to_peak(&mut self, min_time: f32, max_time: f32, mut metric: impl FnMut(&mut Self) -> f32) -> Result<bool, String> {
        let start = self.t;
        let mut prev = metric(self);
        let mut rising = false;
        while self.t - start < max_time {
            self.advance()?;
            let m = metric(self);
            if m > prev + 1e-5 {
                rising = true;
            } else if m < prev - 1e-5 {
                if rising && self.t - start >= min_time {
                    return Ok(true);
                }
                rising = false;
            }
            prev = m;
        }
        Ok(false)
    }

    /// Captures the current frame as `name.png` (animation paused meanwhile).
    fn capture(&mut self, name: &str) -> Result<(), String> {
        let has_character = self.app.world_mut().query::<&Character>().iter(self.app.world()).next().is_some();
        if has_character {
            self.animator().paused = true;
        }
        // A couple of frames with the pose held, so nothing is still in flight.
        for _ in 0..2 {
            self.step()?;
        }
        let before = self.app.world().resource::<Shots>().0.len();
        let target = self.app.world().resource::<Target>().0.clone();
        let path = self.out.join(format!("{name}.png"));
        let shot_name = name.to_owned();
        self.app.world_mut().spawn(Screenshot::image(target)).observe(move |captured: On<ScreenshotCaptured>, mut shots: ResMut<Shots>| {
            let rgb = match captured.image.clone().try_into_dynamic() {
                Ok(image) => image.to_rgb8(),
                Err(e) => {
                    error!("cannot convert the screenshot: {e}");
                    return;
                }
            };
            if let Err(e) = rgb.save(&path) {
                error!("cannot save {}: {e}", path.display());
            }
            shots.0.push(Shot { name: shot_name.clone(), width: rgb.width(), height: rgb.height(), rgb: rgb.into_raw() });
        });
        let mut waited = 0;
        while self.app.world().resource::<Shots>().0.len() == before {
            self.step()?;
            waited += 1;
            if waited > 120 {
                return Err(format!("screenshot '{name}' never arrived"));
            }
        }
        if has_character {
            self.animator().paused = false;
        }
        println!("captured {name:<10} t = {:5.2} s  -> {}", self.t, self.out.join(format!("{name}.png")).display());
        Ok(())
    }
}

fn run(out: &Path, mode: WritebackMode) -> Result<bool, String> {
    let started = Instant::now();
    let mut d = Driver { app: build_app(), out: out.to_owned(), frames: 0, started, t: 0.0 };
    spawn_stage(d.app.world_mut());
    // The empty stage first: the reference for "which pixels are the character".
    for _ in 0..3 {
        d.step()?;
    }
    d.capture("background")?;

    println!("writeback mode: {mode:?}");
    spawn_character(d.app.world_mut(), mode);
    while !d.animator().is_bound() {
        if let Some(e) = d.animator().error() {
            return Err(format!("the character did not bind: {e}"));
        }
        d.step()?;
        if d.frames > 600 {
            return Err("the character did not bind within 600 frames".into());
        }
    }
    let setup = started.elapsed();
    println!("bound after {} frames ({:.1} s wall)", d.frames, setup.as_secs_f32());

    // Idle at t = 0.5 s.
    d.advance_for(0.5)?;
    d.capture("idle")?;

    // Walk; mid-stride = feet furthest apart (after a second of walking).
    d.animator().set_float("speed", 1.4).map_err(|e| e.to_string())?;
    let stride = d.advance_to_peak(1.0, 2.5, |d| {
        let (l, r) = (d.joint_position("foot.L"), d.joint_position("foot.R"));
        (l.z - r.z).abs()
    })?;
    let feet = (d.joint_position("foot.L").z - d.joint_position("foot.R").z).abs();
    println!("walk: feet {feet:.2} m apart{}", if stride { "" } else { " (no stride peak found)" });
    d.capture("walk")?;

    // Stop, settle, jump; the apex = highest hips.
    d.animator().set_float("speed", 0.0).map_err(|e| e.to_string())?;
    d.advance_for(0.6)?;
    let hips_rest = d.joint_position("hips").y;
    d.animator().set_trigger("jump").map_err(|e| e.to_string())?;
    let apex = d.advance_to_peak(0.0, 1.5, |d| {
        let y = d.joint_position("hips").y;
        // Ignore wiggles below 5 cm above rest (the crouch before take-off).
        if y > hips_rest + 0.05 {
            y
        } else {
            hips_rest
        }
    })?;
    let hips = d.joint_position("hips").y;
    println!("jump: hips {:.2} m above rest{}", hips - hips_rest, if apex { "" } else { " (no apex found)" });
    d.capture("jump")?;

    // Back on the ground, wave; capture with the right hand highest.
    d.advance_for(1.5)?;
    d.animator().set_bool("waving", true).map_err(|e| e.to_string())?;
    let wave = d.advance_to_peak(0.5, 2.5, |d| d.joint_position("hand.R").y)?;
    let hand = d.joint_position("hand.R").y;
    println!("wave: right hand at {hand:.2} m{}", if wave { "" } else { " (no peak found)" });
    d.capture("wave")?;

    // In every mode: SkinMatrices mode computes the skinned meshes' bounds
    // from the skinning matrices, so frustum culling works there too.
    let lod = check_pause_when_hidden(&mut d, mode)?;

    println!("rendered {} frames in {:.1} s wall", d.frames, started.elapsed().as_secs_f32());
    let shots = std::mem::take(&mut d.app.world_mut().resource_mut::<Shots>().0);
    Ok(check(&shots) & stride & apex & wave & lod)
}

/// Level of detail with `pause_when_hidden`: a character no camera sees pauses
/// (its pose holds), while the visible one keeps animating.
fn check_pause_when_hidden(d: &mut Driver, mode: WritebackMode) -> Result<bool, String> {
    {
        let world = d.app.world_mut();
        world.resource_mut::<LodSettings>().pause_when_hidden = true;
        let assets = world.resource::<AssetServer>().clone();
        world.spawn((
            Offscreen,
            WorldAssetRoot(assets.load(GltfAssetLabel::Scene(0).from_asset("demo/character.glb"))),
            TroMotionAnimator::new(assets.load("demo/character.glb"), assets.load("demo/character.sm.ron")).with_root_motion(RootMotionTarget::Report).with_writeback(mode),
            Transform::from_xyz(200.0, 0.0, 0.0),
            AnimationLod::default(),
        ));
        let mut q = world.query_filtered::<Entity, With<Character>>();
        let visible = q.single(world).map_err(|e| e.to_string())?;
        world.entity_mut(visible).insert(AnimationLod::default());
    }
    let offscreen = |d: &mut Driver| {
        let world = d.app.world_mut();
        let mut q = world.query_filtered::<(&mut TroMotionAnimator, Option<&TroMotionRuntime>), With<Offscreen>>();
        q.single_mut(world).map(|(mut a, r)| {
            let _ = a.set_float("speed", 1.4);
            r.map(|r| r.model_matrices().to_vec())
        })
    };
    while offscreen(d).map_err(|e| e.to_string())?.is_none() {
        d.step()?;
    }
    let _ = d.animator().set_float("speed", 1.4);
    d.advance_for(0.2)?;
    let (hidden_before, visible_before) = (offscreen(d).map_err(|e| e.to_string())?, d.model_matrices());
    d.advance_for(0.5)?;
    let (hidden_after, visible_after) = (offscreen(d).map_err(|e| e.to_string())?, d.model_matrices());
    let moved = |a: &Option<Vec<Mat4>>, b: &Option<Vec<Mat4>>| match (a, b) {
        (Some(a), Some(b)) => a.iter().zip(b).map(|(x, y)| (x.w_axis - y.w_axis).length()).fold(0.0f32, f32::max),
        _ => f32::NAN,
    };
    let (hidden_moved, visible_moved) = (moved(&hidden_before, &hidden_after), moved(&visible_before, &visible_after));
    let ok = hidden_moved == 0.0 && visible_moved > 0.01;
    println!(
        "check (c): pause_when_hidden: off-screen joints moved {hidden_moved:.4} m (need 0), visible joints moved {visible_moved:.3} m (need > 0.01)  {}",
        if ok { "ok" } else { "FAILED" }
    );
    Ok(ok)
}

/// Number of differing pixels between two pictures, and the mask.
fn diff(a: &Shot, b: &Shot) -> (usize, Vec<bool>) {
    let mask: Vec<bool> = a.rgb.chunks_exact(3).zip(b.rgb.chunks_exact(3)).map(|(p, q)| p.iter().zip(q).map(|(&x, &y)| (x as i32 - y as i32).unsigned_abs()).sum::<u32>() > PIXEL_THRESHOLD).collect();
    (mask.iter().filter(|&&m| m).count(), mask)
}

fn check(shots: &[Shot]) -> bool {
    let get = |name: &str| shots.iter().find(|s| s.name == name);
    let (Some(background), Some(idle)) = (get("background"), get("idle")) else {
        println!("FAIL: missing pictures");
        return false;
    };
    let (w, h) = (background.width as usize, background.height as usize);
    let total = (w * h) as f64;
    let mut ok = true;
    if shots.iter().any(|s| s.width as usize != w || s.height as usize != h) {
        println!("FAIL: pictures of different sizes");
        return false;
    }
    println!("\ncheck (a): character inside the frame (pixels differing from the empty stage)");
    for shot in shots.iter().filter(|s| s.name != "background") {
        let (count, mask) = diff(background, shot);
        let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
        for (i, _) in mask.iter().enumerate().filter(|(_, &m)| m) {
            let (x, y) = (i % w, i / w);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        let fraction = count as f64 / total;
        let inside = count > 0 && x0 > 0 && y0 > 0 && x1 < w - 1 && y1 < h - 1;
        let box_fraction = if count > 0 { ((x1 - x0 + 1) * (y1 - y0 + 1)) as f64 / total } else { 0.0 };
        let sensible = fraction >= 0.01 && (0.03..=0.6).contains(&box_fraction) && (y1 - y0 + 1) >= h / 5;
        let pass = inside && sensible;
        ok &= pass;
        println!(
            "  {:<6} {:6} px ({:5.2}%), box x {x0}..{x1} y {y0}..{y1} ({:5.2}% of the frame){}{}",
            shot.name,
            count,
            100.0 * fraction,
            100.0 * box_fraction,
            if inside { "" } else { " TOUCHES THE BORDER" },
            if pass { "  ok" } else { "  FAIL" },
        );
    }
    println!("check (b): the skinned mesh deforms (pixels differing from idle, need > {:.1}%)", 100.0 * MIN_POSE_DIFF);
    for shot in shots.iter().filter(|s| s.name != "background" && s.name != "idle") {
        let (count, _) = diff(idle, shot);
        let fraction = count as f64 / total;
        let pass = fraction > MIN_POSE_DIFF;
        ok &= pass;
        println!("  idle vs {:<6} {:6} px ({:5.2}%){}", shot.name, count, 100.0 * fraction, if pass { "  ok" } else { "  FAIL" });
    }
    println!("{}", if ok { "all checks passed" } else { "CHECKS FAILED" });
    ok
}
