"""Controllers by name, for every command: the paper's, its enhanced mode, and the baselines.

:func:`build_controller` turns a name of :data:`CONTROLLERS` into a controller that
:func:`crane_servo.experiments.closed_loop.run_loop` drives, from the design and a scenario::

    ctl = build_controller("zvd", gains, Scenario("trip"), backend="python")

================== ===========================================================================
``paper``          the paper's controller, the scenario's swing gain and correction
``paper-no-swing`` the same with ``k_theta = 0``
``zv``, ``zvd``    ZV / ZVD shaped travel reference on the paper's tracking loop, shaper
                   frequency from the rope length at the trip's start
``zv-rope``,       the same, the shaper following the hoist reference's rope length
``zvd-rope``
``lqr``            discrete LQR on the linearised travel + swing model, hoist on the paper's
                   loop (:mod:`crane_servo.controller.baselines.lqr`)
``pid``            cascaded PID per axis, magnitude-optimum tuning
                   (:mod:`crane_servo.controller.baselines.pid`)
``enhanced``       the paper's controller in its enhanced mode
                   (:func:`crane_servo.design.enhanced.enhance`)
================== ===========================================================================

Every controller runs on both backends; the baselines' library backend runs their C++ parts
(``include/crane_servo/baselines/``: the shaped profile on the paper's C++ servo core, the
LQR travel law, the PID axes) in double only, the rest of a baseline (its reference, the
LQR's hoist loop) in Python.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import ConfigError

if TYPE_CHECKING:
    from ..design.gains import Gains
    from .closed_loop import Controller
    from .paper import Scenario
    from ..types.config import ControllerConfig

__all__ = ["CONTROLLERS", "DOUBLE_ONLY", "backends", "build_controller", "controller_config"]

#: Every controller name, in the comparison's order.
CONTROLLERS: tuple[str, ...] = ("paper", "paper-no-swing", "enhanced", "zv", "zvd", "zv-rope",
                                "zvd-rope", "lqr", "pid")

#: Controllers whose library backend is built in double only.
DOUBLE_ONLY: tuple[str, ...] = ("lqr", "pid")


def backends(name: str) -> tuple[str, ...]:
    """Backends controller ``name`` runs on (every one: ``("library", "python")``)."""
    _check_name(name)
    return ("library", "python")


def _check_name(name: str) -> None:
    if name not in CONTROLLERS:
        raise ConfigError(f"unknown controller {name!r:.60} (one of {', '.join(CONTROLLERS)})")


def controller_config(name: str, gains: "Gains",
                      scenario: "Scenario | None" = None) -> "ControllerConfig | None":
    """The configuration controller ``name`` runs: the paper's law (the scenario's swing gain
    and correction), without swing control, or the enhanced mode; None for a baseline (its
    law is not the servo controller's, so no gains header describes it).

    Raises
    ------
    ConfigError
        For an unknown name.
    """
    _check_name(name)
    config = scenario.controller_config(gains) if scenario is not None else gains.config
    if name == "paper":
        return config
    if name == "paper-no-swing":
        return config.replace(k_theta=0.0, enforce_passivity=False)
    if name == "enhanced":
        from ..design.enhanced import enhance

        return enhance(gains).config  # its own swing law and the smooth correction
    return None


def build_controller(name: str, gains: "Gains", scenario: "Scenario | None" = None,
                     backend: str = "library", scalar: str = "double") -> "Controller":
    """Return controller ``name`` for the design ``gains`` and the scenario.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLERS`.
    gains : Gains
        The paper's design (controller model, limits, t_f, t_p).
    scenario : Scenario, optional
        Its swing gain and correction apply to ``paper`` (:meth:`Scenario.controller_config`);
        the baselines take the design's model and limits from it; ``enhanced`` ignores both
        (its own swing law, the smooth correction). Default: the design as is.
    backend : {"library", "python"}
        The C++ library or the Python twin (see :func:`backends`).
    scalar : str
        The library's scalar type.

    Raises
    ------
    ConfigError
        For an unknown name or backend, or a scalar other than double for ``lqr``/``pid``.
    """
    from .closed_loop import make_controller

    _check_name(name)
    if backend not in ("library", "python"):
        raise ConfigError(f"unknown backend {backend!r:.60} (library or python)")
    servo = controller_config(name, gains, scenario)
    if servo is not None:  # the servo controller: the paper's law or its enhanced mode
        return make_controller(servo, backend, scalar)  # type: ignore[arg-type]
    config = scenario.controller_config(gains) if scenario is not None else gains.config
    if name in ("zv", "zvd", "zv-rope", "zvd-rope"):
        from ..controller.baselines.shaped import ShapedController
        kind, _, follow = name.partition("-")
        return ShapedController(config, kind, follow_rope=bool(follow), backend=backend,
                                scalar=scalar)
    if scalar != "double":  # name in DOUBLE_ONLY
        raise ConfigError(f"controller {name} runs in double only")
    if name == "lqr":
        from ..controller.baselines.lqr import LqrController, LqrSettings, design_lqr
        res_x, _, res_theta = gains.crane.resolution
        return LqrController(config, design_lqr(config, LqrSettings(
            x_err=res_x, theta_err=res_theta, x_resolution=res_x, theta_resolution=res_theta)),
            backend=backend)
    from ..controller.baselines.pid import PidController
    return PidController(config, backend=backend)
