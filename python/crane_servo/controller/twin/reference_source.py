"""Twin of ``reference_source.hpp``: the reference sample the servo law tracks in one step.

A source produces one per step: the paper's LSPB + t_p (:mod:`.lspb_reference`) or a user's
(:meth:`.TwinController.step_with_reference`); docs/algorithm.md "One step".
"""

from __future__ import annotations

from dataclasses import dataclass

from ...types.config import Phase

__all__ = ["ReferenceSample"]


@dataclass(slots=True)
class ReferenceSample:
    """What the servo law tracks in one step (``reference_source.hpp``).

    Attributes
    ----------
    x_rm, v_xrm, l_rm, v_lrm : float
        Reference state per axis [m, m/s].
    a_xr, a_lr : float
        Reference accelerations (feedforward) [m/s^2].
    phase : Phase
        Reported in the signals; it sets the MOVING / CORRECTION flags.
    swing_damping : bool
        Whether ``u_cx = a_xr + k_theta dtheta / cos(theta)`` in this step.
    sample : int
        Sample index reported in the signals.
    """

    x_rm: float
    v_xrm: float
    l_rm: float
    v_lrm: float
    a_xr: float = 0.0
    a_lr: float = 0.0
    phase: Phase = Phase.IDLE
    swing_damping: bool = False
    sample: int = 0
