"""The scenario file (``scenario.toml``): what a run does on the (simulated) crane.

The initial state (with an initial swing), the runs (e.g. with and without swing control), the
moves — servo moves to targets, or open-loop excitation (per-axis voltages, inline or from a CSV
file, with safety limits that stop it) — the plant's differences from the model (load, inertia,
damping, force per volt and friction factors, friction model, encoder noise, PWM resolution,
delays) and what to record. :func:`load_scenario` refuses a file with one line
``FILE: FIELD: RULE``; the schema is in ``docs/guides/crane_files.md``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Union

import numpy as np

from ..types.config import CorrectionMode, HoistZone
from ..errors import ConfigError
from ..model.params import CraneParams
from ..model.trips import Trip
from ..sim.options import PlantOptions
from .crane import CraneFile
from .document import Document, FileError, read_document
from .limits import (DURATION_MAX_S, FACTOR_RANGE, INT64_MAX, K_THETA_MAX_M_S, MASS_MAX_KG,
                     MAX_TABLE_BYTES, NOISE_MAX_COUNTS, OMEGA_MAX_DEG_S, POSITION_MAX_M,
                     ROPE_MAX_M, SPEED_MAX_M_S, STATIC_FACTOR_MAX, VOLTAGE_MAX_V, read_text)

__all__ = ["SCENARIO_FORMAT", "InitialState", "RunSpec", "ServoMove", "ExcitationLimits",
           "ExcitationMove", "PlantSpec", "RecordSpec", "ScenarioFile", "load_scenario",
           "scenario_from_document", "read_voltages", "FACTOR_KEYS"]

#: The ``format`` value of a scenario file.
SCENARIO_FORMAT = "crane_servo.scenario/1"
#: Keys of ``[plant.travel]`` / ``[plant.hoist]``: factors on the model's Table I row.
FACTOR_KEYS = ("J_factor", "B_factor", "K_factor", "alpha1_factor", "alpha2_factor")
#: Header of an excitation CSV file.
VOLTAGE_COLUMNS = ("u_x_v", "u_l_v")

_ZONES = {"accelerating": HoistZone.ACCELERATING, "decelerating": HoistZone.DECELERATING}
_CORRECTIONS = {"paper": CorrectionMode.PAPER, "smooth": CorrectionMode.SMOOTH}
_RUN_NAME = re.compile(r"^[A-Za-z0-9_-]+$")  # it becomes a file name (trace_<name>.csv)


@dataclass(frozen=True)
class InitialState:
    """The plant's state at t = 0 (SI units, angles in radians).

    Attributes
    ----------
    x, l : float
        Trolley position and rope length [m].
    v_x, v_l : float
        Their velocities [m/s].
    theta, omega : float
        Swing angle [rad] (positive toward +x) and rate [rad/s].
    """

    x: float
    l: float  # noqa: E741
    v_x: float = 0.0
    v_l: float = 0.0
    theta: float = 0.0
    omega: float = 0.0

    def state(self) -> np.ndarray:
        """Return ``[x, v_x, l, v_l, theta, omega]``."""
        return np.array([self.x, self.v_x, self.l, self.v_l, self.theta, self.omega])


@dataclass(frozen=True)
class RunSpec:
    """One run of the scenario (all the moves, from the initial state).

    Attributes
    ----------
    name : str
        Run name (``trace_<name>.csv``).
    k_theta : float or None
        Swing-damping gain; None keeps the design's, 0 turns swing control off.
    """

    name: str
    k_theta: float | None = None


@dataclass(frozen=True)
class ServoMove:
    """A move of the servo controller to a target.

    Attributes
    ----------
    x, l : float
        Travel and rope-length targets [m].
    zone : HoistZone
        Hoist in the accelerating or decelerating zone.
    dwell : float
        Time the controller holds after the move [s].
    """

    x: float
    l: float  # noqa: E741
    zone: HoistZone = HoistZone.ACCELERATING
    dwell: float = 0.0


@dataclass(frozen=True)
class ExcitationLimits:
    """Safety limits of an open-loop excitation; None takes the crane file's value.

    Attributes
    ----------
    x_min, x_max, l_min, l_max : float or None
        Measured travel position and rope length [m].
    speed_x_max, speed_l_max : float or None
        Measured speeds (backward difference) [m/s]; None = 3 x the design's speed limit.
    swing_max : float or None
        Measured ``|theta|`` [rad]; None = the crane's swing limit.
    """

    x_min: float | None = None
    x_max: float | None = None
    l_min: float | None = None
    l_max: float | None = None
    speed_x_max: float | None = None
    speed_l_max: float | None = None
    swing_max: float | None = None

    def resolved(self, crane: CraneFile) -> "ExcitationLimits":
        """Return the limits with every None replaced by the crane file's value."""
        s = crane.settings
        defaults = dict(x_min=crane.x_min, x_max=crane.x_max, l_min=s.rope_min,
                        l_max=s.rope_max, speed_x_max=3.0 * crane.travel_limits.speed_max,
                        speed_l_max=3.0 * crane.hoist_limits.speed_max, swing_max=s.swing_limit)
        return ExcitationLimits(**{k: (v if getattr(self, k) is None else getattr(self, k))
                                   for k, v in defaults.items()})


@dataclass(frozen=True, eq=False)
class ExcitationMove:
    """An open-loop excitation: voltages played on the plant without the servo controller.

    Attributes
    ----------
    u : numpy.ndarray
        ``(n, 2)`` voltages ``[u_x, u_l]`` [V], one row per sample.
    hoist_bias : {"hold", "none"}
        ``"hold"`` adds the model's holding voltage ``-c_l m g / K_l`` to ``u_l``.
    limits : ExcitationLimits
        Safety limits; the run stops at the first sample that breaks one.
    dwell : float
        Time after the excitation with travel at 0 V and the hoist at its bias [s].
    name : str
        A label.
    file : str or None
        The CSV file the voltages came from (relative to the scenario file), if any.
    """

    u: np.ndarray
    hoist_bias: Literal["hold", "none"] = "hold"
    limits: ExcitationLimits = field(default_factory=ExcitationLimits)
    dwell: float = 0.0
    name: str = "excitation"
    file: str | None = None


#: A move of a scenario: to a target under the servo controller, or open-loop voltages.
Move = Union[ServoMove, ExcitationMove]


@dataclass(frozen=True)
class PlantSpec:
    """How the simulated crane differs from the controller's model.

    Attributes
    ----------
    mass : float or None
        The plant's load [kg]; None = the model's.
    travel, hoist : dict
        Factors on the model's Table I row (keys of :data:`FACTOR_KEYS`, without ``_factor``).
    options : PlantOptions
        Friction model, encoder noise, quantisation, PWM step, integrator.
    input_delay, measurement_delay : int
        Samples by which voltages reach the plant / measurements reach the controller late.
    """

    mass: float | None = None
    travel: dict[str, float] = field(default_factory=dict)
    hoist: dict[str, float] = field(default_factory=dict)
    options: PlantOptions = field(default_factory=PlantOptions)
    input_delay: int = 0
    measurement_delay: int = 0

    def crane(self, model: CraneParams) -> CraneParams:
        """Return the plant's own parameters: the model with this spec's differences."""
        if self.mass is None and not self.travel and not self.hoist:
            return model
        return dataclasses.replace(
            model, mass=model.mass if self.mass is None else self.mass,
            travel=model.travel.scaled(**self.travel) if self.travel else model.travel,
            hoist=model.hoist.scaled(**self.hoist) if self.hoist else model.hoist)


@dataclass(frozen=True)
class RecordSpec:
    """What a run writes besides ``summary.json``.

    Attributes
    ----------
    trace : {"csv", "npz", "none"}
        Trace file format per run.
    plots : bool
        The figures.
    """

    trace: Literal["csv", "npz", "none"] = "csv"
    plots: bool = True


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario file, loaded and checked.

    Attributes
    ----------
    name : str
        Free text (default: the file's stem).
    initial : InitialState
        The plant's state at t = 0.
    correction : CorrectionMode
        The controller's t_p correction.
    runs : tuple of RunSpec
        The runs (each plays all the moves).
    moves : tuple of ServoMove or ExcitationMove
        The moves, in order.
    plant : PlantSpec
        The plant's differences from the model.
    record : RecordSpec
        What to write.
    source : str or None
        The file it was read from.
    """

    name: str
    initial: InitialState
    moves: tuple[Move, ...]
    correction: CorrectionMode = CorrectionMode.SMOOTH
    runs: tuple[RunSpec, ...] = (RunSpec("swing_control"),)
    plant: PlantSpec = field(default_factory=PlantSpec)
    record: RecordSpec = field(default_factory=RecordSpec)
    source: str | None = None

    def trips(self) -> tuple[Trip, ...]:
        """Return the moves as numbered trips (servo moves only; numbers count every move)."""
        return tuple(Trip(i + 1, m.x, m.l, m.zone) for i, m in enumerate(self.moves)
                     if isinstance(m, ServoMove))

    def check(self, crane: CraneFile) -> None:
        """Check the scenario against a crane file: targets in the workspace, rope range,
        dwell times in whole samples.

        Raises
        ------
        FileError
            ``FILE: FIELD: RULE`` for the first field out of the crane's limits.
        """
        where = self.source or self.name
        s = crane.settings
        ws = (crane.x_min, crane.x_max)
        ropes = (s.rope_min, s.rope_max)

        def refuse(fieldname: str, rule: str) -> FileError:
            return FileError(f"{where}: {fieldname}: {rule} (crane file "
                             f"{crane.source.path if crane.source else crane.name})")

        def inside(fieldname: str, value: float, lo_hi: tuple[float, float], what: str) -> None:
            if not lo_hi[0] <= value <= lo_hi[1]:
                raise refuse(fieldname, f"{value:g} m is outside the {what} "
                                        f"[{lo_hi[0]:g}, {lo_hi[1]:g}] m")

        inside("initial.x_m", self.initial.x, ws, "workspace")
        inside("initial.l_m", self.initial.l, ropes, "rope range")
        if not abs(self.initial.theta) < s.swing_limit:
            raise refuse("initial.theta_deg", f"|{math.degrees(self.initial.theta):g}| deg "
                                              f"reaches the swing limit "
                                              f"{math.degrees(s.swing_limit):g} deg")
        ts = crane.timing.ts
        for i, m in enumerate(self.moves):
            n = m.dwell / ts
            if abs(n - round(n)) > 1e-9 * max(1.0, n):
                raise refuse(f"moves[{i}].dwell_s", f"must be a whole number of samples of "
                                                    f"Ts = {ts:g} s, got {m.dwell:g} s")
            if isinstance(m, ServoMove):
                inside(f"moves[{i}].x_m", m.x, ws, "workspace")
                inside(f"moves[{i}].l_m", m.l, ropes, "rope range")
        if self.correction == CorrectionMode.SMOOTH and crane.timing.n_correction < 8:
            raise refuse("controller.correction", f"'smooth' needs t_p >= 8 samples, the "
                                                  f"crane file gives {crane.timing.n_correction}")


def load_scenario(path: str | Path, crane: CraneFile | None = None) -> ScenarioFile:
    """Read and check a scenario file (``.toml`` or ``.json``).

    Parameters
    ----------
    path : str or pathlib.Path
        The file. Excitation CSV files are found relative to its folder.
    crane : CraneFile, optional
        Check the targets against this crane's workspace and rope limits too.

    Returns
    -------
    ScenarioFile

    Raises
    ------
    FileError
        ``FILE: FIELD: RULE`` for the first field that breaks a rule.
    """
    doc = read_document(path)
    scenario = scenario_from_document(doc, base=Path(path).parent, default_name=Path(path).stem)
    scenario = dataclasses.replace(scenario, source=str(path))
    if crane is not None:
        scenario.check(crane)
    return scenario


def read_voltages(path: str | Path, where: str = "") -> np.ndarray:
    """Read an excitation CSV file: header ``u_x_v,u_l_v``, one row of volts per sample.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.
    where : str
        Prefix of messages (the scenario file and field).

    Returns
    -------
    numpy.ndarray
        ``(n, 2)`` voltages.

    Raises
    ------
    FileError
        Unreadable, another header, a value that is not a finite number, or no rows.
    """
    prefix = f"{where}: " if where else ""
    try:
        rows = list(csv.reader(io.StringIO(read_text(path, MAX_TABLE_BYTES), newline="")))
    except FileError as exc:
        raise FileError(f"{prefix}{exc}") from None
    except csv.Error as exc:
        raise FileError(f"{prefix}{path}: not a CSV file ({exc})") from None
    if not rows or tuple(c.strip() for c in rows[0]) != VOLTAGE_COLUMNS:
        raise FileError(f"{prefix}{path}: line 1: the header must be "
                        f"{','.join(VOLTAGE_COLUMNS)}, got {','.join(rows[0]) if rows else ''}")
    out = np.empty((len(rows) - 1, 2))
    for i, row in enumerate(rows[1:]):
        try:
            values = [float(v) for v in row]
        except ValueError:
            values = []
        if len(values) != 2 or not all(abs(v) <= VOLTAGE_MAX_V for v in values):
            raise FileError(f"{prefix}{path}: line {i + 2}: must be two finite numbers within "
                            f"+-{VOLTAGE_MAX_V:g} V, got {','.join(row)!r:.80}")
        out[i] = values
    if not len(out):
        raise FileError(f"{prefix}{path}: no voltage rows")
    return out


def _initial(doc: Document) -> InitialState:
    x = doc.number("x_m", required=True, min=-POSITION_MAX_M, max=POSITION_MAX_M)
    rope = doc.number("l_m", required=True, min=0.0, min_exclusive=True, max=ROPE_MAX_M)
    out = InitialState(x=x, l=rope,
                       v_x=doc.number("v_x_m_s", 0.0, min=-SPEED_MAX_M_S, max=SPEED_MAX_M_S),
                       v_l=doc.number("v_l_m_s", 0.0, min=-SPEED_MAX_M_S, max=SPEED_MAX_M_S),
                       theta=math.radians(doc.number("theta_deg", 0.0, min=-90.0, max=90.0,
                                                     min_exclusive=True, max_exclusive=True)),
                       omega=math.radians(doc.number("omega_deg_s", 0.0,
                                                     min=-OMEGA_MAX_DEG_S,
                                                     max=OMEGA_MAX_DEG_S)))
    doc.done()
    return out


def _runs(doc: Document) -> tuple[RunSpec, ...]:
    doc.known("runs")
    if not doc.has("runs"):
        return (RunSpec("swing_control"),)
    runs = []
    for r in doc.tables("runs", required=True):
        name = r.string("name", required=True)
        if not _RUN_NAME.match(name):
            raise r.error("name", f"must be letters, digits, '_' or '-' (a file name), "
                                  f"got {name!r}")
        if any(x.name == name for x in runs):
            raise r.error("name", f"{name!r} is the name of an earlier run")
        k_theta = r.optional_number("k_theta_m_s", min=0.0, max=K_THETA_MAX_M_S)
        r.done()
        runs.append(RunSpec(name, k_theta))
    return tuple(runs)


def _limits(doc: Document) -> ExcitationLimits:
    def opt(key: str, **kw: Any) -> float | None:
        return doc.optional_number(key, **kw)

    x_min = opt("x_min_m", min=-POSITION_MAX_M, max=POSITION_MAX_M)
    x_max = opt("x_max_m", min=-POSITION_MAX_M, max=POSITION_MAX_M)
    l_min = opt("l_min_m", min=0.0, min_exclusive=True, max=ROPE_MAX_M)
    l_max = opt("l_max_m", min=0.0, min_exclusive=True, max=ROPE_MAX_M)
    for lo, hi, key in ((x_min, x_max, "x_max_m"), (l_min, l_max, "l_max_m")):
        if lo is not None and hi is not None and not hi > lo:
            raise doc.error(key, f"must be > {key.replace('max', 'min')} = {lo:g}, got {hi:g}")
    swing = opt("swing_max_deg", min=0.0, max=90.0, min_exclusive=True)
    out = ExcitationLimits(
        x_min=x_min, x_max=x_max, l_min=l_min, l_max=l_max,
        speed_x_max=opt("speed_x_max_m_s", min=0.0, min_exclusive=True, max=SPEED_MAX_M_S),
        speed_l_max=opt("speed_l_max_m_s", min=0.0, min_exclusive=True, max=SPEED_MAX_M_S),
        swing_max=None if swing is None else math.radians(swing))
    doc.done()
    return out


def _move(doc: Document, base: Path) -> Move:
    kind = doc.string("kind", "servo", choices=("servo", "excitation"))
    dwell = doc.number("dwell_s", 0.0, min=0.0, max=DURATION_MAX_S)
    if kind == "servo":
        out: Move = ServoMove(x=doc.number("x_m", required=True, min=-POSITION_MAX_M,
                                           max=POSITION_MAX_M),
                              l=doc.number("l_m", required=True, min=0.0, min_exclusive=True,
                                           max=ROPE_MAX_M),
                              zone=_ZONES[doc.string("hoist_zone", "accelerating",
                                                     choices=tuple(_ZONES))],
                              dwell=dwell)
        doc.done()
        return out
    name = doc.string("name", "excitation")
    doc.known("file", "u_x_v", "u_l_v")
    inline = doc.has("u_x_v") or doc.has("u_l_v")
    if doc.has("file") == inline:
        raise doc.error("file", "give either file = \"....csv\" or the inline arrays "
                                "u_x_v and u_l_v, not both" if inline else
                                "give file = \"....csv\" or the inline arrays u_x_v and u_l_v")
    file = None
    if inline:
        ux = doc.numbers("u_x_v", required=True, max_abs=VOLTAGE_MAX_V)
        ul = doc.numbers("u_l_v", required=True, max_abs=VOLTAGE_MAX_V)
        if len(ux) != len(ul) or not ux:
            raise doc.error("u_l_v", f"must have as many values as u_x_v ({len(ux)} > 0), "
                                     f"got {len(ul)}")
        u = np.column_stack([ux, ul])
    else:
        file = doc.string("file", required=True)
        u = read_voltages(base / file, where=f"{doc.file}: {doc.field('file')}")
    bias = doc.string("hoist_bias", "hold", choices=("hold", "none"))
    limits = _limits(doc.table("limits"))
    doc.done()
    return ExcitationMove(u=u, hoist_bias=bias, limits=limits,  # type: ignore[arg-type]
                          dwell=dwell, name=name, file=file)


def _factors(doc: Document) -> dict[str, float]:
    doc.known(*FACTOR_KEYS)
    out = {k[:-len("_factor")]: doc.number(k, 1.0, min=FACTOR_RANGE[0], max=FACTOR_RANGE[1])
           for k in FACTOR_KEYS if doc.has(k)}
    doc.done()
    return out


def _plant(doc: Document) -> PlantSpec:
    mass = doc.optional_number("mass_kg", min=0.0, min_exclusive=True, max=MASS_MAX_KG)
    travel, hoist = _factors(doc.table("travel")), _factors(doc.table("hoist"))
    integrator = doc.string("integrator", "rk4", choices=("rk4", "solve_ivp"))
    fr = doc.table("friction")
    friction = fr.boolean("enabled", True)
    model = fr.string("model", "stick_slip", choices=("stick_slip", "tanh"))
    static = fr.number("static_factor", 1.0, min=1.0, max=STATIC_FACTOR_MAX)
    fr.done()
    se = doc.table("sensors")
    noise = se.numbers("noise_counts", (0.0, 0.0, 0.0), length=3, max_abs=NOISE_MAX_COUNTS)
    if min(noise) < 0:
        raise se.error("noise_counts", f"must be >= 0, got {list(noise)}")
    se.known("seed")
    seed = se.integer("seed", required=True, min=0, max=INT64_MAX) if se.has("seed") else None
    quant = se.string("quantization", "round", choices=("round", "floor"))
    se.done()
    ac = doc.table("actuators")
    pwm = ac.number("pwm_step_v", 0.0, min=0.0, max=VOLTAGE_MAX_V)
    delay_in = ac.integer("input_delay_samples", 0, min=0, max=1000)
    delay_out = ac.integer("measurement_delay_samples", 0, min=0, max=1000)
    ac.done()
    doc.done()
    try:
        options = PlantOptions(friction=friction, friction_model=model,  # type: ignore[arg-type]
                               static_factor=static, pwm_step=pwm, noise_std=noise, seed=seed,
                               quantization=quant, integrator=integrator)  # type: ignore
    except ConfigError as exc:
        raise doc.error("options", str(exc)) from None
    return PlantSpec(mass=mass, travel=travel, hoist=hoist, options=options,
                     input_delay=delay_in, measurement_delay=delay_out)


def scenario_from_document(doc: Document, base: Path = Path("."),
                           default_name: str = "scenario") -> ScenarioFile:
    """Build a :class:`ScenarioFile` from a read document (the top-level table).

    Parameters
    ----------
    doc : Document
        The file's top-level table.
    base : pathlib.Path
        Folder that excitation CSV paths are relative to.
    default_name : str
        Name when the file gives none.

    Raises
    ------
    FileError
        The first field that breaks a rule.
    """
    doc.format_tag(SCENARIO_FORMAT)
    name = doc.string("name", default_name)
    initial = _initial(doc.table("initial", required=True))
    ctl = doc.table("controller")
    correction = _CORRECTIONS[ctl.string("correction", "smooth", choices=tuple(_CORRECTIONS))]
    ctl.done()
    runs = _runs(doc)
    moves = tuple(_move(m, base) for m in doc.tables("moves", required=True))
    plant = _plant(doc.table("plant"))
    rec = doc.table("record")
    record = RecordSpec(trace=rec.string("trace", "csv",  # type: ignore[arg-type]
                                         choices=("csv", "npz", "none")),
                        plots=rec.boolean("plots", True))
    rec.done()
    doc.done()
    return ScenarioFile(name=name, initial=initial, moves=moves, correction=correction,
                        runs=runs, plant=plant, record=record)


def correction_name(mode: CorrectionMode) -> str:
    """The file's name of a correction mode (``"paper"`` / ``"smooth"``)."""
    return {v: k for k, v in _CORRECTIONS.items()}[CorrectionMode(mode)]


def zone_name(zone: HoistZone) -> str:
    """The file's name of a hoist zone."""
    return {v: k for k, v in _ZONES.items()}[HoistZone(zone)]
