#!/usr/bin/env bash
# Installs what the tests need (software Vulkan: Mesa lavapipe) and runs every test.
# Usage: scripts/test.sh [extra cargo test args]
# Then the Python package (python/): a virtual environment in python/.venv, the wheel built
# into python/target, and python/tests under pytest (UNFOLD_SKIP_PYTHON=1 skips that part).
set -euo pipefail
cd "$(dirname "$0")/.."

need=()
for pkg in mesa-vulkan-drivers libvulkan1 vulkan-tools; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "test.sh: installing ${need[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
fi

# Software Vulkan for the GPU tests; two cores cannot share lavapipe between tests.
export VK_DRIVER_FILES="${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export LP_NUM_THREADS="${LP_NUM_THREADS:-2}"
# Mesa's loader warns without one; a private directory keeps stderr readable.
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
  export XDG_RUNTIME_DIR="$(mktemp -d)"
  chmod 700 "$XDG_RUNTIME_DIR"
fi

if command -v vulkaninfo >/dev/null 2>&1; then
  vulkaninfo --summary 2>/dev/null || echo "test.sh: vulkaninfo --summary failed"
fi

cargo test --all-targets "$@"
cargo test --doc "$@"
# The CPU-only build (no wgpu/naga): the library and the CLI build without them, `--backend
# gpu` is a clear error and the CPU path runs. Unoptimised and without line tables, so that the
# crate compiles in seconds; only the dependencies whose features wgpu widened are rebuilt.
CARGO_PROFILE_DEV_OPT_LEVEL=0 CARGO_PROFILE_DEV_DEBUG=false \
  cargo test --no-default-features --test cli without_the_gpu_feature

# The Python package: built from this crate by maturin into python/target (not target/: its
# own workspace), installed into python/.venv with what its tests compare against.
if [ "${UNFOLD_SKIP_PYTHON:-0}" != 1 ]; then
  venv=python/.venv
  py="${PYTHON:-python3}"
  # Debian's own python3 keeps venv (ensurepip) in a package of its own.
  if ! "$py" -c "import ensurepip, venv" >/dev/null 2>&1; then
    echo "test.sh: installing python3-venv"
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq python3-venv >/dev/null
  fi
  [ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
  # maturin's build hook runs the `maturin` the venv installs.
  export PATH="$PWD/$venv/bin:$PATH"
  "$venv/bin/python" -m pip install -q "maturin>=1.16,<1.17" numpy pytest trimesh "xatlas==0.0.11" "ray[data]"
  t0=$SECONDS
  "$venv/bin/python" -m pip install -q --no-build-isolation --force-reinstall --no-deps ./python
  echo "test.sh: pip install ./python took $((SECONDS - t0)) s"
  # From the root, so that `unfold_uv` is the installed package, not python/unfold_uv.
  "$venv/bin/pytest" -q -p no:cacheprovider python/tests
fi
