"""Input shaping on the paper's tracking loop: the ``zv`` / ``zvd`` baselines.

The paper's servo core (library or twin) tracks, through its step-with-reference entry
(``cs_step_with_reference_*``), a reference whose travel acceleration is the LSPB shaped by
a ZV or ZVD shaper (:mod:`.shaping`, in C++ ``baselines/shaped_profile.hpp`` on the library
backend); the hoist keeps the paper's LSPB. Swing damping is off:
input shaping is open loop in the swing, as the field uses it.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from ...types.config import ControllerConfig, Status
from ..twin import ReferenceSample, TwinController
from ...errors import ConfigError
from .common import MovingController
from .reference import MoveReference
from .shaping import shaped_travel_acceleration

__all__ = ["ShapedController"]


class _LibraryCore:
    """The C++ controller's ``cs_step_with_reference_*`` behind the twin's method name."""

    def __init__(self, config: ControllerConfig, scalar: str) -> None:
        from ..binding import LibraryController

        self.ctl = LibraryController(config, scalar)  # type: ignore[arg-type]
        sfx = {"double": "d", "float": "f", "fixed": "q"}[scalar]
        self._fn = getattr(self.ctl._lib, f"cs_step_with_reference_{sfx}")
        io = "f" if scalar == "float" else "d"
        self._ref = self.ctl._ffi.new(f"cs_reference_{io} *")
        self._u = self.ctl._ffi.new(f"{'float' if io == 'f' else 'double'}[2]")

    def reset(self, x0: float, l0: float) -> None:
        self.ctl.reset(x0, l0)

    def step_with_reference(self, r: ReferenceSample, y_x: float, y_l: float, y_theta: float
                            ) -> tuple[np.ndarray, dict[str, Any]]:
        ref = self._ref
        ref.x_r[0], ref.x_r[1], ref.x_r[2], ref.x_r[3] = r.x_rm, r.v_xrm, r.l_rm, r.v_lrm
        ref.a_r[0], ref.a_r[1] = r.a_xr, r.a_lr
        ref.phase, ref.swing_damping = int(r.phase), int(r.swing_damping)
        status = self.ctl._check(self._fn(self.ctl._handle, ref, y_x, y_l, y_theta, self._u))
        self.ctl.last_status = Status(status)
        return np.array([self._u[0], self._u[1]]), self.ctl.signals()


class ShapedController(MovingController):
    """ZV / ZVD shaped travel reference on the paper's servo loop (a closed-loop Controller).

    Parameters
    ----------
    config : ControllerConfig
        The paper's design (its swing gain is not used).
    kind : {"zv", "zvd"}
        Shaper.
    follow_rope : bool
        Shaper frequency from the rope length at the trip's start (False) or from the hoist
        reference at each sample (True).
    backend : {"library", "python"}
        The servo core: the C++ library or the Python twin.
    scalar : str
        The library's scalar type.
    """

    def __init__(self, config: ControllerConfig, kind: str, follow_rope: bool = False,
                 backend: str = "library", scalar: str = "double") -> None:
        if kind not in ("zv", "zvd"):
            raise ConfigError(f"unknown shaper {kind!r} (zv or zvd)")
        config = config.replace(k_theta=0.0, enforce_passivity=False)
        if backend == "python":
            if scalar != "double":
                raise ConfigError("the Python twin runs in double only")
            self._core: Any = TwinController(config)
        elif backend == "library":
            self._core = _LibraryCore(config, scalar)
        else:
            raise ConfigError(f"unknown backend {backend!r} (library or python)")
        # the library backend plans the shaped profile in C++ too (shaped_profile.hpp)
        shape: Any = shaped_travel_acceleration
        if backend == "library":
            from .binding import library_shaped_profile
            shape = library_shaped_profile
        profile = functools.partial(
            shape, kind, accel_max=config.travel.accel_max,
            speed_max=config.travel.speed_max, gravity=config.gravity, ts=config.ts,
            n_final=config.n_final, follow_rope=follow_rope)
        self._reference = MoveReference(config, profile)
        self._status = Status.OK

    def reset(self, x0: float, l0: float) -> None:
        """Reset the servo core and the reference at ``(x0, l0)``."""
        self._core.reset(x0, l0)
        self._reference.reset(x0, l0)
        self._status = Status.OK

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        """One step of the servo core on the shaped reference sample."""
        r = self._reference.sample()
        u, signals = self._core.step_with_reference(r, float(y_x), float(y_l), float(y_theta))
        self._status = Status.FAULT if signals["faults"] else Status.OK
        if self._status != Status.FAULT:
            self._reference.advance()
        return u, signals
