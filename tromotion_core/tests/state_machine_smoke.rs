//! Smoke test: the shipped demo machine loads, validates and plays.

mod support;

use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::*;
use tromotion_core::*;

#[test]
fn demo_machine_loads_and_runs() {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.sm.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let machine = StateMachine::from_ron(&text, "character.sm.ron", skeleton, &clips).unwrap_or_else(|e| panic!("{e}"));
    assert!(machine.warnings().is_empty(), "{:?}", machine.warnings());
    let mut instance = StateMachineInstance::new(&machine);
    let mut context = StateMachineContext::new(&machine, skeleton);
    let mut pose = skeleton.rest_pose().to_vec();
    let mut events = EventBuffer::with_capacity(32);
    instance.set_float(&machine, "speed", 1.4).unwrap();
    for frame in 0..120 {
        events.clear();
        if frame == 30 {
            instance.set_trigger(&machine, "jump").unwrap();
        }
        instance.update(&machine, skeleton, 1.0 / 60.0, &mut events);
        instance.evaluate(&machine, skeleton, &mut context, &mut pose).unwrap();
        for e in events.events() {
            println!("{frame}: {:?}", e.kind);
        }
    }
    println!("{:?}", instance.layer_status(0));
}
