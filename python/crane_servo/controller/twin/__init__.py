"""The pure-Python twin of the C++ controller: one module per header it restates, named after it.

:mod:`.lspb`, :mod:`.reference_source`, :mod:`.lspb_reference`, :mod:`.smooth_correction`,
:mod:`.enhanced` and :mod:`.servo_controller` (:class:`TwinController`, with the blocks of
Fig. 2 as its methods). Written from docs/algorithm.md and the paper, not from the C++ code;
the configuration rules of ``config.hpp`` are :mod:`crane_servo.types.config_rules`.
"""

from .enhanced import SHAPING_HALF_MAX, START_LAG_FRACTION, Cubic, shaping_half
from .lspb import CEIL_RTOL, LspbPlan, ceil_tol, plan_lspb
from .lspb_reference import MAX_SAMPLE, LspbReference
from .reference_source import ReferenceSample
from .servo_controller import FRICTION_DEADBAND, SIGNAL_NAMES, TwinController
from .smooth_correction import SmoothCorrection

__all__ = [
    "Cubic",
    "LspbPlan",
    "plan_lspb",
    "ceil_tol",
    "TwinController",
    "ReferenceSample",
    "LspbReference",
    "SmoothCorrection",
    "SIGNAL_NAMES",
    "CEIL_RTOL",
    "FRICTION_DEADBAND",
    "MAX_SAMPLE",
    "SHAPING_HALF_MAX",
    "START_LAG_FRACTION",
    "shaping_half",
]
