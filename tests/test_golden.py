"""Bit-identical results: every metric, reset instant and trajectory of the pinned scenarios equals what the
core of release 0.1.0 gave (``golden_scenarios.py``), with every new option at its default."""

from __future__ import annotations

import json

import pytest
from golden_scenarios import GOLDEN, record

EXPECTED = json.loads(GOLDEN.read_text())
GOT = record()


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_scenario_is_bit_identical_to_release_0_1_0(name: str) -> None:
    assert GOT[name] == EXPECTED[name]
