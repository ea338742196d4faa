#!/usr/bin/env bash
# Renders the demo character without a GPU (Mesa lavapipe software Vulkan,
# headless render-to-image) and checks the pictures: see examples/screenshot.rs.
#   tools/screenshots.sh [--out DIR]     (default target/screenshots)
# Extra arguments go to the example; exits with its status.
set -euo pipefail
cd "$(dirname "$0")/.."

# Software Vulkan (lavapipe) + Xvfb; installed once (apt-get, idempotent).
missing=()
for pkg in mesa-vulkan-drivers xvfb; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if ((${#missing[@]})); then
    echo "installing ${missing[*]}" >&2
    sudo_cmd=()
    [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
    "${sudo_cmd[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}"
fi

# wgpu/winit warn without it.
if [[ -z "${XDG_RUNTIME_DIR:-}" ]]; then
    export XDG_RUNTIME_DIR="/tmp/xdg-runtime-$(id -u)"
    mkdir -p "$XDG_RUNTIME_DIR"
    chmod 700 "$XDG_RUNTIME_DIR"
fi

args=("$@")
if ((${#args[@]})); then
    cargo run --features render --example screenshot -- "${args[@]}"
    exit $?
fi
# Default: the default writeback mode, then the direct skin-uniform path.
status=0
cargo run --features render --example screenshot -- --out target/screenshots || status=$?
cargo run --features render --example screenshot -- --out target/screenshots/skin-matrices --writeback skin-matrices || status=$?
for shot in idle walk jump wave; do
    if cmp -s "target/screenshots/$shot.png" "target/screenshots/skin-matrices/$shot.png"; then
        echo "$shot: SkinMatrices picture identical to the default mode's"
    else
        echo "FAIL: $shot: SkinMatrices picture differs from the default mode's (see target/screenshots/skin-matrices)"
        status=1
    fi
done
exit $status
