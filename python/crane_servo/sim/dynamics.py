"""The crane's equations of motion, eqs (6)-(8): the one implementation the plant uses.

State ``[x, v_x, l, v_l, theta, omega]`` (metres, m/s, radians, rad/s), ``theta`` positive
toward +x. With the disturbances of eqs (4), (5) and (17) (docs/paper_readings.md)::

    J_x x'' + B_x x' = K_x u_x - f_dx
    J_l l'' + B_l l' = K_l u_l - f_dl
    l theta'' + C x'' + 2 l' omega + g S = 0

    f_dx = c_x m (S^2 x'' + S l'' - l S omega^2 - g C S) + f_cx
    f_dl = c_l m (l'' + S x'' - l omega^2 - g C) + f_cl,     c_i = r_gi R_pi

Moving the acceleration terms of ``f_d`` to the left gives, at every evaluation, the linear
system (:meth:`CraneDynamics.linear_system`; ``w`` = omega)::

    [J_x + c_x m S^2  c_x m S      0] [x''    ]   [K_x u_x - B_x v_x + c_x m S (l w^2 + g C) - f_cx]
    [c_l m S          J_l + c_l m  0] [l''    ] = [K_l u_l - B_l v_l + c_l m (l w^2 + g C) - f_cl]
    [C                0            l] [theta'']   [-2 v_l w - g S                               ]

It is block lower-triangular: the upper 2x2 block (determinant
``J_x (J_l + c_l m) + c_x m J_l S^2 > 0``) is solved by Cramer's rule, then ``theta''`` by
back substitution -- the exact solution, no linearization. An axis may be *constrained*
(stuck by friction, or locked): its acceleration is 0 and its row gives instead the friction
force that holds it (:attr:`CraneDynamics.holding_forces`). The friction forces ``f_c`` come
from a model of :mod:`crane_servo.sim.friction`.

Physics notes: dividing eq (7) by ``c_x`` and eq (8) by ``c_l`` gives eqs (4)-(5) with
trolley mass ``m_x = J_x / c_x`` and hoist mass ``m_l = J_l / c_l``: the model is the
Lagrangian system of eqs (1)-(3) for *any* ``c_x != c_l``, so with friction and damping off
and constant voltages :meth:`CraneDynamics.energy` is conserved. Positive hoist voltage
lowers the load (increases ``l``); the hoist holds a hanging load still at
``u_l = -c_l m g / K_l`` (:meth:`CraneDynamics.hold_voltage`, about -0.98 V).
"""  # noqa: E501 -- the aligned linear system above is one column too wide to wrap

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..model.params import CraneParams

__all__ = ["CraneDynamics"]

#: ``rhs(x, v_x, l, v_l, theta, omega, u_x, u_l, f_cx, f_cl, free_x, free_l)`` -> d state/dt.
Rhs = Callable[..., tuple[float, float, float, float, float, float]]
#: ``holding_forces(<the same arguments>)`` -> ``(f_cx, f_cl)`` of the constrained axes.
Hold = Callable[..., tuple[float, float]]


class CraneDynamics:
    """Eqs (6)-(8) of one parameter set, on plain floats (the integrators' hot path).

    Parameters
    ----------
    params : CraneParams
        The crane.
    damping : bool
        Viscous damping ``B`` on.

    Attributes
    ----------
    rhs : callable
        ``rhs(x, v_x, l, v_l, theta, omega, u_x, u_l, f_cx, f_cl, free_x, free_l)``: the
        state derivative with friction forces ``f_c`` on the free axes; a constrained
        (``free_* = False``) axis has zero acceleration. The signature is the integrators'
        ``f(*y, *args)``.
    holding_forces : callable
        The same arguments: the friction that keeps each constrained axis' acceleration at 0
        while the free ones move with their ``f_c`` (rows 1-2 solved for the friction);
        0.0 for a free axis.
    """

    def __init__(self, params: CraneParams, damping: bool = True) -> None:
        tr, ho = params.travel, params.hoist
        m, g = float(params.mass), float(params.gravity)
        jx, jl = float(tr.J), float(ho.J)
        kx, kl = float(tr.K), float(ho.K)
        bx, bl = (float(tr.B), float(ho.B)) if damping else (0.0, 0.0)
        mcx, mcl = m * tr.c, m * ho.c
        jl_eff = jl + mcl
        sin, cos = math.sin, math.cos
        self.params = params
        self.damping = damping
        #: The floats the right-hand side computes with (the compiled batch plant,
        #: :mod:`crane_servo.experiments.batch`, takes these very values).
        self.constants = {"g": g, "jx": jx, "jl_eff": jl_eff, "kx": kx, "kl": kl, "bx": bx,
                          "bl": bl, "mcx": mcx, "mcl": mcl}

        def drive(l: float, vx: float, vl: float, s: float, c: float, om: float,  # noqa: E741
                  ux: float, ul: float) -> tuple[float, float]:
            """Right-hand sides of rows 1-2 without friction."""
            cent = l * om * om + g * c
            return (kx * ux - bx * vx + mcx * s * cent, kl * ul - bl * vl + mcl * cent)

        def rhs(x: float, vx: float, l: float, vl: float, th: float, om: float,  # noqa: E741
                ux: float, ul: float, fx: float, fl: float, free_x: bool,
                free_l: bool) -> tuple[float, float, float, float, float, float]:
            s = sin(th)
            c = cos(th)
            r1, r2 = drive(l, vx, vl, s, c, om, ux, ul)
            if not free_x:
                xdd = 0.0
                ldd = (r2 - fl) / jl_eff if free_l else 0.0
            else:
                r1 -= fx
                a11 = jx + mcx * s * s
                if not free_l:
                    xdd = r1 / a11
                    ldd = 0.0
                else:
                    r2 -= fl
                    a12 = mcx * s
                    a21 = mcl * s
                    det = a11 * jl_eff - a12 * a21
                    xdd = (r1 * jl_eff - a12 * r2) / det
                    ldd = (a11 * r2 - a21 * r1) / det
            thdd = -(c * xdd + 2.0 * vl * om + g * s) / l
            return (vx, xdd, vl, ldd, om, thdd)

        def holding_forces(x: float, vx: float, l: float, vl: float, th: float,  # noqa: E741
                           om: float, ux: float, ul: float, fx: float, fl: float,
                           free_x: bool, free_l: bool) -> tuple[float, float]:
            s = sin(th)
            r1, r2 = drive(l, vx, vl, s, cos(th), om, ux, ul)
            if not free_x:
                if not free_l:
                    return (r1, r2)
                return (r1 - mcx * s * (r2 - fl) / jl_eff, 0.0)
            if not free_l:
                return (0.0, r2 - mcl * s * (r1 - fx) / (jx + mcx * s * s))
            return (0.0, 0.0)

        def matrix(th: float, l: float) -> np.ndarray:  # noqa: E741
            s = sin(th)
            return np.array([[jx + mcx * s * s, mcx * s, 0.0], [mcl * s, jl_eff, 0.0],
                             [cos(th), 0.0, l]])

        self.rhs: Rhs = rhs
        self.holding_forces: Hold = holding_forces
        self._drive = drive
        self._matrix = matrix

    def linear_system(self, state: ArrayLike, u: ArrayLike,
                      friction: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(A, b)`` with ``A @ [x'', l'', theta''] = b`` (module docstring).

        ``friction`` is ``[f_cx, f_cl]``; no axis is constrained here.
        """
        x, vx, l, vl, th, om = (float(v) for v in np.asarray(state, float).reshape(6))  # noqa: E741
        ux, ul = (float(v) for v in np.asarray(u, float).reshape(2))
        fx, fl = (float(v) for v in np.asarray(friction, float).reshape(2))
        r1, r2 = self._drive(l, vx, vl, math.sin(th), math.cos(th), om, ux, ul)
        g = float(self.params.gravity)
        b = np.array([r1 - fx, r2 - fl, -2.0 * vl * om - g * math.sin(th)])
        return self._matrix(th, l), b

    def hold_voltage(self) -> float:
        """Hoist voltage that holds a still, hanging load: ``-c_l m g / K_l`` [V]."""
        p = self.params
        return -p.hoist.c * p.mass * p.gravity / p.hoist.K

    def energy(self, state: ArrayLike, u: ArrayLike = (0.0, 0.0)) -> float:
        """Mechanical energy of the whole crane, conserved without friction and damping.

        ``E = T - m g l C - (K_x u_x / c_x) x - (K_l u_l / c_l) l`` with the kinetic energy
        ``T = m_x v_x^2 / 2 + m_l v_l^2 / 2 + m |v_load|^2 / 2`` of the trolley mass
        ``m_x = J_x / c_x``, the hoist mass ``m_l = J_l / c_l`` and the load, whose velocity
        is ``(v_x + v_l S + l w C, -(v_l C - l w S))``. The last two terms are the potential
        of constant motor forces, so ``E`` is conserved for *constant* voltages ``u``, with
        any mix of constrained axes (they have zero velocity and do no work).

        Returns
        -------
        float
            Energy in the units of ``J / c`` times (m/s)^2 (joules for SI ``J``, ``c``).
        """
        x, vx, l, vl, th, om = np.asarray(state, dtype=float).reshape(6)  # noqa: E741
        ux, ul = np.asarray(u, dtype=float).reshape(2)
        p = self.params
        tr, ho = p.travel, p.hoist
        m, g = p.mass, p.gravity
        s, c = math.sin(th), math.cos(th)
        vload2 = vx * vx + vl * vl + (l * om) ** 2 + 2.0 * vx * (vl * s + l * om * c)
        kinetic = 0.5 * (tr.J / tr.c) * vx * vx + 0.5 * (ho.J / ho.c) * vl * vl + 0.5 * m * vload2
        return float(kinetic - m * g * l * c - tr.K * ux / tr.c * x - ho.K * ul / ho.c * l)

    def pendulum_energy(self, state: ArrayLike) -> float:
        """Swing energy per unit mass, ``l^2 w^2 / 2 + g l (1 - cos theta)`` [J/kg].

        Conserved when both axes are at rest and locked and there is no damping of the swing.
        """
        s = np.asarray(state, dtype=float).reshape(6)
        l, th, om = s[2], s[4], s[5]  # noqa: E741
        return float(0.5 * (l * om) ** 2 + self.params.gravity * l * (1.0 - math.cos(th)))
