#!/usr/bin/env python3
"""The terrain maps' trade between bad points and rock coverage, as an SVG scatter.

Each configuration is the sim preset (or the thesis's defaults) with a few options changed; each
is graded by `rover_lab eval stereo --poses 200 --measured-band --seed S --per-map` on seeds 1-5,
1,000 maps in all (20 maps a seed hold a handful of bad points, and chance moves them far more
than the options do). A point is one configuration: its points over 10 cm off inside 1.5 m per
map, with a bar of twice the count's Poisson spread, against the share of the rock both cameras
see that its maps cover (the pixels pooled over the maps). The dashed lines are the simulated
targets: at most 0.3 such points a map, at least 93.5% of the seen rock covered. Standard library
only; run from the repository after a build (a few minutes on two cores):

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
SEEDS = (1, 2, 3, 4, 5)
POSES = 200
TARGET_BAD_PER_MAP = 0.3  # points over 10 cm off inside 1.5 m, a map
TARGET_COVERED = 0.935    # of the rock both cameras see

# (label, base, changes): base "thesis" is the code's defaults, "preset" the sim preset; changes
# are "field: value" pairs of TerrainMapOptions, each replacing the base's line for that field (a
# text proto may not set a field twice).
CONFIGS = [
    ("thesis defaults", "thesis", ""),
    ("stereo_sim preset", "preset", ""),
    ("consistency 6 px / support 2, scores 0.7, no cap", "preset", "correlation_threshold: 0.7 grow_correlation_threshold: 0.55 consistency_radius_px: 6 "
     "consistency_max_range_deviation: 0.05 consistency_min_support: 2 consistency_isolated_max_range_deviation: 0.1 "
     "epipolar_refine_max_shift_px: 1.5 epipolar_refine_min_texture_along: 0.05 ground_max_texture: 0"),
    ("wavelet 3, interest 0.65", "preset", "wavelet_threshold: 3 interest_threshold: 0.65"),
    ("no ground cap", "preset", "ground_max_texture: 0"),
    ("thesis's search area and step 16", "preset", "search_area_fractions: [0.05,0.4,0.95,1.0] initial_step_px: 16"),
    ("no refining unmatched points", "preset", "refine_unmatched_interesting: false"),
    ("wavelet_threshold 3", "preset", "wavelet_threshold: 3"),
    ("correlation_threshold 0.8", "preset", "correlation_threshold: 0.8"),
    ("no growth", "preset", "grow_disparity_radius_px: 0 grow_shifted_window_px: 0"),
    ("left_right_tolerance_px 1", "preset", "left_right_tolerance_px: 1"),
    ("left_right_tolerance_px 3", "preset", "left_right_tolerance_px: 3"),
    ("min_peak_sharpness 0.03", "preset", "min_peak_sharpness: 0.03"),
    ("min_peak_sharpness 0.12", "preset", "min_peak_sharpness: 0.12"),
    ("consistency deviation 4%", "preset", "consistency_max_range_deviation: 0.04"),
    ("consistency deviation 7%", "preset", "consistency_max_range_deviation: 0.07"),
    ("no isolated-point ring", "preset", "consistency_isolated_radius_px: 0"),
    ("texture along the curve 0.2", "preset", "epipolar_refine_min_texture_along: 0.2"),
    ("consistency support 4", "preset", "consistency_min_support: 4"),
    ("half_window_min_score 0.3", "preset", "half_window_min_score: 0.3"),
    ("uniqueness_margin 0.02", "preset", "uniqueness_margin: 0.02"),
]


def grade(lab, options_file, seed):
    command = [lab, "eval", "stereo", "--poses", str(POSES), "--measured-band", "--seed", str(seed), "--json",
               "--per-map"]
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
    maps = sum(r["maps"] for r in results)
    seen = sum(m["rock_pixels"] - m["uncovered"]["unseen"] for r in results for m in r["per_map"])
    covered = sum(m["rock_mesh_covered"] for r in results for m in r["per_map"])
    return bad, maps, covered / seen, [r["bad_in_lookahead"] for r in results]


def svg(rows, path):
    """rows: (label, bad, maps, seen covered); x is bad points a map on a log scale."""
    width, height, left, right, top, bottom = 980, 560, 70, 380, 30, 60
    rates = [max(bad, 1) / maps for _, bad, maps, _ in rows]
    x_lo = 10 ** math.floor(math.log10(min(rates) / 1.5))
    x_hi = 10 ** math.ceil(math.log10(max(rates) * 1.5))
    y_lo = math.floor(min(s for *_, s in rows) * 100 / 5) * 5
    y_hi = 100.0

    def px(rate):
        return left + (math.log10(max(rate, x_lo)) - math.log10(x_lo)) / (math.log10(x_hi) - math.log10(x_lo)) * (
            width - left - right)

    def py(s):
        return top + (y_hi - 100 * s) / (y_hi - y_lo) * (height - top - bottom)

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
             f'font-family="sans-serif" font-size="12">',
             f'<rect width="{width}" height="{height}" fill="white"/>']
    decade = x_lo
    while decade <= x_hi * 1.0001:
        x = px(decade)
        parts.append(f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{height - bottom}" stroke="#ddd"/>')
        parts.append(f'<text x="{x:.1f}" y="{height - bottom + 16}" text-anchor="middle">{decade:g}</text>')
        decade *= 10
    for y_value in range(int(y_lo), int(y_hi) + 1, 5):
        y = py(y_value / 100)
        parts.append(f'<line x1="{left}" y1="{y:.1f}" x2="{width - right}" y2="{y:.1f}" stroke="#ddd"/>')
        parts.append(f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end">{y_value}%</text>')
    target_y, target_x = py(TARGET_COVERED), px(TARGET_BAD_PER_MAP)
    parts.append(f'<line x1="{left}" y1="{target_y:.1f}" x2="{width - right}" y2="{target_y:.1f}" '
                 f'stroke="#2a2" stroke-dasharray="6,4"/>')
    parts.append(f'<line x1="{target_x:.1f}" y1="{top}" x2="{target_x:.1f}" y2="{height - bottom}" '
                 f'stroke="#2a2" stroke-dasharray="6,4"/>')
    parts.append(f'<text x="{left + 6}" y="{top + 14}" fill="#2a2">'
                 f'targets: at most {TARGET_BAD_PER_MAP:g} a map (left of the line), '
                 f'at least {100 * TARGET_COVERED:g}% covered (above)</text>')
    maps = rows[0][2]
    parts.append(f'<text x="{left}" y="{height - 18}">'
                 f'points over 10 cm off inside 1.5 m, a map ({maps} maps of seeds 1-5; log scale; '
                 f'bars: twice the Poisson spread)</text>')
    parts.append(f'<text transform="translate(18,{(top + height - bottom) / 2:.0f}) rotate(-90)" '
                 f'text-anchor="middle">seen rock covered (pixels pooled over the maps)</text>')
    # Legend rows in the order of the points' heights, so that the leader lines barely cross.
    for i, (label, bad, maps, seen) in enumerate(sorted(rows, key=lambda r: -r[3])):
        colour = {"stereo_sim preset": "#c00", "thesis defaults": "#555"}.get(label, "#36c")
        rate, spread = bad / maps, 2 * math.sqrt(bad) / maps
        x, y = px(rate), py(seen)
        parts.append(f'<line x1="{px(max(rate - spread, x_lo)):.1f}" y1="{y:.1f}" x2="{px(rate + spread):.1f}" '
                     f'y2="{y:.1f}" stroke="{colour}" stroke-width="1.5"/>')
        parts.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4" fill="{colour}"/>')
        parts.append(f'<line x1="{x:.1f}" y1="{y:.1f}" x2="{width - right + 10}" y2="{top + 14 + 17 * i:.1f}" '
                     f'stroke="{colour}" stroke-width="0.5"/>')
        parts.append(f'<text x="{width - right + 14}" y="{top + 18 + 17 * i:.1f}" fill="{colour}">'
                     f'{label}: {rate:.3f}, {100 * seen:.1f}%</text>')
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
            bad, maps, seen, per_seed = measure(args.lab, base, changes, args.jobs)
            print(f"{label}: bad {bad} in {maps} maps ({' / '.join(map(str, per_seed))}), "
                  f"seen rock covered {100 * seen:.2f}%", flush=True)
            rows.append({"label": label, "base": base, "changes": changes, "bad": bad, "maps": maps,
                         "bad_per_seed": per_seed, "seen_covered": seen})
        with open(data_path, "w") as f:
            json.dump(rows, f, indent=1)
            f.write("\n")
    svg([(r["label"], r["bad"], r["maps"], r["seen_covered"]) for r in rows], args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
