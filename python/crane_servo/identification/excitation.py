"""The identification experiment: what each axis does, designed from the nominal crane.

An experiment is a list of :class:`Session` s, each exciting one axis while a low-gain position
loop holds the other still:

* constant-speed runs in both directions at several speeds (the reference position ramps
  between two points; a type-1 loop follows a ramp at exactly its speed whatever the plant),
  so the steady forces ``B v + alpha`` at each speed separate the viscous damping from the
  Coulomb levels ``alpha1`` (positive motion) and ``alpha2`` (negative motion);
* the corners of the ramps (velocity steps) and a PRBS voltage added during the runs excite the
  time constant ``J / B``;
* for the travel, a swing regulator during the runs builds a swing of about
  :attr:`ExcitationSettings.swing_target` and holds it there: a voltage ``-g_s theta``
  (measured angle) pumps energy into the pendulum while the swing's peak over the last period
  is below the target, ``+g_s theta`` takes it out above (locked to the measured swing, so
  it works whatever the pendulum's true length). The swing's force ``c_x m g sin(theta)``
  on the trolley is known in newtons: it fixes the absolute scale of ``J, B, K`` (the rest
  of the data only gives their ratios);
* for the hoist, the gravity force ``c_l m g`` plays that role, once with the working load and
  once with a known load added (with one load, gravity cannot be told from the Coulomb levels).

The loop is ``u = u_ff + k_p (r - y) + u_prbs + u_swing`` with the nominal feedforward of the
ramp speed (and, for the hoist, of the load's weight); ``k_p`` puts the nominal loop's time
constant at :attr:`ExcitationSettings.loop_time` seconds, slow enough to leave the excitation
mostly to the open-loop plant, and safe on a plant several times stronger or lighter than the
nominal one (a P loop on ``J q'' + B q' = K u`` is stable for any positive gain).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping

import numpy as np

from ..errors import ConfigError
from ..model.params import CraneParams
from ..validation import finite, integer, positive

__all__ = ["Axis", "ExcitationSettings", "Session", "Excitation", "design_excitation",
           "session_signals", "SessionSignals", "load_excitation", "EXCITATION_FORMAT"]

#: The ``format`` value of an experiment file (``excitation.toml``).
EXCITATION_FORMAT = "crane_servo.excitation/1"

#: The axis a session excites.
Axis = Literal["travel", "hoist"]


@dataclass(frozen=True)
class ExcitationSettings:
    """Choices of the experiment designer (all have defaults that suit the paper's crane).

    Attributes
    ----------
    ts : float
        Sample time [s].
    speeds : tuple of float
        Speeds of the constant-speed runs [m/s], each run out and back.
    travel_run, hoist_run : (float, float)
        ``(start, end)`` of the runs [m] (trolley position, rope length); each axis is held
        at its run's start while the other is excited, so the sessions follow each other
        without a repositioning move.
    dwell : float
        Rest between runs [s] (the swing left by a stop rings there).
    loop_time : float
        Time constant of the nominal position loop [s].
    prbs_fraction : float
        PRBS amplitude as a fraction of the nominal voltage of the slowest run.
    swing_drive : float
        Largest voltage of the travel's swing regulator [V]; 0 turns it off.
    swing_target : float
        Swing amplitude the regulator holds [rad].
    added_load : float
        Load added for the second hoist session [kg]; 0 leaves that session out (the hoist's
        absolute scale then cannot be identified).
    margin : float
        Safety window beyond the run's end points [m]: leaving it stops the session.
    speed_limit : float
        A measured speed above this stops the session [m/s].
    swing_limit : float
        A swing above this stops the session [rad].
    seed : int
        Seed of the PRBS.
    """

    ts: float = 0.01
    speeds: tuple[float, ...] = (0.03, 0.06, 0.1)
    travel_run: tuple[float, float] = (0.05, 0.50)
    hoist_run: tuple[float, float] = (0.25, 0.08)
    dwell: float = 1.5
    loop_time: float = 0.3
    prbs_fraction: float = 0.4
    swing_drive: float = 1.5
    swing_target: float = 0.15
    added_load: float = 0.4
    margin: float = 0.05
    speed_limit: float = 1.0
    swing_limit: float = 0.3
    seed: int = 1

    def __post_init__(self) -> None:
        positive("ExcitationSettings.ts", self.ts)
        if not isinstance(self.speeds, (tuple, list)) or not self.speeds:
            raise ConfigError("ExcitationSettings.speeds must be a non-empty list of speeds")
        object.__setattr__(self, "speeds", tuple(
            positive(f"ExcitationSettings.speeds[{i}]", s) for i, s in enumerate(self.speeds)))
        for name in ("travel_run", "hoist_run"):
            pair = getattr(self, name)
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise ConfigError(f"ExcitationSettings.{name} must be (start, end)")
            a, b = (finite(f"ExcitationSettings.{name}[{i}]", v) for i, v in enumerate(pair))
            if a == b:
                raise ConfigError(f"ExcitationSettings.{name}: start and end are equal")
            object.__setattr__(self, name, (a, b))
        if min(self.hoist_run) <= 0:
            raise ConfigError("ExcitationSettings.hoist_run must be rope lengths > 0")
        for name in ("dwell", "prbs_fraction", "swing_drive", "added_load", "margin"):
            positive(f"ExcitationSettings.{name}", getattr(self, name), allow_zero=True)
        for name in ("loop_time", "swing_target", "speed_limit", "swing_limit"):
            positive(f"ExcitationSettings.{name}", getattr(self, name))
        integer("ExcitationSettings.seed", self.seed, low=0)


@dataclass(frozen=True)
class Session:
    """One axis excited while the other is held.

    Attributes
    ----------
    name : str
        ``"travel"``, ``"hoist"`` or ``"hoist_added_load"``: the log's name.
    axis : {"travel", "hoist"}
        The excited axis.
    load_mass : float
        Load on the hook during the session [kg] (the identification needs it).
    start, end : float
        The runs go start -> end -> start [m].
    hold : float
        Position the other axis is held at [m].
    speeds : tuple of float
        Run speeds [m/s].
    dwell : float
        Rest between runs [s].
    kp, kp_hold : float
        Gains of the loops on the excited and the held axis [V/m].
    v_ff, f_ff : float
        Nominal feedforward of the excited axis: volts per m/s of reference speed, and volts
        against the Coulomb friction in the run's direction.
    u_gravity : float
        Hoist feedforward that holds the session's load still in the nominal model,
        ``-c_l m g / K_l`` [V] (added to the hoist in every session).
    prbs_amplitude : float
        PRBS level [V] added during the runs.
    prbs_bit : int
        Samples per PRBS bit.
    swing_drive : float
        Largest voltage of the swing regulator [V] (travel sessions), 0 for none.
    swing_frequency : float
        The nominal pendulum's ``sqrt(g / l)`` [rad/s]: the regulator's peak is taken over
        one period of it.
    swing_target : float
        The swing amplitude the regulator holds [rad].
    window : (float, float)
        Safety window of the excited axis [m].
    speed_limit, swing_limit : float
        Safety limits [m/s], [rad].
    seed : int
        PRBS seed.
    """

    name: str
    axis: Axis
    load_mass: float
    start: float
    end: float
    hold: float
    speeds: tuple[float, ...]
    dwell: float
    kp: float
    kp_hold: float
    v_ff: float
    f_ff: tuple[float, float]
    u_gravity: float
    prbs_amplitude: float
    prbs_bit: int
    swing_drive: float
    swing_frequency: float
    swing_target: float
    window: tuple[float, float]
    speed_limit: float
    swing_limit: float
    seed: int

    def to_dict(self) -> dict[str, Any]:
        """Return the session as TOML/JSON-ready data."""
        out = dataclasses.asdict(self)
        for k, v in out.items():
            if isinstance(v, tuple):
                out[k] = list(v)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Session":
        """Build a session from :meth:`to_dict` data.

        Raises
        ------
        ConfigError
            On a missing or unknown field.
        """
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(names))
        missing = [n for n in names if n not in data]
        if unknown or missing:
            raise ConfigError("excitation session: " + "; ".join(
                ([f"unknown field(s) {', '.join(unknown)}"] if unknown else [])
                + ([f"missing field(s) {', '.join(missing)}"] if missing else [])))
        kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()}
        if kwargs["axis"] not in ("travel", "hoist"):
            raise ConfigError(f"excitation session: axis must be travel or hoist, got "
                              f"{kwargs['axis']!r}")
        return cls(**kwargs)


@dataclass(frozen=True)
class Excitation:
    """The whole experiment: sample time and sessions, and the crane it was designed for.

    Attributes
    ----------
    ts : float
        Sample time [s].
    sessions : tuple of Session
        In the order they are played.
    crane : CraneParams
        The nominal crane the loops and levels were designed from.
    """

    ts: float
    sessions: tuple[Session, ...]
    crane: CraneParams = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Return ``{"ts": ..., "sessions": [...]}`` (the crane is the crane file's)."""
        return {"ts": self.ts, "sessions": [s.to_dict() for s in self.sessions]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], crane: CraneParams) -> "Excitation":
        """Build an experiment from :meth:`to_dict` data and the crane it was designed for."""
        try:
            ts, sessions = data["ts"], data["sessions"]
        except KeyError as exc:
            raise ConfigError(f"excitation: missing field {exc.args[0]}") from None
        return cls(ts=positive("excitation ts", ts),
                   sessions=tuple(Session.from_dict(s) for s in sessions), crane=crane)


def design_excitation(crane: CraneParams,
                      settings: ExcitationSettings | None = None) -> Excitation:
    """Design the identification experiment for a crane from its nominal model.

    Parameters
    ----------
    crane : CraneParams
        The nominal crane (the user's best guess; the experiment must also work on a crane
        several times off it).
    settings : ExcitationSettings, optional
        The designer's choices (defaults suit the paper's crane).

    Returns
    -------
    Excitation
        The hoist session, the travel session and (unless ``added_load == 0``) the hoist
        session with the added load.
    """
    s = settings or ExcitationSettings()
    slow = min(s.speeds)
    sessions = []
    hoist_hold_kp = crane.hoist.B / (crane.hoist.K * s.loop_time)
    travel_hold_kp = crane.travel.B / (crane.travel.K * s.loop_time)
    # The hoist first: raising the load while an earlier swing rings would amplify it
    # (theta grows as l^(-3/4)); the travel session leaves a swing behind, so it comes last.
    order = [("hoist", "hoist", crane.mass), ("travel", "travel", crane.mass)]
    if s.added_load > 0:
        order.append(("hoist_added_load", "hoist", crane.mass + s.added_load))
    for name, axis_name, mass in order:
        ax = getattr(crane, axis_name)
        start, end = s.travel_run if axis_name == "travel" else s.hoist_run
        hold = s.hoist_run[0] if axis_name == "travel" else s.travel_run[0]
        lo, hi = min(start, end), max(start, end)
        u_slow = (ax.B * slow + max(ax.alpha1, ax.alpha2)) / ax.K
        kp = ax.B / (ax.K * s.loop_time)
        swing = s.swing_drive if axis_name == "travel" else 0.0
        sessions.append(Session(
            name=name, axis=axis_name, load_mass=float(mass), start=start, end=end, hold=hold,
            speeds=s.speeds, dwell=s.dwell, kp=kp,
            kp_hold=hoist_hold_kp if axis_name == "travel" else travel_hold_kp,
            v_ff=ax.B / ax.K, f_ff=(ax.alpha1 / ax.K, ax.alpha2 / ax.K),
            u_gravity=-crane.hoist.c * mass * crane.gravity / crane.hoist.K,
            prbs_amplitude=s.prbs_fraction * u_slow,
            prbs_bit=max(1, round(ax.J / ax.B / s.ts)),
            swing_drive=swing, swing_frequency=math.sqrt(crane.gravity / s.hoist_run[0]),
            swing_target=s.swing_target, window=(lo - s.margin, hi + s.margin),
            speed_limit=s.speed_limit, swing_limit=s.swing_limit, seed=s.seed + len(sessions)))
    return Excitation(ts=s.ts, sessions=tuple(sessions), crane=crane)


@dataclass(frozen=True)
class SessionSignals:
    """The open-loop part of a session, sample by sample.

    Attributes
    ----------
    reference : numpy.ndarray
        Reference position of the excited axis [m].
    speed : numpy.ndarray
        Its speed [m/s] (the ramps' speed, 0 at rest).
    prbs : numpy.ndarray
        PRBS voltage [V] (0 outside the runs).
    moving : numpy.ndarray of bool
        True during the runs (the PRBS and the swing regulator act there only).
    """

    reference: np.ndarray
    speed: np.ndarray
    prbs: np.ndarray
    moving: np.ndarray


def session_signals(session: Session, ts: float) -> SessionSignals:
    """Return the reference, its speed, the PRBS and the runs of a session."""
    ref: list[np.ndarray] = []
    spd: list[np.ndarray] = []
    n_dwell = max(1, round(session.dwell / ts))

    def rest(at: float) -> None:
        ref.append(np.full(n_dwell, at))
        spd.append(np.zeros(n_dwell))

    rest(session.start)
    for v in session.speeds:
        for a, b in ((session.start, session.end), (session.end, session.start)):
            n = max(1, math.ceil(abs(b - a) / (v * ts)))
            step = (b - a) / n
            ref.append(a + step * np.arange(1, n + 1))
            spd.append(np.full(n, step / ts))
            rest(b)
    reference = np.concatenate(ref)
    speed = np.concatenate(spd)
    moving = speed != 0
    rng = np.random.default_rng(session.seed)
    bits = rng.choice([-1.0, 1.0], size=len(reference) // session.prbs_bit + 1)
    prbs = np.repeat(bits, session.prbs_bit)[: len(reference)] * session.prbs_amplitude * moving
    return SessionSignals(reference, speed, prbs, moving)


def load_excitation(path: str | Path, crane: CraneParams) -> Excitation:
    """Read an experiment file written by ``crane-servo excite`` (``excitation.toml``/.json).

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    crane : CraneParams
        The nominal crane it was designed for (its crane file's).

    Raises
    ------
    ConfigError
        If the file cannot be read, is not an experiment file, or a session is malformed.
    """
    from ..files.limits import parse_document

    doc = parse_document(path)  # size, UTF-8, nesting, finite numbers (files/limits.py)
    if doc.get("format") != EXCITATION_FORMAT:
        raise ConfigError(f"{path}: format must be {EXCITATION_FORMAT!r}, got "
                          f"{doc.get('format')!r}")
    body = {k: v for k, v in doc.items() if k not in ("format", "crane_file")}
    try:
        return Excitation.from_dict(body, crane)
    except (ConfigError, TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: {exc}") from None
