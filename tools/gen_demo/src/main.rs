//! Writes the demo character: `cargo run -p tromotion_gen_demo [-- OUTPUT.glb]`.

use std::path::PathBuf;

fn main() {
    let path = std::env::args_os().nth(1).map_or_else(
        || PathBuf::from(tromotion_gen_demo::DEFAULT_OUTPUT),
        PathBuf::from,
    );
    let bytes = tromotion_gen_demo::generate();
    if let Some(dir) = path.parent() {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("error: cannot create {}: {e}", dir.display());
            std::process::exit(1);
        }
    }
    if let Err(e) = std::fs::write(&path, &bytes) {
        eprintln!("error: cannot write {}: {e}", path.display());
        std::process::exit(1);
    }
    println!("wrote {} ({} bytes)", path.display(), bytes.len());
}
