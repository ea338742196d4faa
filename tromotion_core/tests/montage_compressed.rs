//! A montage character on compressed clips
//! ([`CharacterDriver::compressed_montage`]) follows the same montage on
//! exact clips within the compression bound, with the same events and root
//! motion, in less clip memory.

mod support;

use std::sync::Arc;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

fn clip_bytes(driver: &CharacterDriver) -> usize {
    match driver {
        CharacterDriver::Montage { clips, compressed, .. } => {
            clips.iter().map(Clip::memory_bytes).sum::<usize>() + compressed.iter().flatten().map(CompressedClip::memory_bytes).sum::<usize>()
        }
        CharacterDriver::StateMachine { .. } => unreachable!("a montage driver"),
    }
}

#[test]
fn compressed_montage_follows_the_exact_one() {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = Arc::new(import.skeletons[0].skeleton.clone());
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let index = |name: &str| clips.iter().position(|c| c.name() == name).unwrap_or_else(|| panic!("no clip {name}"));
    // Walk (root motion extracted), then the cubic Jump, then Wave, looping.
    let definition = MontageDefinition {
        sections: ["Walk", "Jump", "Wave"].map(|n| MontageSection::clip(index(n))).to_vec(),
        loop_mode: Some(LoopMode::Repeat),
        root_motion: RootMotionMode::Extract,
        root_joint: None,
    };
    let montage = Arc::new(Montage::new(definition, &skeleton, &clips).unwrap());
    let settings = CompressionSettings::default();
    let exact_driver = CharacterDriver::montage(montage.clone(), Arc::from(clips.clone()));
    let (driver, reports) = CharacterDriver::compressed_montage(montage, &clips, &skeleton, &settings).unwrap();
    let kept: Vec<&str> = reports.iter().filter(|r| !r.precision_met).map(|r| r.clip.as_str()).collect();
    assert!(kept.is_empty(), "every clip meets the bound, the cubic Jump too: {kept:?}");
    let (exact_bytes, compressed_bytes) = (clip_bytes(&exact_driver), clip_bytes(&driver));
    println!("montage clips: {exact_bytes} bytes exact, {compressed_bytes} compressed");
    assert!(compressed_bytes < exact_bytes);
    let bound = reports.iter().filter(|r| r.precision_met).map(|r| r.error.max_error_m).fold(settings.precision_m, f32::max);
    let mut exact = CharacterRuntime::new(skeleton.clone(), exact_driver);
    let mut compressed = CharacterRuntime::new(skeleton.clone(), driver);
    let (mut worst, mut travelled, mut events) = (0.0f32, 0.0f32, 0);
    for frame in 0..400 {
        let a = exact.run_frame(&FrameInput::new(1.0 / 60.0)).unwrap();
        let (ma, ea, xa) = (a.root_motion, a.events.to_vec(), a.local_to_model.to_vec());
        let b = compressed.run_frame(&FrameInput::new(1.0 / 60.0)).unwrap();
        assert_eq!(ma, b.root_motion, "root motion differs at frame {frame}");
        assert_eq!(ea, b.events, "events differ at frame {frame}");
        for (p, q) in xa.iter().zip(b.local_to_model) {
            worst = worst.max(p.w_axis.truncate().distance(q.w_axis.truncate()));
        }
        travelled += ma.translation.length();
        events += ea.len();
    }
    println!("worst joint distance {worst:.2e} m (bound {bound:.2e}), travelled {travelled:.2} m, {events} events");
    assert!(travelled > 1.0, "the montage's root motion did not move ({travelled} m)");
    assert!(worst <= bound, "compressed montage is {worst} m from the exact one (bound {bound} m)");
    assert!(worst > 0.0, "the compressed montage gave the exact pose bit for bit: was it compressed?");
}
