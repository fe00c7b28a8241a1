"""Play an identification experiment on a plant and log it.

:func:`play_session` closes the low-gain loops of :mod:`~crane_servo.identification.excitation`
around any plant of the closed loop's protocol (:class:`~crane_servo.experiments.closed_loop.Plant`:
the simulated crane, or a link to a real one) and records a log per session: the trace columns
the identification reads (``t``, ``y_x``, ``y_l``, ``y_theta``, ``u_x``, ``u_l``, ``load_mass``)
plus the plant's state (NaN where a real crane gives none) and the reference. A safety limit
(the axis leaves its window, a speed above the limit, a swing above the limit) ends the
session at once (no further command is sent; a real crane's drive stops on its own
watchdog); what was logged up to there is kept.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..experiments.closed_loop import Plant
from ..experiments.trace import Trace
from ..model.params import CraneParams
from ..sim.options import PlantOptions
from ..sim.plant import STATE_NAMES, CranePlant
from .excitation import Excitation, Session, session_signals

__all__ = ["LOG_COLUMNS", "PlayedSession", "play_session", "simulate_excitation",
           "write_logs"]

#: Columns of an identification log.
LOG_COLUMNS = ("k", "t") + STATE_NAMES + ("y_x", "y_l", "y_theta", "u_x", "u_l", "reference",
                                          "load_mass")


@dataclass
class PlayedSession:
    """A session as played.

    Attributes
    ----------
    session : Session
        What was asked.
    trace : Trace
        The log, one row per sample (:data:`LOG_COLUMNS`).
    stopped : str or None
        The safety limit that ended the session early, None if it ran to its end.
    """

    session: Session
    trace: Trace
    stopped: str | None


def play_session(session: Session, plant: Plant, ts: float, u_max: float) -> PlayedSession:
    """Run one session on ``plant`` (already at the session's start) and log it.

    Parameters
    ----------
    session : Session
        The session.
    plant : Plant
        The crane, at rest at the session's start position.
    ts : float
        Sample time [s].
    u_max : float
        Voltage limit [V] the commands are clipped to.
    """
    sig = session_signals(session, ts)
    n = len(sig.reference)
    trace = Trace(n, LOG_COLUMNS)
    i, j = (0, 1) if session.axis == "travel" else (1, 0)
    hold = session.hold
    lo, hi = session.window
    prev: np.ndarray | None = None
    stopped: str | None = None
    theta = np.zeros(n)
    period = max(1, round(2 * math.pi / session.swing_frequency / ts))
    gain = 2.0 * session.swing_drive / session.swing_target  # saturates at half the target
    for k in range(n):
        y = np.asarray(plant.measure(), dtype=float)
        theta[k] = y[2]
        if not lo <= y[i] <= hi:
            stopped = f"{session.axis} left its window [{lo:g}, {hi:g}] m at t = {k * ts:.2f} s"
        elif prev is not None and np.max(np.abs(y[:2] - prev[:2])) / ts > session.speed_limit:
            stopped = f"speed above {session.speed_limit:g} m/s at t = {k * ts:.2f} s"
        elif abs(y[2]) > session.swing_limit:
            stopped = f"swing above {session.swing_limit:g} rad at t = {k * ts:.2f} s"
        if stopped:
            break
        v = float(sig.speed[k])
        direction = (v > 0) - (v < 0)
        friction = session.f_ff[0] if direction > 0 else session.f_ff[1] if direction < 0 else 0
        drive = 0.0
        if session.swing_drive and sig.moving[k]:
            # Pump (-theta) below the target amplitude, damp (+theta) above it.
            peak = np.max(np.abs(theta[max(0, k - period):k + 1]))
            sign = -1.0 if peak < session.swing_target else 1.0
            drive = float(np.clip(sign * gain * y[2], -session.swing_drive,
                                  session.swing_drive))
        u = np.zeros(2)
        u[i] = (session.v_ff * v + direction * friction + session.kp * (sig.reference[k] - y[i])
                + sig.prbs[k] + drive)
        u[j] = session.kp_hold * (hold - y[j])
        u[1] += session.u_gravity
        u = np.clip(u, -u_max, u_max)
        state = np.asarray(plant.state, dtype=float)
        plant.step(u, ts)
        applied = getattr(plant, "applied_voltage", u)  # a real link: what was sent
        trace.append(dict(zip(STATE_NAMES, state), k=k, t=k * ts, y_x=y[0], y_l=y[1],
                          y_theta=y[2], u_x=applied[0], u_l=applied[1],
                          reference=sig.reference[k], load_mass=session.load_mass))
        prev = y
    if stopped:
        trace = trace.rows(np.ones(len(trace), dtype=bool))
    return PlayedSession(session, trace, stopped)


def simulate_excitation(excitation: Excitation, plant_crane: CraneParams | None = None,
                        options: PlantOptions | None = None,
                        progress: Callable[[str], None] | None = None) -> list[PlayedSession]:
    """Play every session of an experiment on the simulated crane.

    Parameters
    ----------
    excitation : Excitation
        The experiment.
    plant_crane : CraneParams, optional
        The simulated crane's own parameters (the truth); default the nominal crane. A
        session with a heavier ``load_mass`` than the nominal crane's adds the difference to
        the plant's load.
    options : PlantOptions, optional
        Friction, sensor noise and quantization of the plant.
    progress : callable, optional
        Called with a line per session.
    """
    truth = plant_crane or excitation.crane
    out = []
    for s in excitation.sessions:
        added = s.load_mass - excitation.crane.mass
        params = dataclasses.replace(truth, mass=truth.mass + added) if added else truth
        x0, l0 = (s.start, s.hold) if s.axis == "travel" else (s.hold, s.start)
        plant = CranePlant(params, options or PlantOptions(),
                           np.array([x0, 0.0, l0, 0.0, 0.0, 0.0]))
        played = play_session(s, plant, excitation.ts, truth.u_max)
        if progress is not None:
            progress(f"{s.name}: {len(played.trace)} samples"
                     + (f", stopped: {played.stopped}" if played.stopped else ""))
        out.append(played)
    return out


def write_logs(played: list[PlayedSession], folder: str | Path) -> list[Path]:
    """Write each session's log as ``<folder>/log_<session name>.csv``; return the paths."""
    paths = []
    for p in played:
        path = Path(folder) / f"log_{p.session.name}.csv"
        p.trace.to_csv(path)
        paths.append(path)
    return paths

