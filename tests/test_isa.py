"""The kernels' instruction-set paths (``RESETBAND_ISA``, read once per process) give the pinned results bit for
bit: each path runs the golden scenarios of release 0.1.0 in a fresh interpreter. A path this CPU lacks is
skipped (as is the baseline path in a source build for an AVX2 CPU, crates/rb-core/build.rs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import resetband as rb

HERE = Path(__file__).parent

CHILD = """
import json, sys, warnings
warnings.simplefilter("error")
sys.path.insert(0, {here!r})
from resetband import _core
from golden_scenarios import record
print(json.dumps({{"isa": _core.KERNEL_ISA, "got": record()}}))
"""


def run_with(isa: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "RESETBAND_ISA": isa}
    return subprocess.run([sys.executable, "-c", CHILD.format(here=str(HERE))], env=env, capture_output=True,
                          text=True, timeout=600)  # fmt: skip


@pytest.mark.parametrize("isa", ["baseline", "avx2", "avx512"])
def test_every_kernel_path_gives_the_pinned_results(isa: str) -> None:
    out = run_with(isa)
    if out.returncode != 0 and "lacks the" in out.stderr:
        pytest.skip(f"this CPU or build lacks the {isa} kernel path")
    assert out.returncode == 0, out.stderr
    child = json.loads(out.stdout)
    assert child["isa"] == isa
    expected = json.loads((HERE / "data" / "golden.json").read_text())
    assert child["got"] == expected


def test_an_unknown_path_falls_back_with_a_warning() -> None:
    out = run_with("sse9")
    assert out.returncode != 0
    assert "RuntimeWarning" in out.stderr
    assert 'RESETBAND_ISA = "sse9" is not one of' in out.stderr


def test_the_kernel_path_is_reported() -> None:
    assert rb._core.KERNEL_ISA in ("baseline", "avx2", "avx512")
