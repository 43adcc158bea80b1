#!/usr/bin/env python3
"""The table of a device run (scripts/h100.sh): CPU path against GPU, Jacobi against multigrid.

Reads `unfold probe --json` and `unfold compare --json` reports (file names MESH.xS.PRE.json)
and prints one Markdown table: the iterations' seconds on each side (setup apart), the speedup,
the energy difference, CG iterations per ARAP step, dispatches per CG iteration, and the cost
model's projection at its defaults (5 us, 2.5 TB/s) and at the probe's measured figures.

Usage: scripts/h100-table.py PROBE.json COMPARE.json [COMPARE.json ...]
"""
import json
import os
import sys


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def projected(report, dispatch_s, bytes_per_s):
    steps = report.get("gpu_steps", [])
    return sum(s["dispatches"] * dispatch_s + s["bytes"] / bytes_per_s for s in steps)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    probe = (load(sys.argv[1]) or {}).get("probe")
    if probe:
        print(f"device: {load(sys.argv[1]).get('adapter')}; dependent dispatch "
              f"{probe['dispatch_s'] * 1e6:.2f} us, empty indirect dispatch "
              f"{probe['empty_dispatch_s'] * 1e6:.2f} us, bandwidth {probe['bytes_per_s'] / 1e9:.0f} GB/s")
    else:
        print("device: no probe figures (the probe did not run)")
    print()
    print("| mesh | faces | preconditioner | CPU s (setup) | GPU s (setup) | speedup | energy rel diff | "
          "pass | CG its / step (first, mean after) | dispatches / CG it | projected s, 5 us + 2.5 TB/s | "
          "projected s, measured |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in sys.argv[2:]:
        r = load(path)
        name = os.path.basename(path).rsplit(".", 2)[0]
        if not r or "gpu_steps" not in r:
            print(f"| {name} | | | no report | | | | | | | | |")
            continue
        its = [s["cg_iterations"] for s in r["gpu_steps"]]
        after = its[1:] or its
        mean = sum(after) / max(len(after), 1)
        speed = r["iterations_cpu_s"] / r["iterations_gpu_s"] if r["iterations_gpu_s"] > 0 else float("nan")
        meas = f"{projected(r, probe['dispatch_s'], probe['bytes_per_s']):.3f}" if probe else ""
        print(f"| {name} | {r['triangles']} | {r['preconditioner']} | "
              f"{r['iterations_cpu_s']:.2f} ({r['setup_cpu_s']:.2f}) | "
              f"{r['iterations_gpu_s']:.3f} ({r['setup_gpu_s']:.2f}) | {speed:.1f} | "
              f"{r['energy_rel_diff']:.1e} | {'yes' if r['pass'] else 'NO'} | "
              f"{its[0] if its else 0}, {mean:.1f} | {r['dispatches_per_cg_iteration']} | "
              f"{r['projected']['seconds']:.3f} | {meas} |")


if __name__ == "__main__":
    main()
