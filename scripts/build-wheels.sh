#!/usr/bin/env bash
# Builds the release artifacts into dist/: the source distribution and the abi3 wheel (one wheel for CPython
# >= 3.11), stripped, in the `dist` profile (fat LTO, one codegen unit: what the release wheels use), or with
# `--profile release` in the profile `pip install .` uses (no LTO, 16 codegen units: a fraction of the
# CPU time, see docs/performance.md). dist/SOURCE-STAMP records the tree the wheel was built from, so that
# scripts/test.sh reuses the wheel instead of compiling the core again.
#
# The wheel gets a manylinux tag that maturin audits (the symbol versions the library needs from glibc): with zig
# installed (`pip install ziglang`, as scripts/test.sh does) maturin cross-links for manylinux_2_28 (or
# RESETBAND_MANYLINUX); without it, the lowest tag this machine's glibc allows (glibc 2.36 here: manylinux_2_34;
# a manylinux_2_28 container, as the release workflow uses, gives 2_28), or RESETBAND_MANYLINUX, which fails if
# the build cannot meet it. A plain linux_x86_64 wheel (what `pip install .` builds) is refused.
#
# Needs maturin on PATH (`pip install 'maturin>=1.9.4,<2'`, the bound of pyproject's build-system) and the Rust
# toolchain. The runtime SIMD dispatch (AVX-512F / AVX2+FMA / baseline, chosen per CPU) is inside the wheel;
# nothing is built for the build machine's CPU only.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v maturin > /dev/null || { echo "build-wheels.sh: maturin not found: pip install 'maturin>=1.9.4,<2'" >&2; exit 1; }
if [[ "${RUSTFLAGS:-} ${CARGO_ENCODED_RUSTFLAGS:-}" == *target-cpu* ]]; then
    echo "build-wheels.sh: RUSTFLAGS sets target-cpu: a wheel must run on every CPU of its platform" >&2
    exit 1
fi
profile=dist
if [[ $# -gt 0 ]]; then
    if [[ $# -ne 2 || "$1" != --profile || ! "$2" =~ ^(dist|release)$ ]]; then
        echo "usage: build-wheels.sh [--profile dist|release]   (default dist: fat LTO, the release wheels)" >&2
        exit 2
    fi
    profile=$2
fi
rm -rf dist
compat=()
# With zig (the `ziglang` package from PyPI) maturin links against an older glibc than this machine's, so the
# wheel gets manylinux_2_28 wherever it is built; without zig, the machine's glibc sets the tag.
python=$(command -v python || command -v python3)
if "$python" -m ziglang version > /dev/null 2>&1; then
    shim=$(mktemp -d)
    trap 'rm -rf "$shim"' EXIT
    printf '#!/bin/sh\nexec "%s" -m ziglang "$@"\n' "$python" > "$shim/zig"
    chmod +x "$shim/zig"
    export PATH="$shim:$PATH"
    compat=(--zig --compatibility "${RESETBAND_MANYLINUX:-manylinux_2_28}")
elif [[ -n "${RESETBAND_MANYLINUX:-}" ]]; then
    compat=(--compatibility "$RESETBAND_MANYLINUX")
fi
# The release wheels (dist) run on any x86-64 CPU at its best: every batched kernel (feature every-isa,
# crates/rb-core/build.rs). A `--profile release` wheel carries those of the machine that builds it (on another CPU
# the missing batches run lane by lane: the same numbers, slower).
features=pyo3/abi3-py311
[[ "$profile" == dist ]] && features+=,every-isa
maturin build --profile "$profile" --strip --sdist --locked --features "$features" --out dist "${compat[@]}"
shopt -s nullglob
wheels=(dist/resetband-*.whl)
sdists=(dist/resetband-*.tar.gz)
if [[ ${#wheels[@]} -ne 1 || ${#sdists[@]} -ne 1 ]]; then
    echo "build-wheels.sh: expected one wheel and one sdist in dist/, found: $(ls dist)" >&2
    exit 1
fi
if [[ "$(uname -s)" == Linux && "${wheels[0]}" != *manylinux* ]]; then
    echo "build-wheels.sh: ${wheels[0]} has no manylinux tag" >&2
    exit 1
fi
bash scripts/source-stamp.sh > dist/SOURCE-STAMP
ls -l dist
