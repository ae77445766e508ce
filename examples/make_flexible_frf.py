"""Writes flexible_frf.csv: a simulated measurement of the flexible stage for examples/flexible.toml.

The frequency response of ``resetband.examples.flexible().plant`` (a 2 kg mass, collocated antiresonance and
resonance at 300 and 420 Hz, a non-collocated mode at 1.1 kHz) at 3000 log-spaced frequencies from 1 Hz to
4.5 kHz, as measured through the drive sampled at 10 kHz: the delay of 1.5 samples (hold and one computation
sample), ``e^(-j omega 1.5 / fs)``, and 1 % complex Gaussian measurement noise (seeded),
``P_meas = P e^(-j omega 1.5 / fs) (1 + 0.01 (n_re + j n_im) / sqrt(2))``. Columns: freq_hz, mag_db, phase_deg
(unwrapped).

    python examples/make_flexible_frf.py         # rewrites examples/flexible_frf.csv
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import resetband as rb

NOISE = 0.01
SEED = 1
POINTS = 3000
RANGE_HZ = (1.0, 4500.0)
FS = 10e3
DELAY_SAMPLES = 1.5
OUT = Path(__file__).resolve().parent / "flexible_frf.csv"


def measured_flexible() -> tuple[np.ndarray, np.ndarray]:
    """``(freq_hz, response)`` of the simulated measurement."""
    f = np.geomspace(*RANGE_HZ, POINTS)
    w = 2 * np.pi * f
    p = rb.examples.flexible().plant.frequency_response(w) * np.exp(-1j * w * DELAY_SAMPLES / FS)
    rng = np.random.default_rng(SEED)
    noise = NOISE * (rng.standard_normal(POINTS) + 1j * rng.standard_normal(POINTS)) / np.sqrt(2)
    return f, p * (1 + noise)


def main(path: Path = OUT) -> None:
    f, p = measured_flexible()
    lines = [
        "# simulated FRF of the flexible stage, 1.5 samples of delay at 10 kHz, 1 % noise (make_flexible_frf.py)",
        "freq_hz,mag_db,phase_deg",
    ]
    mag_db, phase_deg = 20 * np.log10(np.abs(p)), np.degrees(np.unwrap(np.angle(p)))
    lines += [f"{fk:.10g},{mk:.10g},{pk:.10g}" for fk, mk, pk in zip(f, mag_db, phase_deg, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {path} ({POINTS} points)")


if __name__ == "__main__":
    main()
