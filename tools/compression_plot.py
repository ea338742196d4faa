#!/usr/bin/env python3
"""Bytes against error for `tromotion compress` at several precision settings.

Runs the release CLI on every shared asset (../shared/assets) at each
precision, then writes docs/compression.svg (compressed bytes / glTF bytes
against the measured maximum error, log-log) and prints a Markdown table.
Usage: python3 tools/compression_plot.py [--cli target/release/tromotion]
"""
import json, math, os, subprocess, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CLI = sys.argv[sys.argv.index("--cli") + 1] if "--cli" in sys.argv else os.path.join(ROOT, "target/release/tromotion")
ASSETS = os.path.join(ROOT, "../shared/assets")
MODELS = ["RobotExpressive.glb", "Fox.glb", "Alien_Scolitex.glb", "RiggedFigure.glb", "girl.glb", "SimpleSkin.glb"]
PRECISIONS_CM = [0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0]

rows = {}
for model in MODELS:
    for p in PRECISIONS_CM:
        out = subprocess.run([CLI, "compress", os.path.join(ASSETS, model), "--precision-cm", str(p), "--json"], check=True, capture_output=True, text=True).stdout
        report = json.loads(out)
        # Only the first skeleton's clips (RobotExpressive has two copies).
        clips = [c for c in report["clips"] if c["skeleton"] == 0]
        rows[(model, p)] = {
            "gltf": sum(c["gltf_bytes"] for c in clips),
            "compressed": sum(c["compressed_bytes"] for c in clips),
            "error_m": max(c["max_error_m"] for c in clips),
            "ratio_error": max(c["max_error_ratio"] for c in clips),
        }

print("| Model | " + " | ".join(f"{p} cm" for p in PRECISIONS_CM) + " |")
print("|---|" + "---:|" * len(PRECISIONS_CM))
for model in MODELS:
    cells = []
    for p in PRECISIONS_CM:
        r = rows[(model, p)]
        cells.append(f"{r['gltf'] / r['compressed']:.2f}:1, {r['error_m'] * 100:.4f} cm")
    print(f"| {model} | " + " | ".join(cells) + " |")
totals = []
for p in PRECISIONS_CM:
    g = sum(rows[(m, p)]["gltf"] for m in MODELS)
    c = sum(rows[(m, p)]["compressed"] for m in MODELS)
    totals.append(f"{g / c:.2f}:1")
print("| **All** | " + " | ".join(totals) + " |")

# SVG: x = log10(max error cm), y = compressed / glTF bytes (log).
W, H, M = 640, 420, 60
xs = [math.log10(max(r["error_m"] * 100, 1e-6)) for r in rows.values()]
ys = [math.log10(r["compressed"] / r["gltf"]) for r in rows.values()]
x0, x1, y0, y1 = min(xs) - 0.2, max(xs) + 0.2, min(ys) - 0.1, max(ys) + 0.1
px = lambda x: M + (x - x0) / (x1 - x0) * (W - 2 * M)
py = lambda y: H - M - (y - y0) / (y1 - y0) * (H - 2 * M)
colors = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="11">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W/2}" y="20" text-anchor="middle" font-size="14">TroMotion compressed clips: size vs measured error (precision 0.001–1 cm)</text>',
       f'<line x1="{M}" y1="{H-M}" x2="{W-M}" y2="{H-M}" stroke="black"/><line x1="{M}" y1="{M}" x2="{M}" y2="{H-M}" stroke="black"/>',
       f'<text x="{W/2}" y="{H-15}" text-anchor="middle">max virtual-point error, cm (log)</text>',
       f'<text x="15" y="{H/2}" transform="rotate(-90 15 {H/2})" text-anchor="middle">compressed bytes / glTF accessor bytes (log)</text>']
for e in range(math.ceil(x0), math.floor(x1) + 1):
    svg.append(f'<line x1="{px(e)}" y1="{H-M}" x2="{px(e)}" y2="{H-M+5}" stroke="black"/><text x="{px(e)}" y="{H-M+18}" text-anchor="middle">1e{e}</text>')
for v in [0.05, 0.1, 0.25, 0.5, 1.0, 2.0]:
    y = math.log10(v)
    if y0 <= y <= y1:
        svg.append(f'<line x1="{M-5}" y1="{py(y)}" x2="{W-M}" y2="{py(y)}" stroke="#ddd"/><text x="{M-8}" y="{py(y)+4}" text-anchor="end">{v}</text>')
for i, model in enumerate(MODELS):
    pts = [(px(math.log10(max(rows[(model, p)]["error_m"] * 100, 1e-6))), py(math.log10(rows[(model, p)]["compressed"] / rows[(model, p)]["gltf"]))) for p in PRECISIONS_CM]
    svg.append(f'<polyline fill="none" stroke="{colors[i]}" stroke-width="2" points="' + " ".join(f"{x:.1f},{y:.1f}" for x, y in pts) + '"/>')
    for x, y in pts:
        svg.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3" fill="{colors[i]}"/>')
    svg.append(f'<text x="{W-M-150}" y="{M+15*i}" fill="{colors[i]}">{model}</text>')
svg.append("</svg>")
with open(os.path.join(ROOT, "docs/compression.svg"), "w") as f:
    f.write("\n".join(svg))
print("\nwrote docs/compression.svg")
