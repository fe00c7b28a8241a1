"""The crane file (``crane.toml``): the crane's model and the controller's design choices.

One file says everything :func:`crane_servo.design.gains.design` needs: Table I per axis, the
load, the encoders and the voltage limit (``[crane]``), the sample time, move timing, poles,
trajectory limits, observer noise and swing gain (``[design]``), and the workspace and rope
limits (``[limits]``). :func:`load_crane` refuses a file with one line ``FILE: FIELD: RULE``;
the schema is in ``docs/guides/crane_files.md``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..design.gains import DesignSettings, Gains
from ..errors import ConfigError, DesignError
from ..model.params import AxisParams, AxisTrajectory, CraneParams, Trajectories, TripTiming
from .document import Document, FileError, read_document
from .limits import (ACCEL_MAX_M_S2, AXIS_MAX, AXIS_MIN, DURATION_MAX_S, GRAVITY_RANGE,
                     K_THETA_MAX_M_S, MASS_MAX_KG, POSITION_MAX_M, ROPE_MAX_M, SPEED_MAX_M_S,
                     TS_RANGE_S, UINT32_MAX, VOLTAGE_MAX_V)

__all__ = ["CRANE_FORMAT", "AxisLimits", "Source", "CraneFile", "load_crane", "crane_from_document"]

#: The ``format`` value of a crane file.
CRANE_FORMAT = "crane_servo.crane/1"

#: Table I symbols of an axis (the keys of ``[crane.travel]`` / ``[crane.hoist]``).
AXIS_KEYS = ("J", "B", "r_g", "R_p", "K", "alpha1", "alpha2")


@dataclass(frozen=True)
class AxisLimits:
    """Trajectory limits of one axis (Table III) and its reference move.

    Attributes
    ----------
    accel_max : float
        LSPB acceleration limit [m/s^2].
    speed_max : float
        LSPB speed limit [m/s].
    start, final : float
        The reference move the design records (Table III's start and end) [m].
    """

    accel_max: float
    speed_max: float
    start: float
    final: float


@dataclass(frozen=True)
class Source:
    """Where a crane file came from: its path and the SHA-256 of its bytes.

    Attributes
    ----------
    path : str
        The file as given.
    sha256 : str
        Hex digest of the file's bytes.
    """

    path: str
    sha256: str

    def provenance(self) -> dict[str, str]:
        """Return ``{"crane_file": path, "crane_sha256": digest}`` for gains.json/headers."""
        return {"crane_file": self.path, "crane_sha256": self.sha256}


@dataclass(frozen=True)
class CraneFile:
    """A crane file, loaded and checked.

    Attributes
    ----------
    name : str
        Free text (default: the file's stem).
    params : CraneParams
        The controller's model of the crane.
    settings : DesignSettings
        Poles, k_theta, observer noise, rope and swing limits.
    timing : TripTiming
        Ts, t_f, t_p.
    travel_limits, hoist_limits : AxisLimits
        Trajectory limits and reference move per axis.
    x_min, x_max : float
        Travel workspace [m].
    source : Source or None
        The file it was read from (None when built in code).
    identification : dict or None
        The file's free-form ``[identification]`` table (how the parameters were found: logs,
        confidence intervals, fit figures); kept and written back, not used by the design.
    """

    name: str
    params: CraneParams
    settings: DesignSettings
    timing: TripTiming
    travel_limits: AxisLimits
    hoist_limits: AxisLimits
    x_min: float
    x_max: float
    source: Source | None = None
    identification: dict[str, Any] | None = None

    def trajectories(self, start: tuple[float, float] | None = None,
                     final: tuple[float, float] | None = None) -> Trajectories:
        """Return the :class:`Trajectories` of a move (default: the reference move).

        Parameters
        ----------
        start, final : (float, float), optional
            ``(x, l)`` at the start and end of the move [m].
        """
        t, h = self.travel_limits, self.hoist_limits
        start = (t.start, h.start) if start is None else start
        final = (t.final, h.final) if final is None else final
        return Trajectories(
            travel=AxisTrajectory(accel=t.accel_max, speed=t.speed_max, start=start[0],
                                  final=final[0]),
            hoist=AxisTrajectory(accel=h.accel_max, speed=h.speed_max, start=start[1],
                                 final=final[1]),
            timing=self.timing)

    def design(self) -> Gains:
        """Design the gains for this crane; the result records the file and its hash.

        Raises
        ------
        FileError
            If the design is refused (the message names the file and the reason).
        """
        from ..design.gains import design
        where = self.source.path if self.source else self.name
        try:
            gains = design(self.params, self.trajectories(), self.settings)
        except (DesignError, ConfigError) as exc:
            raise FileError(f"{where}: design refused: {exc}") from None
        if self.source is None:
            return gains
        return dataclasses.replace(gains, provenance=self.source.provenance())

    @classmethod
    def from_params(cls, params: CraneParams, *, trajectories: Trajectories | None = None,
                    settings: DesignSettings | None = None, x_min: float = 0.0,
                    x_max: float = 0.6, name: str = "crane",
                    identification: dict[str, Any] | None = None) -> "CraneFile":
        """Build a crane file in code (e.g. from identified parameters).

        Parameters
        ----------
        params : CraneParams
            The model.
        trajectories : Trajectories, optional
            Limits, timing and reference move; Table III by default.
        settings : DesignSettings, optional
            Design choices; the paper's by default.
        x_min, x_max : float
            Travel workspace [m].
        name : str
            Free text.
        identification : dict, optional
            The ``[identification]`` table to write (TOML-ready data).
        """
        from ..model.params import paper_trajectories
        tr = paper_trajectories() if trajectories is None else trajectories
        return cls(name=name, params=params, settings=settings or DesignSettings(),
                   timing=tr.timing,
                   travel_limits=AxisLimits(tr.travel.accel, tr.travel.speed, tr.travel.start,
                                            tr.travel.final),
                   hoist_limits=AxisLimits(tr.hoist.accel, tr.hoist.speed, tr.hoist.start,
                                           tr.hoist.final),
                   x_min=float(x_min), x_max=float(x_max), identification=identification)

    def to_dict(self) -> dict[str, Any]:
        """Return the file's content as TOML/JSON-ready data (the schema's layout)."""
        p, s = self.params, self.settings

        def axis_design(i: int, lim: AxisLimits) -> dict[str, Any]:
            out: dict[str, Any] = {
                "poles": list((s.travel_poles, s.hoist_poles)[i]),
                "accel_max_m_s2": lim.accel_max, "speed_max_m_s": lim.speed_max,
                "start_m": lim.start, "final_m": lim.final}
            if s.sigma_fd is not None:
                out["sigma_fd"] = float(s.sigma_fd[i])
            return out

        out: dict[str, Any] = {
            "format": CRANE_FORMAT,
            "name": self.name,
            "crane": {
                "mass_kg": p.mass, "gravity_m_s2": p.gravity, "voltage_limit_v": p.u_max,
                "encoder_counts_per_rev": p.encoder_counts,
                "travel": {k: getattr(p.travel, k) for k in AXIS_KEYS},
                "hoist": {k: getattr(p.hoist, k) for k in AXIS_KEYS},
            },
            "design": {
                "ts_s": self.timing.ts, "t_final_s": self.timing.t_final,
                "t_correction_s": self.timing.t_correction, "k_theta_m_s": s.k_theta,
                "enforce_passivity": s.enforce_passivity,
                "travel": axis_design(0, self.travel_limits),
                "hoist": axis_design(1, self.hoist_limits),
            },
            "limits": {"x_min_m": self.x_min, "x_max_m": self.x_max,
                       "rope_min_m": s.rope_min, "rope_max_m": s.rope_max,
                       "swing_limit_rad": s.swing_limit},
        }
        if self.identification:
            out["identification"] = dict(self.identification)
        return out


def load_crane(path: str | Path) -> CraneFile:
    """Read and check a crane file (``.toml`` or ``.json``).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    CraneFile
        The model, the design choices and the file's path and hash.

    Raises
    ------
    FileError
        ``FILE: FIELD: RULE`` for the first field that breaks a rule (or an unreadable file).
    """
    doc = read_document(path)
    try:
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as exc:  # vanished since it was read
        raise FileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    crane = crane_from_document(doc, default_name=Path(path).stem)
    return dataclasses.replace(crane, source=Source(str(path), digest))


def _axis_params(doc: Document) -> AxisParams:
    # alpha (Coulomb friction) may be 0; the others are > 0 and, like it, within AXIS_MAX.
    values = {k: doc.number(k, required=True, min=0.0 if k.startswith("alpha") else AXIS_MIN,
                            max=AXIS_MAX) for k in AXIS_KEYS}
    doc.done()
    return AxisParams(**values)


def _poles(doc: Document) -> tuple[float, float]:
    poles = doc.numbers("poles", required=True, length=2)
    for p in poles:
        if not abs(p) < 1.0:
            raise doc.error("poles", f"must be inside the unit circle (|p| < 1), got {p:g}")
    return (poles[0], poles[1])


def _samples(doc: Document, key: str, seconds: float, ts: float, even: bool) -> None:
    n = seconds / ts
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise doc.error(key, f"must be a whole number of samples of ts_s = {ts:g}, "
                             f"got {seconds:g} s = {n:.6g} samples")
    if even and (round(n) < 2 or round(n) % 2):
        raise doc.error(key, f"must be an even number (>= 2) of samples, got {round(n)}")
    if round(n) > 2 ** 32 - 1:
        raise doc.error(key, f"is {round(n)} samples, more than the controller's 2^32 - 1")


def crane_from_document(doc: Document, default_name: str = "crane") -> CraneFile:
    """Build a :class:`CraneFile` from a read document (the top-level table).

    Parameters
    ----------
    doc : Document
        The file's top-level table.
    default_name : str
        Name when the file gives none.

    Raises
    ------
    FileError
        The first field that breaks a rule.
    """
    doc.format_tag(CRANE_FORMAT)
    name = doc.string("name", default_name)

    c = doc.table("crane", required=True)
    mass = c.number("mass_kg", required=True, min=0.0, min_exclusive=True, max=MASS_MAX_KG)
    gravity = c.number("gravity_m_s2", 9.81, min=GRAVITY_RANGE[0], max=GRAVITY_RANGE[1])
    u_max = c.number("voltage_limit_v", required=True, min=0.0, min_exclusive=True,
                     max=VOLTAGE_MAX_V)
    counts = c.integer("encoder_counts_per_rev", required=True, min=1, max=UINT32_MAX)
    travel = _axis_params(c.table("travel", required=True))
    hoist = _axis_params(c.table("hoist", required=True))
    c.done()
    params = CraneParams(travel=travel, hoist=hoist, mass=mass, gravity=gravity, u_max=u_max,
                         encoder_counts=counts)

    lim = doc.table("limits")
    x_min = lim.number("x_min_m", 0.0, min=0.0, max=POSITION_MAX_M)
    x_max = lim.number("x_max_m", 0.6, max=POSITION_MAX_M)
    if not x_max > x_min:
        raise lim.error("x_max_m", f"must be > x_min_m = {x_min:g}, got {x_max:g}")
    rope_min = lim.number("rope_min_m", 0.02, min=0.0, min_exclusive=True, max=ROPE_MAX_M)
    rope_max = lim.number("rope_max_m", 0.60, max=ROPE_MAX_M)
    if not rope_max > rope_min:
        raise lim.error("rope_max_m", f"must be > rope_min_m = {rope_min:g}, got {rope_max:g}")
    swing_limit = lim.number("swing_limit_rad", 0.35, min=0.0, max=math.pi / 2,
                             min_exclusive=True)
    lim.done()

    d = doc.table("design")
    ts = d.number("ts_s", 0.01, min=TS_RANGE_S[0], max=TS_RANGE_S[1])
    t_final = d.number("t_final_s", 9.0, min=0.0, min_exclusive=True, max=DURATION_MAX_S)
    t_corr = d.number("t_correction_s", 5.0, min=0.0, min_exclusive=True, max=DURATION_MAX_S)
    _samples(d, "t_final_s", t_final, ts, even=False)
    _samples(d, "t_correction_s", t_corr, ts, even=True)
    k_theta = d.number("k_theta_m_s", 0.2, min=0.0, max=K_THETA_MAX_M_S)
    passivity = d.boolean("enforce_passivity", True)
    axes, sigmas = [], []
    defaults = {"travel": (0.05, 0.50), "hoist": (0.25, 0.05)}
    for axis_name, model, (lo, hi) in (("travel", travel, (x_min, x_max)),
                                       ("hoist", hoist, (rope_min, rope_max))):
        a = d.table(axis_name, required=True)
        poles = _poles(a)
        accel = a.number("accel_max_m_s2", required=True, min=0.0, min_exclusive=True,
                         max=ACCEL_MAX_M_S2)
        speed = a.number("speed_max_m_s", required=True, min=0.0, min_exclusive=True,
                         max=SPEED_MAX_M_S)
        # The reference move: Table III's by default when it fits, else the workspace's ends.
        d_start, d_final = defaults[axis_name]
        if not (lo <= d_start <= hi and lo <= d_final <= hi):
            d_start, d_final = (lo, hi) if axis_name == "travel" else (hi, lo)
        start = a.number("start_m", d_start, min=lo, max=hi)
        final = a.number("final_m", d_final, min=lo, max=hi)
        sigma = a.optional_number("sigma_fd", min=0.0, min_exclusive=True, max=AXIS_MAX)
        a.done()
        axes.append((poles, AxisLimits(accel, speed, start, final)))
        sigmas.append(sigma)
    d.done()
    doc.known("identification")  # free-form: recorded, not checked
    ident = doc.data.get("identification")
    if ident is not None and not isinstance(ident, dict):
        raise doc.error("identification", f"must be a table, got {ident!r:.40}")
    doc.done()
    if passivity and k_theta < 1.5 * axes[1][1].speed_max:
        raise d.error("k_theta_m_s", f"must be >= 1.5 |v_l|max = "
                                     f"{1.5 * axes[1][1].speed_max:g} (theorem condition iv), "
                                     f"got {k_theta:g}; or set enforce_passivity = false")
    sigma_fd = None
    if any(s is not None for s in sigmas):
        sigma_fd = tuple(s if s is not None else max(ax.alpha1, ax.alpha2)
                         for s, ax in zip(sigmas, (travel, hoist)))
    try:
        timing = TripTiming(ts=ts, t_final=t_final, t_correction=t_corr)
        settings = DesignSettings(travel_poles=axes[0][0], hoist_poles=axes[1][0],
                                  k_theta=k_theta, enforce_passivity=passivity,
                                  sigma_fd=sigma_fd,  # type: ignore[arg-type]
                                  rope_min=rope_min, rope_max=rope_max, swing_limit=swing_limit)
    except ConfigError as exc:  # a rule of the model classes not checked above
        raise doc.error("design", str(exc)) from None
    return CraneFile(name=name, params=params, settings=settings, timing=timing,
                     travel_limits=axes[0][1], hoist_limits=axes[1][1], x_min=x_min,
                     x_max=x_max, identification=ident)
