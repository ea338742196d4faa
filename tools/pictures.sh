#!/usr/bin/env bash
# Regenerates the state-machine pictures in docs/images/ with the project's
# own CLI (no Bevy, no GPU): the demo machine's graph (SVG and Graphviz dot)
# and the plot of the demo script's run. The screenshots of the rendered
# character come from tools/screenshots.sh.
#   tools/pictures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p tromotion_cli
bin=target/release/tromotion
mkdir -p docs/images
"$bin" graph assets/demo/character.sm.ron > docs/images/demo-machine.svg
"$bin" graph assets/demo/character.sm.ron --format dot > docs/images/demo-machine.dot
echo "wrote docs/images/demo-machine.svg, docs/images/demo-machine.dot"
"$bin" simulate assets/demo/character.sm.ron --model assets/demo/character.glb \
    --script assets/demo/walk_jump_wave.script.ron --seconds 8 --plot docs/images/demo-run.png
