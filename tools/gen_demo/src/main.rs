//! Writes the demo characters: `cargo run -p tromotion_gen_demo [-- OUTPUT_DIR]`
//! (default `assets/demo/`): `character.glb` and `robot.glb`.

use std::path::PathBuf;

fn main() {
    let dir = std::env::args_os().nth(1).map_or_else(
        || PathBuf::from(tromotion_gen_demo::DEFAULT_DIR),
        PathBuf::from,
    );
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!("error: cannot create {}: {e}", dir.display());
        std::process::exit(1);
    }
    for (name, generate) in tromotion_gen_demo::FILES {
        let path = dir.join(name);
        let bytes = generate();
        if let Err(e) = std::fs::write(&path, &bytes) {
            eprintln!("error: cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        println!("wrote {} ({} bytes)", path.display(), bytes.len());
    }
}
