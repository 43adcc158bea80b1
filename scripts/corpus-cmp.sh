#!/usr/bin/env bash
# Compares two scripts/corpus-outputs.sh folders: `cmp` on every OBJ; where bytes differ, the
# largest UV deviation relative to the UV bounding-box diagonal and the flip counts of both
# reports. Also compares the key paths of the JSON reports (values aside).
# Usage: scripts/corpus-cmp.sh BASE_DIR NEW_DIR      exit 1 when any OBJ differs.
set -euo pipefail
python3 - "$1" "$2" <<'PY'
import json, math, os, sys
base, new = sys.argv[1], sys.argv[2]
def vts(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("vt "):
                p = line.split()
                out.append((float(p[1]), float(p[2])))
    return out
def keys(v, pre=""):
    s = set()
    if isinstance(v, dict):
        for k, x in v.items():
            s.add(pre + "/" + k)
            s |= keys(x, pre + "/" + k)
    elif isinstance(v, list):
        for x in v:
            s |= keys(x, pre + "/*")
    return s
differ = same = missing = 0
keydiff = 0
for sub in ("param", "atlas"):
    d = os.path.join(base, sub)
    if not os.path.isdir(d):
        continue
    for name in sorted(os.listdir(d)):
        a, b = os.path.join(d, name), os.path.join(new, sub, name)
        if not os.path.exists(b):
            print(f"MISSING {sub}/{name}")
            missing += 1
            continue
        if name.endswith(".json"):
            ka, kb = keys(json.load(open(a))), keys(json.load(open(b)))
            if not ka <= kb:
                print(f"KEYS LOST {sub}/{name}: {sorted(ka - kb)[:8]}")
                keydiff += 1
            continue
        if open(a, "rb").read() == open(b, "rb").read():
            same += 1
            continue
        differ += 1
        ua, ub = vts(a), vts(b)
        if len(ua) != len(ub) or not ua:
            print(f"DIFFER {sub}/{name}: {len(ua)} vs {len(ub)} UVs")
            continue
        lo = [min(u[k] for u in ua) for k in range(2)]
        hi = [max(u[k] for u in ua) for k in range(2)]
        diag = math.hypot(hi[0] - lo[0], hi[1] - lo[1]) or 1.0
        dev = max(math.hypot(x[0] - y[0], x[1] - y[1]) for x, y in zip(ua, ub)) / diag
        fl = []
        for p in (a, b):
            try:
                r = json.load(open(p[:-4] + ".json"))
                fl.append(r.get("metrics", r.get("quality", {})).get("flipped"))
            except Exception:
                fl.append(None)
        print(f"DIFFER {sub}/{name}: max UV deviation {dev:.3e} of the diagonal, flips {fl[0]} -> {fl[1]}")
print(f"{same} identical, {differ} differ, {missing} missing, {keydiff} reports lost keys")
sys.exit(1 if differ or missing or keydiff else 0)
PY
