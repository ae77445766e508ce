"""resetband: reset controllers that survive real sensors.

Reset elements (Clegg, FORE/GFORE, SORE, CgLp, CgLp-PID) in closed loop with a quantizing encoder and a
zero-crossing or reset-band reset law, simulated by a Rust core exactly as a sampled motion controller runs.
"""

from __future__ import annotations

from . import examples, plotting
from ._core import __version__
from .bands import DeltaRule, LimitCycleWarning, NoResetWarning, delta_lemma2, delta_multisine, fourier_components
from .describing import (
    PseudoSensitivity,
    calibrate_gain,
    complementary_sensitivity_bls,
    complementary_sensitivity_df,
    crossover,
    hosidf,
    loop_bls,
    loop_df,
    numeric_hosidf,
    phase_margin,
    process_sensitivity_bls,
    pseudo_sensitivity,
    sensitivity_bls,
    sensitivity_df,
    sidf,
)
from .elements import cglp, cglp2, cglp_pid, clegg, fore, lead, lead2, pi, pi_ci, sore
from .errors import DivergenceError, DivergenceWarning, InvalidParameterError, ResetbandError, UnstableLoopError
from .loop import Loop, SimulationResult, SSigmaResult
from .margins import Margins, MultipleCrossoverWarning, margins
from .quantizer import Quantizer
from .reset import NoReset, ResetBand, Schedule, ZeroCrossing
from .sampled import SampledStability, sampled_stability
from .search import TuneResult, delta_sensitivity, linear_range, tune_delta
from .signals import MultiSine, Sampled, Sine
from .stability import HBetaResult, hbeta
from .sweep import SweepResult, sweep, sweep_scenarios
from .systems import DiscreteStateSpace, ResetSystem, StateSpace, as_statespace, series, ss, tf
from .units import UnitsWarning

__all__ = [
    "DeltaRule",
    "DiscreteStateSpace",
    "DivergenceError",
    "DivergenceWarning",
    "HBetaResult",
    "InvalidParameterError",
    "LimitCycleWarning",
    "Loop",
    "Margins",
    "MultiSine",
    "MultipleCrossoverWarning",
    "NoReset",
    "NoResetWarning",
    "PseudoSensitivity",
    "Quantizer",
    "ResetBand",
    "ResetSystem",
    "ResetbandError",
    "SSigmaResult",
    "Sampled",
    "SampledStability",
    "Schedule",
    "SimulationResult",
    "Sine",
    "StateSpace",
    "SweepResult",
    "TuneResult",
    "UnitsWarning",
    "UnstableLoopError",
    "ZeroCrossing",
    "__version__",
    "as_statespace",
    "calibrate_gain",
    "cglp",
    "cglp2",
    "cglp_pid",
    "clegg",
    "complementary_sensitivity_bls",
    "complementary_sensitivity_df",
    "crossover",
    "delta_lemma2",
    "delta_multisine",
    "delta_sensitivity",
    "examples",
    "fore",
    "fourier_components",
    "hbeta",
    "hosidf",
    "lead",
    "lead2",
    "linear_range",
    "loop_bls",
    "loop_df",
    "margins",
    "numeric_hosidf",
    "phase_margin",
    "pi",
    "pi_ci",
    "plotting",
    "process_sensitivity_bls",
    "pseudo_sensitivity",
    "sampled_stability",
    "sensitivity_bls",
    "sensitivity_df",
    "series",
    "sidf",
    "sore",
    "ss",
    "sweep",
    "sweep_scenarios",
    "tf",
    "tune_delta",
]
