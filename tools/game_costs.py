#!/usr/bin/env python3
"""What a rod costs in a game, per node and substep: README's "Tuning for games" table.

One cable of the `cables` demo (1 m x 12 mm, E = 5 MPa, a 0.2 kg box on its end, set swinging),
run by the `cgarods` command in variants of the settings that trade accuracy for speed
(integrator, warping, substep, mesh), one thread. Prints a Markdown table: the rod steps a
substep (`--stats`: each frame's last), the wall time a simulated second (the summary's real-time
factor), and that time per node and substep.

Usage: tools/game_costs.py [--cgarods build/tools/cgarods] [--seconds 2] [--repeats 3]
Run it on a quiet machine: the figures are timings (each the fastest of the repeats).
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# (label, changes to the rod, the world's fixed_step)
VARIANTS = [
    ("implicit, corotational, 5 cells, 1/60 s (the `cables` demo)", {}, 1 / 60),
    ("the same, tolerance 1e-4 (`implicit.tolerance`)", {"implicit.tolerance": 1e-4}, 1 / 60),
    ("the same, Newton without quasi-Newton (`implicit.quasi_newton` false)", {"implicit.quasi_newton": False}, 1 / 60),
    ("implicit, corotational, 5 cells, 1/240 s", {}, 1 / 240),
    ("implicit, corotational, 10 cells, 1/60 s", {"mesh.cells_along": 10}, 1 / 60),
    ("implicit, corotational, 10 cells, 1/240 s (issue 15's cable)", {"mesh.cells_along": 10}, 1 / 240),
    ("implicit, corotational, 20 cells, 1/240 s", {"mesh.cells_along": 20}, 1 / 240),
    ("implicit, no warping, 5 cells, 1/60 s", {"warping": "none"}, 1 / 60),
    ("implicit, corotational, linear elements, 5 cells, 1/60 s", {"mesh.order": "linear"}, 1 / 60),
    ("Verlet (the paper's), no warping, 5 cells, 1/240 s", {"integrator": "verlet", "warping": "none"}, 1 / 240),
]


def scene_of(demo, changes, fixed_step):
    rod = json.loads(json.dumps(demo["rods"][0]))
    box = demo["bodies"][1]
    for key, value in changes.items():
        target = rod
        *path, last = key.split(".")
        for part in path:
            target = target.setdefault(part, {})
        target[last] = value
    return {"bodies": [demo["bodies"][0], box], "rods": [rod], "world": {"fixed_step": fixed_step}}


def run(cgarods, path, seconds, stats):
    out = subprocess.run([cgarods, "run", path, "--seconds", str(seconds), "--stats", stats], check=True,
                         capture_output=True, text=True).stdout
    # The summary's real-time factor: its wall time leaves out the penetration measure.
    per_second = 1.0 / float(re.search(r"real-time factor ([0-9.e+-]+)", out).group(1))
    info = subprocess.run([cgarods, "info", path], check=True, capture_output=True, text=True).stdout
    nodes = int(re.search(r"rod 0: (\d+) nodes", info).group(1))
    with open(stats) as f:
        steps = [int(row["rod_steps"]) for row in csv.DictReader(f)]
    return per_second, nodes, sum(steps) / len(steps)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cgarods", default=os.path.join(ROOT, "build", "tools", "cgarods"))
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with open(os.path.join(ROOT, "demos", "scenes", "cables.json")) as f:
        demo = json.load(f)
    print("| settings | nodes | rod steps a substep | wall s a simulated s | us a node and substep |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for label, changes, fixed_step in VARIANTS:
            path = os.path.join(tmp, "cable.json")
            with open(path, "w") as f:
                json.dump(scene_of(demo, changes, fixed_step), f)
            # --stats: the rod steps of each frame's last substep.
            runs = [run(args.cgarods, path, args.seconds, os.path.join(tmp, "stats.csv")) for _ in range(args.repeats)]
            per_second, nodes, steps = min(runs)
            per_node = 1e6 * per_second * fixed_step / nodes
            print(f"| {label} | {nodes} | {steps:.1f} | {per_second:.3f} | {per_node:.2f} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
