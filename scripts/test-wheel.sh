#!/usr/bin/env bash
# Tests the wheel of dist/ (scripts/build-wheels.sh) as a user without a Rust toolchain gets it: a fresh virtual
# environment whose PATH has no cargo or rustc, the wheel and its runtime dependencies installed from wheels only
# (nothing is compiled), then `resetband study --quick` in a temporary folder and an import of every public name.
set -euo pipefail
cd "$(dirname "$0")/.."
shopt -s nullglob
wheels=("$PWD"/dist/resetband-*.whl)
if [[ ${#wheels[@]} -ne 1 ]]; then
    echo "test-wheel.sh: expected one wheel in dist/ (run scripts/build-wheels.sh), found ${#wheels[@]}" >&2
    exit 1
fi
wheel=${wheels[0]}
python=$(command -v "${PYTHON:-python3}")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# PATH without any directory that holds cargo or rustc (~/.cargo/bin, rustup shims, ...).
path=""
IFS=: read -r -a dirs <<< "$PATH"
for d in "${dirs[@]}"; do
    [[ -z "$d" || -e "$d/cargo" || -e "$d/rustc" ]] && continue
    path+="${path:+:}$d"
done

"$python" -m venv "$tmp/venv"
run() {
    env -u PYTHONPATH -u CARGO_HOME -u RUSTUP_HOME -u VIRTUAL_ENV PATH="$tmp/venv/bin:$path" MPLBACKEND=Agg "$@"
}
if run sh -c 'command -v cargo || command -v rustc'; then
    echo "test-wheel.sh: cargo or rustc is still on the PATH" >&2
    exit 1
fi
run python -m pip install --quiet --upgrade pip
run python -m pip install --quiet --only-binary=:all: "$wheel"
cd "$tmp"
run resetband --version
run resetband study --quick --out study
test -s study/report.md && test -s study/results.json && test -s study/s_sigma.png
run resetband init --example stage_frd cfg/stage.toml   # the templates ship in the wheel, with their data
test -s cfg/stage.toml && test -s cfg/stage_frf.csv
run python - "$tmp/venv" <<'PY'
import sys
from pathlib import Path

import resetband

venv = Path(sys.argv[1]).resolve()
assert Path(resetband.__file__).resolve().is_relative_to(venv), f"imported {resetband.__file__}, not the wheel"
assert Path(resetband._core.__file__).resolve().is_relative_to(venv)
missing = [name for name in resetband.__all__ if not hasattr(resetband, name)]
assert not missing, f"public names missing from the wheel: {missing}"
for module in ("examples", "plotting"):
    for name in getattr(resetband, module).__all__:
        getattr(getattr(resetband, module), name)
print(f"wheel OK: resetband {resetband.__version__}, {len(resetband.__all__)} public names, core {resetband._core.__file__}")
PY
echo "test-wheel.sh: $(basename "$wheel") passed without cargo or rustc on the PATH"
