//! The per-frame path (sample -> local-to-model -> skinning matrices, plus CPU
//! skinning) allocates nothing: counted with a global allocator.

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use tromotion_core::glam::{Mat4, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn per_frame_path_allocates_nothing() {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = &import.skeletons[0].skeleton;
    let n = skeleton.joint_count();
    let mesh = &import.meshes[0].mesh;
    let mut ctx = SamplingContext::new(import.clips.iter().map(|c| c.clip.track_count()).max().unwrap());
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![Mat4::IDENTITY; n];
    let mut skinning = vec![Mat4::IDENTITY; n];
    let mut positions = vec![Vec3::ZERO; mesh.vertex_count()];
    let mut normals = vec![Vec3::ZERO; mesh.vertex_count()];

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut frames = 0;
    // Every clip (switching clips rebinds the context), forward, reverse and seeking.
    for clip in &import.clips {
        for i in (0..240).chain((0..240).rev()).chain([7, 3, 200, 1]) {
            let time = i as f32 / 60.0;
            SamplingJob { skeleton, clip: &clip.clip, time_seconds: time, loop_mode: LoopMode::Repeat, context: &mut ctx, output: &mut pose }.run().unwrap();
            LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
            SkinningMatricesJob { skeleton, local_to_model: &model, output: &mut skinning }.run().unwrap();
            CpuSkinningJob { skinning_matrices: &skinning, mesh, out_positions: &mut positions, out_normals: Some(&mut normals) }.run().unwrap();
            frames += 1;
        }
    }
    let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert_eq!(allocations, 0, "{allocations} allocations over {frames} frames");
    assert!(frames > 2000);
    // The loop really computed something.
    assert!(positions.iter().any(|p| *p != Vec3::ZERO));
}
