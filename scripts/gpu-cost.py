#!/usr/bin/env python3
"""Projected GPU time of an ARAP run from its counters.

Reads `unfold compare --json` (its `gpu_steps`) or `unfold param --report` (each component's
`global_steps`, GPU runs only) and turns each global step's dispatches and bytes into a time:

    t = dispatches * dispatch_cost + bytes / bandwidth

the launch-bound and the bandwidth-bound parts added (an upper bound on a device that overlaps
them). Defaults: 5 us a dispatch and 2.5 TB/s, to be replaced by values measured on the device.

Dispatches after convergence (`dispatches_gated`: indirect, no workgroups) cost the full
figure unless `--empty-dispatch-us` gives theirs.

Usage: scripts/gpu-cost.py REPORT.json [--dispatch-us 5] [--bandwidth-tbs 2.5]
       [--empty-dispatch-us U] [--json]
"""
import argparse
import json
import sys


def steps_of(report):
    """The counters of every global step in the report, in order."""
    if "gpu_steps" in report:
        return report["gpu_steps"]
    out = []
    for c in report.get("components", []):
        out.extend(s["counters"] for s in c.get("global_steps", []))
    return out


def project(steps, dispatch_s, bytes_per_s, empty_s=None):
    """Per step and in total; dispatches the gate shut (no workgroups) at `empty_s` each where
    given, else at the full cost."""
    rows = []
    for i, s in enumerate(steps):
        gated = s.get("dispatches_gated", 0) if empty_s is not None else 0
        launch = (s["dispatches"] - gated) * dispatch_s + gated * (empty_s or 0.0)
        memory = s["bytes"] / bytes_per_s
        rows.append({
            "step": i + 1,
            "cg_iterations": s["cg_iterations"],
            "dispatches": s["dispatches"],
            "bytes": s["bytes"],
            "launch_s": launch,
            "memory_s": memory,
            "seconds": launch + memory,
        })
    total = {k: sum(r[k] for r in rows) for k in
             ("cg_iterations", "dispatches", "bytes", "launch_s", "memory_s", "seconds")}
    return rows, total


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report")
    ap.add_argument("--dispatch-us", type=float, default=5.0)
    ap.add_argument("--bandwidth-tbs", type=float, default=2.5)
    ap.add_argument("--empty-dispatch-us", type=float, default=None,
                    help="cost of a gated dispatch (indirect, no workgroups; `unfold probe`); "
                         "default: the full dispatch cost")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    with open(a.report) as f:
        report = json.load(f)
    steps = steps_of(report)
    if not steps:
        sys.exit(f"{a.report}: no GPU global steps (gpu_steps or components[].global_steps)")
    empty = a.empty_dispatch_us * 1e-6 if a.empty_dispatch_us is not None else None
    rows, total = project(steps, a.dispatch_us * 1e-6, a.bandwidth_tbs * 1e12, empty)
    if a.json:
        json.dump({"dispatch_us": a.dispatch_us, "bandwidth_tbs": a.bandwidth_tbs,
                   "steps": rows, "total": total}, sys.stdout, indent=1)
        print()
        return
    print(f"{a.dispatch_us} us a dispatch, {a.bandwidth_tbs} TB/s")
    print("| step | CG iterations | dispatches | MB | launch s | memory s | projected s |")
    print("|---|---|---|---|---|---|---|")
    for r in rows + [dict(total, step="total")]:
        print(f"| {r['step']} | {r['cg_iterations']} | {r['dispatches']} | {r['bytes'] / 1e6:.1f} | "
              f"{r['launch_s']:.6f} | {r['memory_s']:.6f} | {r['seconds']:.6f} |")


if __name__ == "__main__":
    main()
