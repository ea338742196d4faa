#!/usr/bin/env bash
# Runs every benchmark of BENCHMARKS.md and regenerates its tables and plots.
#
#   tools/bench.sh            # everything (about 15 min here, plus first builds)
#   tools/bench.sh core       # criterion suites only
#   tools/bench.sh bevy       # the Bevy crowd comparison only
#
# Results: target/criterion (criterion), bench-results/ (Bevy CSV/Markdown,
# memory tables), docs/bench/ (PNG plots + tables.md from tools/bench_report).
# Run on an otherwise idle machine: no other build or benchmark at the same time.
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-all}"
mkdir -p bench-results docs/bench

if [[ "$what" == all || "$what" == core ]]; then
  rm -rf target/criterion  # no stale groups in the report
  for bench in jobs crowd ik retarget; do
    if [[ -f "tromotion_core/benches/$bench.rs" ]]; then
      cargo bench -p tromotion_core --bench "$bench" 2>&1 | tee "bench-results/$bench.log" | grep -E "^[a-z_0-9]+/|thrpt:" || true
    fi
  done
  cargo run --release -q -p tromotion_cli -- memory assets/demo/character.glb --machine assets/demo/character.sm.ron > bench-results/memory-demo.md
  for model in RobotExpressive Fox; do
    if [[ -f "../shared/assets/$model.glb" ]]; then
      cargo run --release -q -p tromotion_cli -- memory "../shared/assets/$model.glb" > "bench-results/memory-$model.md"
    fi
  done
fi

if [[ "$what" == all || "$what" == bevy ]]; then
  cargo build --release --example bench_bevy --features bevy_animation
  target/release/examples/bench_bevy --count 100,1000,5000 --frames 300 --warmup 60 --repeat 3 \
    --csv bench-results/bevy.csv > bench-results/bevy.md 2> bench-results/bevy.log
  cat bench-results/bevy.md
fi

cargo run --release --manifest-path tools/bench_report/Cargo.toml -- \
  --criterion target/criterion --bevy bench-results/bevy.csv --out docs/bench
