#!/usr/bin/env bash
# Development build: compiles the Rust core's Python module (profile `dev-py`: incremental, no LTO; RESETBAND_PROFILE=release
# for the one `pip install .` uses) and puts it beside the sources, python/resetband/_core.abi3.so, so that `PYTHONPATH=python` imports this
# tree. Tests then run with `PYTHONPATH="$PWD/python" python -m pytest tests`. CI never uses it: scripts/test.sh
# deletes the in-tree module and tests the installed wheel.
set -euo pipefail
cd "$(dirname "$0")/.."
profile="${RESETBAND_PROFILE:-dev-py}"
cargo build --quiet --locked --profile "$profile" -p rb-py
cp "target/$profile/lib_core.so" python/resetband/_core.abi3.so
echo "built python/resetband/_core.abi3.so"
