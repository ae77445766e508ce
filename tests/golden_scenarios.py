"""The scenarios whose every metric and reset instant is pinned in ``data/golden.json``: recorded with the core
of release 0.1.0, so that speed changes and new options (at their defaults) are held to bit-identical results.
``python golden_scenarios.py`` rewrites the file; do that only for a deliberate change of semantics."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

import resetband as rb

GOLDEN = Path(__file__).with_name("data") / "golden.json"


def runs() -> dict[str, tuple[rb.Loop, object, float]]:
    """``{name: (loop, reference, duration)}`` of single trajectories."""
    mass, stage = rb.examples.mass(), rb.examples.stage()
    sine = rb.Sine(5e-3, 50.0)
    double = rb.MultiSine([rb.Sine(5e-3, 2 * math.pi * 5), rb.Sine(5e-3 / 3, 2 * math.pi * 25)])
    sampled = np.sin(np.arange(8000) * 2 * math.pi * 7 / 10e3) * 4e-3
    switch = rb.Schedule([(0.0, rb.ZeroCrossing()), (0.4, rb.ResetBand(20e-6))])
    return {
        "mass_zc_q": (mass.loop(), sine, 0.8),
        "mass_band_q": (mass.loop(reset=rb.ResetBand(20e-6)), sine, 0.8),
        "mass_zc_ideal": (mass.loop(quantized=False), sine, 0.8),
        "mass_schedule": (mass.loop(reset=switch), sine, 0.8),
        "mass_floor_noise": (rb.examples.mass("floor").loop(noise_std=2e-6, seed=7), sine, 0.8),
        "mass_double": (mass.loop(reset=rb.ResetBand(67e-6)), double, 0.8),
        "mass_sampled_dist": (mass.loop(disturbance=rb.Sine(0.3, 300.0)), sampled, 0.8),
        "mass_noreset": (mass.loop(reset=rb.NoReset()), sine, 0.8),
        "stage_zc": (stage.loop(), rb.Sine(30e-6, 2 * math.pi * 7.9), 0.8),
        "stage_band": (stage.loop(reset=rb.ResetBand(150e-9)), rb.Sine(30e-6, 2 * math.pi * 7.9), 0.8),
    }


def sweeps() -> dict[str, rb.SweepResult]:
    """Batched runs (SIMD lanes) whose metrics are pinned too."""
    mass = rb.examples.mass()
    loop = mass.loop()
    return {
        "mass_delta_omega": rb.sweep(loop, omega=[30.0, 50.0, 100.0], amplitude=5e-3, delta=np.linspace(0, 60e-6, 7),
                                     duration=0.6, progress=False),
        "mass_noise_seeds": rb.sweep(loop.with_(reset=rb.ResetBand(20e-6)), omega=50.0, amplitude=5e-3,
                                     noise_std=[0.0, 1e-6], seed=[0, 1, 2, 3, 4], duration=0.6, progress=False),
    }


def _digest(x: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest()


def record() -> dict[str, object]:
    """Every pinned number: metrics as float.hex, reset instants, digests of the trajectories."""
    out: dict[str, object] = {}
    for name, (loop, ref, duration) in runs().items():
        res = loop.simulate(ref, duration)
        out[name] = {
            "metrics": {k: float(v).hex() for k, v in sorted(res.metrics.items())},
            "resets": np.flatnonzero(res.reset).tolist(),
            "u": _digest(res.u),
            "y_q": _digest(res.y_q),
        }
    for name, sw in sweeps().items():
        out[name] = {f: [float(v).hex() for v in np.ravel(sw[f])] for f in ("max_abs_e", "max_abs_e_q", "rms", "rms_q",
                                                                              "resets_window", "resets_total")}
    return out


if __name__ == "__main__":
    GOLDEN.write_text(json.dumps(record(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
