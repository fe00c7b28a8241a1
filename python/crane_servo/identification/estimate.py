"""Estimate each axis' model from identification logs: an output-error fit with scipy.

The model of one axis, eq (7)/(8) with the crane forces that the measurements give::

    M q'' + B q' = K (u - w sgn(q')) + d,      alpha1 = K w+, alpha2 = K w-

with, for the travel, ``M = J_x`` and ``d = c_x m sin(theta) (l omega^2 + g cos(theta))``
(the swing's pull on the trolley), and for the hoist ``M = J_l + c_l m`` and
``d = c_l m (l omega^2 + g cos(theta))`` (the load's weight and the swing's centripetal
pull), from the measured ``theta``, ``l`` and the log's load mass ``m``. The forces ``d``
are known in the crane's own units, so they fix the absolute scale of ``J, B, K`` that the
voltage response alone leaves open (see :mod:`~crane_servo.identification.excitation`).

While an axis moves in one direction the model is linear, and its zero-order-hold solution
over a sample is exact (``d`` taken as the mean of its two ends). The fit cuts every log into
*segments* of motion in one direction (the measured speed beyond ``min_speed`` the same way
on consecutive samples, :func:`segments`), simulates each from its own initial position and
speed and minimises the difference between simulated and measured positions over all segments
of all logs of the axis with ``scipy.optimize.least_squares`` (parameters
``log J, log B, log K, w+, w-``). The initial states enter linearly and are solved exactly
inside every evaluation (variable projection), so the outer fit has five parameters. Fitting
positions, not differences of them, averages the encoder quantization out instead of dividing
it by ``Ts``. Neglected: the swinging load's ``c_x m sin^2(theta)`` inertia on the trolley and
the trolley's ``sin(theta) x''`` pull on the hoist (below 1 % of the terms kept for swings up
to 10 deg; the hoist sessions hold the trolley still).

Confidence intervals: ``cov = s^2 (Jac^T Jac)^-1`` of the projected residual's Jacobian at
the optimum (it accounts for the initial states), ``s^2`` the residual variance; 95 %
intervals (1.96 sigma) of the physical and discrete parameters by the delta method. The
residuals of quantized positions are not white and the neglected terms are not in them, so
the intervals are indicative.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.optimize
import scipy.signal

from ..design.gains import discretize_axis
from ..errors import CraneServoError
from ..experiments.trace import Trace
from ..model.params import AxisParams, CraneParams
from .excitation import Axis

__all__ = ["IdentificationError", "LogData", "Segment", "AxisFit", "Identification",
           "log_data", "read_logs", "segments", "fit_axis", "identify", "Z95"]

#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054

#: Columns an identification log must have.
REQUIRED = ("t", "y_x", "y_l", "y_theta", "u_x", "u_l")


class IdentificationError(CraneServoError):
    """The logs cannot identify the model (missing columns, no motion, singular fit)."""


@dataclass(frozen=True)
class LogData:
    """One log, as the fit reads it.

    Attributes
    ----------
    name : str
        Where it came from (file name).
    axis : {"travel", "hoist"}
        The axis it excites (the one that moved the most).
    ts : float
        Sample time [s].
    y : numpy.ndarray, shape (n, 3)
        Measured ``x``, ``l`` [m], ``theta`` [rad].
    u : numpy.ndarray, shape (n, 2)
        Applied voltages [V].
    load_mass : float
        Load mass during the log [kg].
    """

    name: str
    axis: Axis
    ts: float
    y: np.ndarray
    u: np.ndarray
    load_mass: float


def log_data(trace: Trace, name: str, load_mass: float | None = None,
             axis: Axis | None = None, u_max: float | None = None) -> LogData:
    """Read a log from a trace (any trace with :data:`REQUIRED` columns).

    Parameters
    ----------
    trace : Trace
        The log.
    name : str
        Its name in messages.
    load_mass : float, optional
        The load [kg]; default the trace's ``load_mass`` column.
    axis : {"travel", "hoist"}, optional
        The excited axis; default the one whose measured position spans more.
    u_max : float, optional
        The motors' voltage limit [V]: commanded voltages beyond it are clipped to it (what
        the amplifier applied).

    Raises
    ------
    IdentificationError
        If a column is missing, the log is too short, or the load mass is unknown.
    """
    missing = [c for c in REQUIRED if c not in trace.index]
    if missing:
        raise IdentificationError(f"{name}: the log has no column(s) {', '.join(missing)}")
    if len(trace) < 50:
        raise IdentificationError(f"{name}: {len(trace)} samples are too few to identify")
    t = trace["t"]
    ts = float(np.median(np.diff(t)))
    if not ts > 0 or np.max(np.abs(np.diff(t) - ts)) > 1e-6 * ts + 1e-12:
        raise IdentificationError(f"{name}: the samples are not evenly spaced in t")
    if load_mass is None:
        if "load_mass" not in trace.index:
            raise IdentificationError(f"{name}: no load_mass column; give the load mass")
        load_mass = float(np.median(trace["load_mass"]))
    y = np.column_stack([trace["y_x"], trace["y_l"], trace["y_theta"]])
    u = np.column_stack([trace["u_x"], trace["u_l"]])
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(u)) and math.isfinite(load_mass)
            and load_mass > 0):  # checked before the clip: an inf is not the limit
        raise IdentificationError(f"{name}: the measurements, voltages or load mass are not "
                                  f"all finite (and the mass > 0)")
    if u_max is not None:
        u = np.clip(u, -u_max, u_max)
    if axis is None:
        spans = np.ptp(y[:, :2], axis=0)
        axis = "travel" if spans[0] >= spans[1] else "hoist"
    return LogData(name, axis, ts, y, u, float(load_mass))


def read_logs(path: str, crane: CraneParams, load_mass: float | None = None) -> list[LogData]:
    """Read a log file (trace CSV or .npz) as one log per move.

    A trace of ``crane-servo run`` holds every move of the scenario, numbered in its ``trip``
    column: each move becomes a log (``PATH#move``), so a travel excitation and a hoist
    excitation in one run are fitted each to its axis.

    Parameters
    ----------
    path : str
        The file.
    crane : CraneParams
        The nominal crane (voltage limit; default load mass when the log has none).
    load_mass : float, optional
        The load during the log [kg]; default the log's ``load_mass`` column, else the
        crane's mass.

    Raises
    ------
    LogError
        A value no crane could have logged (:func:`~.log_check.check_log`), naming the
        file, the column and the row.
    """
    from .log_check import check_log

    trace = Trace.load(path)
    check_log(trace, str(path), crane)  # column by column, before anything is fitted
    if load_mass is None and "load_mass" not in trace.index:
        load_mass = crane.mass
    if "trip" not in trace.index or len(np.unique(trace["trip"])) < 2:
        return [log_data(trace, str(path), load_mass, u_max=crane.u_max)]
    out = []
    for number, rows in trace.trips():
        if len(rows) >= 50:
            out.append(log_data(rows, f"{path}#{number}", load_mass, u_max=crane.u_max))
    return out


@dataclass(frozen=True)
class Segment:
    """Samples ``[start, stop)`` of a log where the axis moves one way (``direction`` +-1)."""

    log: int
    start: int
    stop: int
    direction: int


def segments(log: LogData, index: int = 0, min_speed: float = 0.01, trim: int = 2,
             min_length: int = 30) -> list[Segment]:
    """Cut a log into segments of motion in one direction.

    Parameters
    ----------
    log : LogData
        The log.
    index : int
        The log's number (stored in the segments).
    min_speed : float
        A sample belongs to a segment when the measured speed over the samples before and
        after it are both beyond this, the same way [m/s] (well above zero, so that the axis
        certainly slips throughout: the friction is one level).
    trim : int
        Samples left out at both ends of a segment (where the speed is near ``min_speed``).
    min_length : int
        Shorter segments are left out.
    """
    q = log.y[:, 0 if log.axis == "travel" else 1]
    d = np.diff(q) / log.ts
    step = np.where(d > min_speed, 1, np.where(d < -min_speed, -1, 0))
    sign = np.zeros(len(q), dtype=int)
    sign[1:-1] = np.where(step[:-1] == step[1:], step[1:], 0)
    out = []
    k = 0
    n = len(q)
    while k < n:
        if sign[k] == 0:
            k += 1
            continue
        start = k
        while k < n and sign[k] == sign[start]:
            k += 1
        if k - start - 2 * trim >= min_length:
            out.append(Segment(index, start + trim, k - trim, int(sign[start])))
    return out


def _forces(log: LogData, crane: CraneParams) -> np.ndarray:
    """Known crane force ``d`` of the excited axis per sample, mean of each sample's ends."""
    th, ll = log.y[:, 2], log.y[:, 1]
    om = np.gradient(th, log.ts)
    m, g = log.load_mass, crane.gravity
    centre = ll * om ** 2 + g * np.cos(th)
    if log.axis == "travel":
        d = crane.travel.c * m * np.sin(th) * centre
    else:
        d = crane.hoist.c * m * centre
    return np.append(0.5 * (d[:-1] + d[1:]), d[-1])


@dataclass(frozen=True)
class _Prepared:
    log: LogData
    seg: Segment
    q: np.ndarray       # measured position over the segment
    u: np.ndarray       # applied voltage
    d: np.ndarray       # known force
    c_m: float          # load inertia added to the hoist (0 for the travel)


def _simulate(p: np.ndarray, part: _Prepared) -> tuple[np.ndarray, np.ndarray]:
    """A segment simulated with parameters ``p`` from rest at 0, and the response to a unit
    initial speed: positions are ``x0 + v0 * unit + forced``."""
    ts = part.log.ts
    J, B, K = np.exp(p[:3])
    w = p[3] if part.seg.direction > 0 else -p[4]
    M = J + part.c_m
    a = math.exp(-B * ts / M)
    h1 = M / B * (1.0 - a)
    F = K * (part.u - w) + part.d
    v = scipy.signal.lfilter([0.0, (1.0 - a) / B], [1.0, -a], F)
    inc = h1 * v + (ts - h1) / B * F
    forced = np.concatenate(([0.0], np.cumsum(inc[:-1])))
    unit = h1 * (1.0 - a ** np.arange(len(part.q))) / (1.0 - a)
    return forced, unit


def _fit_segment(p: np.ndarray, part: _Prepared) -> np.ndarray:
    """Simulated positions of a segment with its best initial position and speed (the two
    enter linearly: solved exactly, so the outer fit sees only the model's parameters)."""
    forced, unit = _simulate(p, part)
    basis = np.column_stack([np.ones_like(unit), unit])
    coef, *_ = np.linalg.lstsq(basis, part.q - forced, rcond=None)
    return forced + basis @ coef


@dataclass(frozen=True)
class AxisFit:
    """The fit of one axis.

    Attributes
    ----------
    axis : {"travel", "hoist"}
        Which axis.
    params : AxisParams
        The identified axis (``r_g``, ``R_p`` kept from the nominal crane).
    ci95 : dict
        Half-widths of the 95 % intervals of ``J``, ``B``, ``K``, ``alpha1``, ``alpha2``,
        ``a``, ``b``, ``bd``.
    a, b, bd : float
        The discrete model (:func:`~crane_servo.design.gains.discretize_axis`).
    rms_residual : float
        RMS of measured minus simulated position [m].
    n_samples, n_segments : int
        Samples and segments the fit used.
    logs : tuple of str
        The logs of the axis.
    simulated : list of (str, numpy.ndarray, numpy.ndarray, numpy.ndarray)
        Per segment: log name, sample indices, measured and simulated positions (plots).
    """

    axis: Axis
    params: AxisParams
    ci95: dict[str, float]
    a: float
    b: float
    bd: float
    rms_residual: float
    n_samples: int
    n_segments: int
    logs: tuple[str, ...]
    simulated: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]

    def relative_ci(self, name: str) -> float:
        """Half-width of the 95 % interval of a parameter over its value."""
        value = getattr(self.params, name) if hasattr(self.params, name) else getattr(self, name)
        return self.ci95[name] / abs(value) if value else math.inf


def fit_axis(logs: Sequence[LogData], crane: CraneParams, axis: Axis,
             min_speed: float = 0.01) -> AxisFit:
    """Fit one axis' ``J, B, K, alpha1, alpha2`` to every log that excites it.

    Parameters
    ----------
    logs : sequence of LogData
        Logs of this axis (others are ignored).
    crane : CraneParams
        The nominal crane: ``c = r_g R_p`` and ``g`` are taken as known, its axis as the
        starting point of the fit.
    axis : {"travel", "hoist"}
        The axis.
    min_speed : float
        See :func:`segments`.

    Raises
    ------
    IdentificationError
        If no log excites the axis, no segment of motion is found, or the fit is singular
        (e.g. the hoist with a single load: add the session with the added load).
    """
    mine = [lg for lg in logs if lg.axis == axis]
    if not mine:
        raise IdentificationError(f"no log excites the {axis}")
    nominal = getattr(crane, axis)
    parts: list[_Prepared] = []
    col = 0 if axis == "travel" else 1
    for i, lg in enumerate(mine):
        d = _forces(lg, crane)
        c_m = nominal.c * lg.load_mass if axis == "hoist" else 0.0
        for s in segments(lg, i, min_speed):
            parts.append(_Prepared(lg, s, lg.y[s.start:s.stop, col], lg.u[s.start:s.stop, col],
                                   d[s.start:s.stop], c_m))
    if not parts:
        raise IdentificationError(f"{axis}: no segment of motion faster than {min_speed} m/s "
                                  f"in {', '.join(lg.name for lg in mine)}")
    if axis == "hoist" and len({lg.load_mass for lg in mine}) < 2:
        raise IdentificationError(
            "hoist: every log has the same load mass, so the load's weight cannot be told "
            "from the Coulomb friction; add a log with a known added load")
    n_seg = len(parts)
    z0 = np.array([math.log(nominal.J), math.log(nominal.B), math.log(nominal.K),
                   nominal.alpha1 / nominal.K, nominal.alpha2 / nominal.K])

    def residuals(z: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            r = np.concatenate([_fit_segment(z, part) - part.q for part in parts])
        # A trial step to absurd parameters (a = 1 to machine precision): a large residual
        # sends the trust region back.
        return r if np.all(np.isfinite(r)) else np.full_like(r, 1.0)

    try:
        res = scipy.optimize.least_squares(residuals, z0, x_scale=[1.0, 1.0, 1.0, 0.1, 0.1],
                                           method="trf", xtol=1e-12, ftol=1e-12,
                                           gtol=1e-12, max_nfev=100)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise IdentificationError(f"{axis}: the fit failed: {exc}") from None
    n_res = len(res.fun)
    z = res.x
    # The projected residual's Jacobian gives the parameters' covariance with the
    # segments' initial states already accounted for (variable projection).
    jac = np.asarray(res.jac)
    dof = max(1, n_res - len(z) - 2 * n_seg)
    s2 = float(res.fun @ res.fun) / dof
    singular = IdentificationError(f"{axis}: the fit is singular (the logs of "
                                   f"{', '.join(lg.name for lg in mine)} do not excite every "
                                   f"parameter)")
    if not np.all(np.isfinite(jac)) or np.linalg.cond(jac) > 1e10:
        raise singular
    cov = np.linalg.inv(jac.T @ jac) * s2
    J, B, K = (float(v) for v in np.exp(z[:3]))
    w1, w2 = float(z[3]), float(z[4])
    params = dataclasses.replace(nominal, J=J, B=B, K=K, alpha1=max(K * w1, 0.0),
                                 alpha2=max(K * w2, 0.0))
    # Delta method: physical quantities as functions of z[:5].
    def physical(p: np.ndarray) -> np.ndarray:
        j, b, k = np.exp(p[:3])
        ax = dataclasses.replace(nominal, J=float(j), B=float(b), K=float(k))
        a_, b_, bd_ = discretize_axis(ax, mine[0].ts)
        return np.array([j, b, k, k * p[3], k * p[4], a_, b_, bd_])

    base = physical(z[:5])
    grad = np.empty((8, 5))
    for i in range(5):
        h = 1e-6 * max(1.0, abs(z[i]))
        zp = z[:5].copy()
        zp[i] += h
        grad[:, i] = (physical(zp) - base) / h
    sd = np.sqrt(np.maximum(np.diag(grad @ cov @ grad.T), 0.0))
    names = ("J", "B", "K", "alpha1", "alpha2", "a", "b", "bd")
    ci = {n: float(Z95 * s) for n, s in zip(names, sd)}
    simulated = []
    for part in parts:
        sim = _fit_segment(z, part)
        idx = np.arange(part.seg.start, part.seg.stop)
        simulated.append((part.log.name, idx, part.q, sim))
    a, b, bd = (float(v) for v in base[5:])
    return AxisFit(axis=axis, params=params, ci95=ci, a=a, b=b, bd=bd,
                   rms_residual=float(np.sqrt(np.mean(res.fun ** 2))), n_samples=n_res,
                   n_segments=n_seg, logs=tuple(lg.name for lg in mine), simulated=simulated)


@dataclass(frozen=True)
class Identification:
    """Both axes identified, and the crane they give.

    Attributes
    ----------
    travel, hoist : AxisFit
        The fits.
    crane : CraneParams
        The nominal crane with both axes replaced by the identified ones.
    rope_offset : float or None
        Effective rope length minus the measured one [m] from the free swings, None if the
        logs have none (:func:`rope_offset`).
    rope_offset_ci95 : float or None
        Its 95 % half-width [m].
    """

    travel: AxisFit
    hoist: AxisFit
    crane: CraneParams
    rope_offset: float | None = None
    rope_offset_ci95: float | None = None

    def axes(self) -> tuple[AxisFit, AxisFit]:
        """Return ``(travel, hoist)``."""
        return (self.travel, self.hoist)


def identify(logs: Sequence[LogData], crane: CraneParams,
             min_speed: float = 0.01) -> Identification:
    """Identify both axes from the logs and return the identified crane.

    Parameters
    ----------
    logs : sequence of LogData
        Every log (each excites the travel or the hoist).
    crane : CraneParams
        The nominal crane (known constants ``r_g``, ``R_p``, ``m``, ``g``, encoders,
        voltage limit; starting point of the fit).
    min_speed : float
        See :func:`segments`.
    """
    from .swing import rope_offset

    travel = fit_axis(logs, crane, "travel", min_speed)
    hoist = fit_axis(logs, crane, "hoist", min_speed)
    ident = dataclasses.replace(crane, travel=travel.params, hoist=hoist.params)
    offset = rope_offset([lg for lg in logs if lg.axis == "travel"], crane.gravity)
    return Identification(travel, hoist, ident, *(offset or (None, None)))
