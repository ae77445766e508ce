"""resetband: reset controllers that survive real sensors.

Reset elements (Clegg, FORE/GFORE, SORE, CgLp, CgLp-PID) in closed loop with a quantizing encoder and a
zero-crossing or reset-band reset law, simulated by a Rust core exactly as a sampled motion controller runs.
"""

from __future__ import annotations

from . import examples, families, plotting
from ._core import __version__
from .antiwindup import BackCalculation, Clamp, integrating_states
from .bands import DeltaRule, LimitCycleWarning, NoResetWarning, delta_lemma2, delta_multisine, fourier_components
from .compare import LawComparison, compare_laws
from .controller import Controller
from .delay import DelayEstimate, estimate_delay
from .describing import (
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
    sensitivity_bls,
    sensitivity_df,
    sidf,
)
from .design import CgLpDesign, CgLpPIDDesign, cglp_max_phase, design_cglp, design_cglp_pid
from .elements import cglp, cglp2, cglp_pid, clegg, fore, lead, lead2, pi, pi_ci, sore
from .errors import (
    DelayWarning,
    DesignError,
    DivergenceError,
    DivergenceWarning,
    FitWarning,
    InvalidParameterError,
    ResetbandError,
    ResetbandWarning,
    SaturationWarning,
    UnstableDesignWarning,
    UnstableLoopError,
)
from .export import CExport, export_c
from .filters import Filter, lowpass, lowpass2, lti_filter, notch
from .fit import FitResult, fit
from .frd import FrequencyResponse, frd
from .loop import Loop, SimulationResult, SSigmaResult, TustinWarpingWarning
from .loopshape import ShapedDesign, ShapingStep, shape_loop
from .margins import Margins, MultipleCrossoverWarning, margins
from .observer import Observer, kalman_observer, observer
from .plantset import Normal, PlantSet, normal, uncertain
from .pseudo import PseudoSensitivity, pseudo_sensitivity
from .quantizer import Quantizer
from .reset import (
    AdaptiveBand,
    HysteresisBand,
    NoReset,
    ObserverTrigger,
    ResetBand,
    Schedule,
    Shaped,
    TimeRegularized,
    ZeroCrossing,
)
from .robust import LoopSet, PlantSetResult, SetMargins, SetRule, SetVerdict
from .robust_design import SetDesign
from .sampled import SampledStability, sampled_stability
from .search import TuneLawResult, TuneResult, TuningWarning, delta_sensitivity, linear_range, tune_delta, tune_law
from .signals import MultiSine, Sampled, Sine
from .stability import HBetaResult, hbeta
from .sweep import SweepResult, sweep, sweep_scenarios
from .sweep_run import IncompleteSweepWarning
from .systems import DiscreteStateSpace, ResetSystem, StateSpace, as_statespace, series, ss, tf
from .units import UnitsWarning

__all__ = [
    "AdaptiveBand",
    "BackCalculation",
    "CExport",
    "CgLpDesign",
    "CgLpPIDDesign",
    "Clamp",
    "Controller",
    "DelayEstimate",
    "DelayWarning",
    "DeltaRule",
    "DesignError",
    "DiscreteStateSpace",
    "DivergenceError",
    "DivergenceWarning",
    "Filter",
    "FitResult",
    "FitWarning",
    "FrequencyResponse",
    "HBetaResult",
    "HysteresisBand",
    "IncompleteSweepWarning",
    "InvalidParameterError",
    "LawComparison",
    "LimitCycleWarning",
    "Loop",
    "LoopSet",
    "Margins",
    "MultiSine",
    "MultipleCrossoverWarning",
    "NoReset",
    "NoResetWarning",
    "Normal",
    "Observer",
    "ObserverTrigger",
    "PlantSet",
    "PlantSetResult",
    "PseudoSensitivity",
    "Quantizer",
    "ResetBand",
    "ResetSystem",
    "ResetbandError",
    "ResetbandWarning",
    "SSigmaResult",
    "Sampled",
    "SampledStability",
    # kernel: saturation and divergence flags
    "SaturationWarning",
    "Schedule",
    "SetDesign",
    "SetMargins",
    "SetRule",
    "SetVerdict",
    "Shaped",
    "ShapedDesign",
    "ShapingStep",
    "SimulationResult",
    "Sine",
    "StateSpace",
    "SweepResult",
    "TimeRegularized",
    "TuneLawResult",
    "TuneResult",
    "TuningWarning",
    "TustinWarpingWarning",
    "UnitsWarning",
    "UnstableDesignWarning",
    "UnstableLoopError",
    "ZeroCrossing",
    "__version__",
    "as_statespace",
    "calibrate_gain",
    "cglp",
    "cglp2",
    "cglp_max_phase",
    "cglp_pid",
    "clegg",
    "compare_laws",
    "complementary_sensitivity_bls",
    "complementary_sensitivity_df",
    "crossover",
    "delta_lemma2",
    "delta_multisine",
    "delta_sensitivity",
    "design_cglp",
    "design_cglp_pid",
    "estimate_delay",
    "examples",
    "export_c",
    "families",
    "fit",
    "fore",
    "fourier_components",
    "frd",
    "hbeta",
    "hosidf",
    "integrating_states",
    "kalman_observer",
    "lead",
    "lead2",
    "linear_range",
    "loop_bls",
    "loop_df",
    "lowpass",
    "lowpass2",
    "lti_filter",
    "margins",
    "normal",
    "notch",
    "numeric_hosidf",
    "observer",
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
    "shape_loop",
    "sidf",
    "sore",
    "ss",
    "sweep",
    "sweep_scenarios",
    "tf",
    "tune_delta",
    "tune_law",
    "uncertain",
]
