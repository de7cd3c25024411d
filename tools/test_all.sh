#!/usr/bin/env bash
# Every test: the Rust tests (the viewer's in Chromium when it is installed; third-party
# robots from the PyPI package example-robot-data), then the
# Python package built from ./python and its tests against the CLI. What the README's
# test command and .ci/run run.
set -euo pipefail
cd "$(dirname "$0")/.."
# playwright-core (pinned in tools/web/package-lock.json) drives Debian's chromium
if command -v npm >/dev/null 2>&1; then
  npm ci --prefix tools/web --no-audit --no-fund --silent
fi
# robots postgrasp does not ship, read from their own files in the tests (BSD)
python3 -m pip install -q "example-robot-data==6.0.0"
# pybullet's data: its Panda, its meshes (the duck, the Kiva pod) (zlib licence)
python3 -m pip install -q "pybullet==3.2.7"
# PCD files as another tool writes them, binary_compressed by liblzf (BSD)
python3 -m pip install -q "pypcd4==1.5.1"
# torch and Open3D, for the Python tests of the objects users hold (CPU use only; torch's
# CUDA libraries come with its wheel), installed while the Rust tests run
python3 -m pip install -q "torch==2.5.1" "open3d==0.20.0" > /tmp/postgrasp-pip-torch.log 2>&1 &
pip_torch=$!
cargo test --release
if ! wait "$pip_torch"; then
  cat /tmp/postgrasp-pip-torch.log >&2
  exit 1
fi
python3 -m pip install -q "maturin>=1.16,<1.17" pytest numpy "ray>=2.60,<2.61" "pin==4.1.0" \
  "trimesh==5.2.5" "array-api-strict==2.6.1"
python3 -m pip install -q --no-build-isolation ./python
# the Ray, torch and Open3D tests run (not skip) here: a missing library fails them
POSTGRASP_REQUIRE_RAY=1 POSTGRASP_REQUIRE_TORCH_OPEN3D=1 python3 -m pytest -q python/tests
