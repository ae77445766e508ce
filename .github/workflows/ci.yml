# CI: the README's test command (bash scripts/test.sh, what .ci/run runs) on Linux.
# This workflow has not run: the project's machines have no access to GitHub Actions. It is kept small and
# conventional so that it works as written when the repository is hosted there.
name: CI

on:
  push:
    branches: [main]
  pull_request:

permissions:
  contents: read

jobs:
  test:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - uses: dtolnay/rust-toolchain@stable
        with:
          components: rustfmt, clippy
      - uses: Swatinem/rust-cache@v2
      - name: Test (scripts/test.sh)
        run: bash scripts/test.sh
