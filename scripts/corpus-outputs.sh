#!/usr/bin/env bash
# Refactor safety net: writes every method's OBJ on the A (disk) meshes and every atlas on the
# B–D meshes of the shared corpus, so that two commits' outputs can be compared with
# scripts/corpus-cmp.sh (byte for byte, and the UV deviation where bytes differ).
#
# Usage: scripts/corpus-outputs.sh OUT_DIR [MESH_DIR]
#   UNFOLD=path/to/unfold (default target/release/unfold); METHODS, A_MESHES, BD_MESHES
#   narrow the run (space-separated). The CPU backend throughout, so outputs are deterministic.
set -euo pipefail
out=${1:?usage: corpus-outputs.sh OUT_DIR [MESH_DIR]}
dir=${2:-../shared/meshes}
unfold=${UNFOLD:-target/release/unfold}
methods=${METHODS:-arap asap lscm tutte-uniform tutte-cotan tutte-mvc tutte-floater slim abf linear-abf scp}
cat_of() {
  awk -F'|' -v want="$1" '/^\| *[^ ]+\.obj *\|/ { f=$2; c=$3; gsub(/ /,"",f); gsub(/^ +/,"",c); c=substr(c,1,1); if (index(want, c)) { sub(/\.obj$/,"",f); print f } }' "$dir/MANIFEST.md"
}
a_meshes=${A_MESHES:-$(cat_of A)}
bd_meshes=${BD_MESHES:-$(cat_of BCD)}
mkdir -p "$out/param" "$out/atlas"
for m in $a_meshes; do
  for k in $methods; do
    echo "corpus-outputs: param $m $k" >&2
    "$unfold" param "$dir/$m.obj" -o "$out/param/$m.$k.obj" --method "$k" --backend cpu -q \
      --report "$out/param/$m.$k.json" || echo "FAILED param $m $k" >&2
  done
done
for m in $bd_meshes; do
  echo "corpus-outputs: atlas $m" >&2
  "$unfold" atlas "$dir/$m.obj" -o "$out/atlas/$m.obj" -q --report "$out/atlas/$m.json" \
    || echo "FAILED atlas $m" >&2
done
