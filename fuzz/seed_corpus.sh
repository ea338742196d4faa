#!/usr/bin/env bash
# Seeds fuzz/corpus/gltf_import/ with the project's demo asset and the
# third-party sample files in shared/assets, and fuzz/corpus/state_machine_ron/
# with the demo state machine and the hand-written fuzz/seeds/state_machine_ron/.
# The corpus directories are gitignored: never commit third-party files.
#
# Usage (from the workspace root or anywhere): bash fuzz/seed_corpus.sh [ASSET_DIR...]
# Default ASSET_DIR: ../shared/assets relative to the workspace root
# (/work/shared/assets on the project machines).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
corpus="$root/fuzz/corpus/gltf_import"
mkdir -p "$corpus"
dirs=("$@")
if [ ${#dirs[@]} -eq 0 ]; then
    dirs=("$root/../shared/assets")
fi
copied=0
copy() {
    # Files may be in the middle of being regenerated: copy only complete, non-empty ones.
    if [ -s "$1" ]; then
        install -m 644 "$1" "$corpus/seed_$(basename "$1")"
        copied=$((copied + 1))
    else
        echo "skipping missing or empty $1" >&2
    fi
}
copy "$root/assets/demo/character.glb"
for dir in "${dirs[@]}"; do
    for f in "$dir"/*.glb "$dir"/*.gltf; do
        [ -e "$f" ] || continue
        copy "$f"
    done
done
echo "seeded $copied files into $corpus"
# Generated files for what the samples lack: KHR_mesh_quantization (every
# integer type) and morph targets with weights channels.
TROMOTION_FUZZ_SEEDS="$corpus" cargo test -q --manifest-path "$root/Cargo.toml" -p tromotion_core --test quantized_mesh --test morph >/dev/null
echo "generated $(ls "$corpus" | grep -c -e quantized -e morph) quantised / morph seeds into $corpus"

# state_machine_ron: the demo machine plus the hand-written variants.
corpus="$root/fuzz/corpus/state_machine_ron"
mkdir -p "$corpus"
copied=0
copy "$root/assets/demo/character.sm.ron"
for f in "$root"/fuzz/seeds/state_machine_ron/*.ron; do
    [ -e "$f" ] || continue
    copy "$f"
done
echo "seeded $copied files into $corpus"
