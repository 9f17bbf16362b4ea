#!/usr/bin/env python3
"""The terrain maps' trade between bad points and rock coverage, as an SVG scatter.

Each configuration is the sim preset (or the thesis's defaults) with a few options changed; each
is graded by `rover_lab eval stereo --poses 20 --measured-band --seed S` on seeds 1-6 (1-3 chose
the preset's options, 4-6 are held out). A point is one configuration: its bad points (over 10 cm
off inside 1.5 m) summed over the six seeds against the mean share of the rock both cameras see
that its maps cover. Standard library only; run from the repository after a build:

    docs/plots/stereo_trade_off.py [--out docs/images/stereo_trade_off.svg] [--lab build/bin/rover_lab]

The measured figures go to the SVG's name with .json (the data behind the picture); --replot draws
the picture again from that file without measuring.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PRESET = os.path.join(ROOT, "deploy", "presets", "stereo_sim.textproto")
SEEDS = (1, 2, 3, 4, 5, 6)

# (label, base, changes): base "thesis" is the code's defaults, "preset" the sim preset; changes
# are "field: value" pairs of TerrainMapOptions, each replacing the base's line for that field (a
# text proto may not set a field twice).
CONFIGS = [
    ("thesis defaults", "thesis", ""),
    ("stereo_sim preset", "preset", ""),
    ("wavelet_threshold 3", "preset", "wavelet_threshold: 3"),
    ("wavelet_threshold 2", "preset", "wavelet_threshold: 2"),
    ("wavelet 2, interest 0.6", "preset", "wavelet_threshold: 2 interest_threshold: 0.6"),
    ("wavelet 2, interest 0.5", "preset", "wavelet_threshold: 2 interest_threshold: 0.5"),
    ("interest_threshold 0.6", "preset", "interest_threshold: 0.6"),
    ("interest_threshold 0.5", "preset", "interest_threshold: 0.5"),
    ("correlation_threshold 0.65", "preset", "correlation_threshold: 0.65"),
    ("correlation_threshold 0.75", "preset", "correlation_threshold: 0.75"),
    ("no growth", "preset", "grow_disparity_radius_px: 0 grow_shifted_window_px: 0"),
    ("no isolated-point ring", "preset", "consistency_isolated_radius_px: 0"),
    ("mesh cut 0.15 m", "preset", "mesh_max_edge_m: 0.15"),
    ("half_window_min_score 0.3", "preset", "half_window_min_score: 0.3"),
]


def grade(lab, options_file, seed):
    command = [lab, "eval", "stereo", "--poses", "20", "--measured-band", "--seed", str(seed), "--json"]
    if options_file:
        command += ["--options", options_file]
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        sys.exit(f"stereo_trade_off: {' '.join(command)} failed: {run.stderr.strip()}")
    return json.loads(run.stdout)


def options_text(base, changes):
    """The base's options with each "field: value" of `changes` in place of the base's own line."""
    lines = []
    if base == "preset":
        with open(PRESET) as preset:
            lines = preset.read().splitlines()
    pairs = changes.split()
    fields = [pairs[i].rstrip(":") for i in range(0, len(pairs), 2)]
    kept = [line for line in lines if line.split(":")[0].strip() not in fields]
    return "\n".join(kept + [f"{pairs[i]} {pairs[i + 1]}" for i in range(0, len(pairs), 2)]) + "\n"


def measure(lab, base, changes, workers):
    options_file = None
    if base == "preset" or changes:
        handle, options_file = tempfile.mkstemp(suffix=".textproto")
        with os.fdopen(handle, "w") as f:
            f.write(options_text(base, changes))
    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(lambda s: grade(lab, options_file, s), SEEDS))
    finally:
        if options_file:
            os.unlink(options_file)
    bad = sum(r["bad_in_lookahead"] for r in results)
    seen = sum(r["rock_mesh_coverage_seen"] for r in results) / len(results)
    return bad, seen, [r["bad_in_lookahead"] for r in results]


def svg(points, path):
    width, height, left, right, top, bottom = 900, 520, 70, 300, 30, 60
    xs = [max(b, 1) for _, b, _ in points]
    x_lo, x_hi = 10.0, 10 ** math.ceil(math.log10(max(xs) * 1.2))
    y_lo = math.floor(min(s for _, _, s in points) * 100 / 5) * 5
    y_hi = 100.0

    def px(b):
        return left + (math.log10(max(b, 1)) - math.log10(x_lo)) / (math.log10(x_hi) - math.log10(x_lo)) * (
            width - left - right)

    def py(s):
        return top + (y_hi - 100 * s) / (y_hi - y_lo) * (height - top - bottom)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
             f'font-family="sans-serif" font-size="12">',
             f'<rect width="{width}" height="{height}" fill="white"/>']
    decade = x_lo
    while decade <= x_hi:
        x = px(decade)
        parts.append(f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{height - bottom}" stroke="#ddd"/>')
        parts.append(f'<text x="{x:.1f}" y="{height - bottom + 16}" text-anchor="middle">{decade:g}</text>')
        decade *= 10
    for y_value in range(int(y_lo), int(y_hi) + 1, 5):
        y = py(y_value / 100)
        parts.append(f'<line x1="{left}" y1="{y:.1f}" x2="{width - right}" y2="{y:.1f}" stroke="#ddd"/>')
        parts.append(f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end">{y_value}%</text>')
    target_y = py(0.95)
    parts.append(f'<line x1="{left}" y1="{target_y:.1f}" x2="{width - right}" y2="{target_y:.1f}" '
                 f'stroke="#2a2" stroke-dasharray="6,4"/>')
    parts.append(f'<text x="{left + 6}" y="{target_y - 5:.1f}" fill="#2a2">'
                 f'coverage target 95% (bad-point target: 0)</text>')
    parts.append(f'<text x="{(left + width - right) / 2:.0f}" y="{height - 18}" text-anchor="middle">'
                 f'points over 10 cm off inside 1.5 m, seeds 1-6 summed (log scale)</text>')
    parts.append(f'<text transform="translate(18,{(top + height - bottom) / 2:.0f}) rotate(-90)" '
                 f'text-anchor="middle">seen rock covered, mean of seeds 1-6</text>')
    # Legend rows in the order of the points' heights, so that the leader lines barely cross.
    for i, (label, bad, seen) in enumerate(sorted(points, key=lambda p: -p[2])):
        colour = "#c00" if label == "stereo_sim preset" else "#555" if label == "thesis defaults" else "#36c"
        x, y = px(bad), py(seen)
        parts.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="5" fill="{colour}"/>')
        parts.append(f'<line x1="{x:.1f}" y1="{y:.1f}" x2="{width - right + 10}" y2="{top + 14 + 17 * i:.1f}" '
                     f'stroke="{colour}" stroke-width="0.5"/>')
        parts.append(f'<text x="{width - right + 14}" y="{top + 18 + 17 * i:.1f}" fill="{colour}">'
                     f'{label}: {bad}, {100 * seen:.1f}%</text>')
    parts.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.path.join(ROOT, "docs", "images", "stereo_trade_off.svg"))
    parser.add_argument("--lab", default=os.path.join(ROOT, "build", "bin", "rover_lab"))
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="seeds graded at once")
    parser.add_argument("--replot", action="store_true", help="draw from the .json of an earlier run")
    args = parser.parse_args()
    data_path = os.path.splitext(args.out)[0] + ".json"
    if args.replot:
        with open(data_path) as f:
            rows = json.load(f)
    else:
        if not os.access(args.lab, os.X_OK):
            sys.exit(f"stereo_trade_off: no rover_lab at {args.lab} (build first: ./deploy/build.sh)")
        rows = []
        for label, base, changes in CONFIGS:
            bad, seen, per_seed = measure(args.lab, base, changes, args.jobs)
            print(f"{label}: bad {bad} ({' / '.join(map(str, per_seed))}), seen rock covered {100 * seen:.1f}%",
                  flush=True)
            rows.append({"label": label, "base": base, "changes": changes, "bad": bad, "bad_per_seed": per_seed,
                         "seen_covered": seen})
        with open(data_path, "w") as f:
            json.dump(rows, f, indent=1)
            f.write("\n")
    svg([(r["label"], r["bad"], r["seen_covered"]) for r in rows], args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
