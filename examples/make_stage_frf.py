"""Writes stage_frf.csv: a simulated measurement of the paper's precision stage for examples/stage_frd.toml.

The frequency response of ``resetband.examples.stage().plant`` (P = 3.038e4 / (s^2 + 0.7413 s + 243.3)) at 300
log-spaced frequencies from 1 Hz to 2 kHz, with 1 % complex Gaussian measurement noise (seeded):
``P_meas = P (1 + 0.01 (n_re + j n_im) / sqrt(2))``, ``n_re, n_im`` standard normal. Columns: freq_hz, mag_db,
phase_deg (the phase unwrapped, as an analyser exports it).

    python examples/make_stage_frf.py            # rewrites examples/stage_frf.csv
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import resetband as rb

NOISE = 0.01
SEED = 0
POINTS = 300
RANGE_HZ = (1.0, 2000.0)
OUT = Path(__file__).resolve().parent / "stage_frf.csv"


def measured_stage() -> tuple[np.ndarray, np.ndarray]:
    """``(freq_hz, response)`` of the simulated measurement."""
    f = np.geomspace(*RANGE_HZ, POINTS)
    p = rb.examples.stage().plant.frequency_response(2 * np.pi * f)
    rng = np.random.default_rng(SEED)
    noise = NOISE * (rng.standard_normal(POINTS) + 1j * rng.standard_normal(POINTS)) / np.sqrt(2)
    return f, p * (1 + noise)


def main(path: Path = OUT) -> None:
    f, p = measured_stage()
    lines = [
        "# simulated FRF of the paper's precision stage, 1 % noise (written by make_stage_frf.py)",
        "freq_hz,mag_db,phase_deg",
    ]
    mag_db, phase_deg = 20 * np.log10(np.abs(p)), np.degrees(np.unwrap(np.angle(p)))
    lines += [f"{fk:.10g},{mk:.10g},{pk:.10g}" for fk, mk, pk in zip(f, mag_db, phase_deg, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {path} ({POINTS} points)")


if __name__ == "__main__":
    main()
