#!/usr/bin/env bash
# Installs what the tests need into ./.venv and runs every test: Rust lint and tests, Python lint and tests, the
# documentation site, and the release wheel without Rust. Starts from nothing but the machine's Rust toolchain and
# python3; Rust crates come from crates.io and Python packages from PyPI.
#
# The wheel is built once (scripts/build-wheels.sh: the sdist and the abi3 manylinux wheel, fat LTO) and used
# twice: installed here with the test and docs extras, and by scripts/test-wheel.sh in a fresh environment without
# cargo or rustc on the PATH. A wheel already in dist/ built from this very tree (dist/SOURCE-STAMP matches
# scripts/source-stamp.sh, e.g. the README's `bash scripts/build-wheels.sh --profile release`) is reused, not
# compiled again; CI starts from a clean clone, so it always builds and tests the release profile.
set -euo pipefail
cd "$(dirname "$0")/.."
export MPLBACKEND=Agg
step() { echo "== $1 (${SECONDS} s)"; }
# tests/test_export.py compiles the exported C code: it skips without a C compiler only outside CI.
if ! command -v cc > /dev/null; then
    if [ -n "${CI:-}" ]; then
        echo "error: no C compiler (cc) on the PATH; CI must run tests/test_export.py: install gcc or clang" >&2
        exit 1
    fi
    echo "warning: no C compiler (cc) on the PATH: tests/test_export.py will skip" >&2
fi
# tests/test_docs_render.py renders the documentation in a headless browser: Debian's chromium-headless-shell.
if ! command -v chromium-headless-shell > /dev/null && ! command -v chromium > /dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get > /dev/null; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium-headless-shell > /dev/null
    elif [ -n "${CI:-}" ]; then
        echo "error: no headless browser; CI must run tests/test_docs_render.py: install chromium-headless-shell" >&2
        exit 1
    else
        echo "warning: no headless browser (chromium-headless-shell): tests/test_docs_render.py will skip" >&2
    fi
fi
python3 -m venv .venv
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --upgrade pip 'maturin>=1.9.4,<2' 'ziglang>=0.13'  # zig: manylinux_2_28 wheels
if [[ -f dist/SOURCE-STAMP && "$(cat dist/SOURCE-STAMP)" == "$(bash scripts/source-stamp.sh)" ]]; then
    step "reuse the wheel of dist/, built from this tree: $(cd dist && echo resetband-*.whl)"
else
    step "build the wheel and the sdist"
    bash scripts/build-wheels.sh
fi
step "install the wheel with its test and docs extras"
wheels=(dist/resetband-*.whl)
python -m pip uninstall --quiet --yes resetband 2> /dev/null || true
python -m pip install --quiet "${wheels[0]}[test,docs]"
rm -f python/resetband/*.so       # never test a stale in-tree build: pytest imports the installed wheel
step "Rust: fmt, clippy, test"
cargo fmt --all --check
cargo clippy --workspace --all-targets --locked -- -D warnings
# Every kernel (the feature every-isa, as in the release wheels): bit_identity.rs compares the baseline, AVX2 and
# AVX-512 kernels, of which a build for this machine alone would leave some out (crates/rb-core/build.rs).
# The test profile (no optimization) keeps the kernels' lane arrays on the stack unoptimized: the batched
# bit-identity runs of 16-state plants need more than a test thread's default 2 MiB there (release builds do not).
RUST_MIN_STACK=$((64 * 1024 * 1024)) cargo test --workspace --locked --features rb-core/every-isa
# And the kernels of a source build for this machine (`pip install .`): its AVX2 batches of eight lanes run as two
# of four, which bit_identity.rs checks against the single runs.
RUST_MIN_STACK=$((64 * 1024 * 1024)) cargo test -p rb-core --locked --test bit_identity
step "docs: mkdocs build --strict (runs the tutorials, embeds their output)"
site=$(mktemp -d)
NO_MKDOCS_2_WARNING=1 mkdocs build --strict --quiet --site-dir "$site"
step "Python: ruff, pytest"
ruff check python tests benches docs
(cd tests && RESETBAND_SITE="$site" python -m pytest -q -p no:cacheprovider "$@")  # test_docs_render.py: that site
step "wheel: install and run without Rust"
bash scripts/test-wheel.sh
step "done"
