#!/usr/bin/env bash
# Prints a hash of the source tree as it is now (the commit's tree and any uncommitted change to a tracked file):
# scripts/build-wheels.sh writes it beside the wheel, scripts/test.sh reuses a wheel whose stamp matches.
set -euo pipefail
cd "$(dirname "$0")/.."
{ git rev-parse 'HEAD^{tree}'; git diff HEAD --binary; } | sha256sum | cut -d' ' -f1
