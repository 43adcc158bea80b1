#!/usr/bin/env bash
# Run benches/libigl_ref.py on every category-A (disk) mesh of the shared corpus,
# sequentially, and collect the JSON objects into one JSON array in file $1.
# Usage: benches/libigl_ref_all.sh OUT.json [extra libigl_ref.py args, e.g. --uv-out DIR]
set -euo pipefail
out=${1:?usage: $0 OUT.json [libigl_ref.py args...]}
shift
here=$(cd "$(dirname "$0")" && pwd)
meshes=${MESH_DIR:-/work/shared/meshes}
# MANIFEST table rows: | file | category | ... ; keep those whose category is exactly A
files=$(awk -F'|' '/^\| *[^ ]+\.obj *\|/ { f=$2; c=$3; gsub(/ /,"",f); gsub(/ /,"",c); if (c=="A") print f }' "$meshes/MANIFEST.md")
tmp=$(mktemp)
trap 'rm -f "$tmp"' EXIT
for f in $files; do
  echo "libigl_ref: $f" >&2
  python3 "$here/libigl_ref.py" "$meshes/$f" "$@" >> "$tmp"
done
python3 -c 'import json,sys; json.dump([json.loads(l) for l in open(sys.argv[1]) if l.strip()], open(sys.argv[2],"w"), indent=1)' "$tmp" "$out"
echo "wrote $(grep -c . "$tmp") results to $out" >&2
