"""Every controller through the same trips on the same simulated crane, side by side.

:func:`compare_controllers` runs each controller of
:data:`crane_servo.experiments.registry.CONTROLLERS` (or a chosen few) through the paper's
trips (or fewer) on one :class:`~crane_servo.sim.plant.CranePlant` setting, with the same
encoders, voltage limit and Ts, and computes the same figures for all of them
(:mod:`~crane_servo.experiments.metrics` and
:mod:`~crane_servo.experiments.controller_metrics`). :func:`summary_rows` condenses each
controller to one row (the worst trip of each figure), :func:`format_table` prints them,
:func:`write_comparison` writes ``comparison.md``, ``comparison.json`` and
``comparison.png`` into a folder.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ..types.config import CorrectionMode
from .registry import CONTROLLERS, DOUBLE_ONLY, backends
from ..design.gains import Gains
from ..errors import ConfigError, CraneServoError
from ..files.writers import summary_text
from ..model.trips import Trip, paper_trips
from ..target.tools import source_dir
from .closed_loop import ProgressFn
from .controller_metrics import SwingMetrics, swing_metrics
from .metrics import TripMetrics
from .paper import Scenario, run_scenario
from .trace import Trace

__all__ = ["ControllerRun", "run_controller", "compare_controllers", "default_scenario",
           "summary_rows", "format_table", "write_comparison", "TABLE_COLUMNS",
           "build_bench", "bench_instructions", "sweep_pass_rates", "default_sweep"]


@dataclass
class ControllerRun:
    """One controller's run: its trace and figures.

    Attributes
    ----------
    name : str
        Controller name (:data:`~crane_servo.experiments.registry.CONTROLLERS`).
    backend, scalar : str
        What ran it.
    trace : Trace
        One row per sample.
    trips : list of TripMetrics
        The shared figures per trip.
    swing : list of SwingMetrics
        The extra figures per trip.
    faults : int
        OR of the fault bits over the run.
    """

    name: str
    backend: str
    scalar: str
    trace: Trace
    trips: list[TripMetrics]
    swing: list[SwingMetrics]
    faults: int = 0


def default_scenario() -> Scenario:
    """The comparison's setting: the paper's crane and trips, the paper's t_p correction for
    the paper's controller (so its numbers are the paper experiment's)."""
    return Scenario("compare", correction=CorrectionMode.PAPER)


def run_controller(name: str, gains: Gains, scenario: Scenario, backend: str = "library",
                   scalar: str = "double", trips: Sequence[Trip] | None = None,
                   progress: ProgressFn | None = None) -> ControllerRun:
    """Run controller ``name`` through ``trips`` on the scenario's simulated crane.

    A controller that does not run on ``backend`` runs on the Python backend, one built in
    double only (:data:`~crane_servo.experiments.registry.DOUBLE_ONLY`) in double (the run says
    which).
    """
    if backend not in backends(name):
        backend, scalar = "python", "double"
    if name in DOUBLE_ONLY:
        scalar = "double"
    named = dataclasses.replace(scenario, name=name)  # the run (and its progress) by controller
    run = run_scenario(gains, named, backend, scalar, progress,  # type: ignore[arg-type]
                       controller=name, trips=trips)
    config = scenario.controller_config(gains)
    trace = run.trace
    count = (scenario.plant_crane or gains.crane).resolution[2]
    swing = [swing_metrics(t.trip, trace.rows(trace["trip"] == t.trip), config.ts,
                           config.n_final, count, config.travel.u_max) for t in run.trips]
    return ControllerRun(name, backend, scalar, trace, run.trips, swing, run.faults)


def compare_controllers(gains: Gains, names: Sequence[str] = CONTROLLERS,
                        scenario: Scenario | None = None, backend: str = "library",
                        scalar: str = "double", n_trips: int | None = None,
                        progress: ProgressFn | None = None) -> list[ControllerRun]:
    """Run every controller of ``names`` through the same trips (see the module docstring).

    Parameters
    ----------
    gains : Gains
        The paper's design.
    names : sequence of str
        Controllers to run, in the table's order.
    scenario : Scenario, optional
        Crane, plant options, initial swing, trips; default :func:`default_scenario`.
    backend, scalar : str
        Backend and scalar of the controllers that run on it (the others run in Python).
    n_trips : int, optional
        Run only the first ``n_trips`` trips (a reduced run).
    progress : callable, optional
        ``progress(name, done, total)``.

    Raises
    ------
    ConfigError
        For an unknown or repeated controller name or a bad ``n_trips``.
    """
    names = list(names)
    if not names:
        raise ConfigError("no controller to compare")
    for name in names:
        backends(name)  # refuses an unknown name
    if len(set(names)) != len(names):
        raise ConfigError(f"a controller is named twice: {', '.join(names)}")
    scenario = scenario or default_scenario()
    trips = list(scenario.trips or paper_trips(gains.trajectories))
    if n_trips is not None:
        if isinstance(n_trips, bool) or not isinstance(n_trips, int) or not \
                1 <= n_trips <= len(trips):
            raise ConfigError(f"trips must be 1..{len(trips)}, got {n_trips!r:.60}")
        trips = trips[:n_trips]
    return [run_controller(name, gains, scenario, backend, scalar, trips, progress)
            for name in names]


#: ``(key, header, format)`` of the table's columns.
TABLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("controller", "controller", "{}"),
    ("max_swing_deg", "swing in motion deg", "{:.3f}"),
    ("residual_swing_deg", "resid t_p deg", "{:.3f}"),
    ("residual_last_second_deg", "resid last s deg", "{:.3f}"),
    ("swing_settling_s", "settle 1 count s", "{}"),
    ("final_error_x_mm", "e_x end mm", "{:.4f}"),
    ("final_error_l_mm", "e_l end mm", "{:.4f}"),
    ("max_tracking_error_x_mm", "e_x max mm", "{:.3f}"),
    ("max_tracking_error_l_mm", "e_l max mm", "{:.3f}"),
    ("max_abs_voltage_v", "peak |u| V", "{:.2f}"),
    ("energy_x_v2s", "E_x V^2 s", "{:.1f}"),
    ("energy_l_v2s", "E_l V^2 s", "{:.0f}"),
    ("instructions_m4f", "instr/step M4F", "{}"),
    ("sweep_pass", "sweep pass", "{}"),
    ("backend", "backend", "{}"),
)


def summary_rows(runs: Sequence[ControllerRun],
                 instructions: dict[str, int] | None = None,
                 sweep: dict[str, tuple[int, int]] | None = None) -> list[dict[str, Any]]:
    """One row per controller: the worst trip of each figure, the energies summed over trips.

    Parameters
    ----------
    runs : sequence of ControllerRun
        The runs.
    instructions : dict, optional
        Instructions per step on the Cortex-M4F by controller name, where measured.
    sweep : dict, optional
        ``(passed, of)`` scenarios of the robustness sweep by controller name
        (:func:`sweep_pass_rates`), where run.
    """
    rows = []
    for run in runs:
        trips, swing = run.trips, run.swing

        def worst(key: str, items: Sequence[Any] = trips) -> float:
            return float(max(getattr(t, key) for t in items))

        rows.append({
            "controller": run.name,
            "max_swing_deg": worst("max_swing_deg"),
            "residual_swing_deg": worst("residual_swing_deg"),
            "residual_last_second_deg": worst("residual_last_second_deg", swing),
            "swing_settling_s": worst("swing_settling_s", swing),
            "final_error_x_mm": worst("final_error_x_mm"),
            "final_error_l_mm": worst("final_error_l_mm"),
            "max_tracking_error_x_mm": worst("max_tracking_error_x_mm"),
            "max_tracking_error_l_mm": worst("max_tracking_error_l_mm"),
            "max_abs_voltage_v": max(worst("max_abs_voltage_x_v"),
                                     worst("max_abs_voltage_l_v")),
            "energy_x_v2s": float(sum(s.energy_x_v2s for s in swing)),
            "energy_l_v2s": float(sum(s.energy_l_v2s for s in swing)),
            "saturated_fraction": worst("saturated_fraction", swing),
            "instructions_m4f": (instructions or {}).get(run.name),
            "sweep_pass": (sweep or {}).get(run.name),
            "backend": run.backend if run.backend == "python" else f"{run.backend} "
                                                                  f"{run.scalar}",
            "faults": run.faults,
        })
    return rows


def _cell(key: str, fmt: str, value: Any) -> str:
    if value is None:
        return "n/m"
    if key == "swing_settling_s":
        return "> t_p" if math.isinf(value) else f"{value:.2f}"
    if key == "sweep_pass":
        return f"{value[0]}/{value[1]}"
    return fmt.format(value)


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table (``n/m``: not measured; ``> t_p``: not settled)."""
    head = "| " + " | ".join(h for _, h, _ in TABLE_COLUMNS) + " |"
    rule = "|" + "|".join("---" for _ in TABLE_COLUMNS) + "|"
    body = ["| " + " | ".join(_cell(k, f, row[k]) for k, _, f in TABLE_COLUMNS) + " |"
            for row in rows]
    return "\n".join([head, rule, *body])


def write_comparison(runs: Sequence[ControllerRun], rows: Sequence[dict[str, Any]],
                     folder: str | Path, plot: bool = True) -> list[Path]:
    """Write ``comparison.md``, ``comparison.json`` (per-trip figures too) and, with
    ``plot``, ``comparison.png`` into ``folder`` (which must exist)."""
    folder = Path(folder)
    written = [folder / "comparison.md", folder / "comparison.json"]
    written[0].write_text(format_table(rows) + "\n")
    data = {"controllers": [
        {**{k: (None if isinstance(v, float) and math.isinf(v) else v)
            for k, v in row.items()},
         "trips": [dataclasses.asdict(t) for t in run.trips],
         "swing": [{k: (None if isinstance(v, float) and math.isinf(v) else v)
                    for k, v in dataclasses.asdict(s).items()} for s in run.swing]}
        for run, row in zip(runs, rows)]}
    written[1].write_text(summary_text(data))
    if plot:
        from .compare_controllers_plot import plot_comparison
        written.append(plot_comparison(runs, folder / "comparison.png"))
    return written




def build_bench(build_dir: str | Path) -> Path:
    """Configure and build the Cortex-M4F bench ELF into ``build_dir``; return its path.

    Raises
    ------
    CraneServoError
        If cmake or the Arm toolchain is missing or the build fails.
    """
    cmake = shutil.which("cmake")
    if cmake is None or shutil.which("arm-none-eabi-g++") is None:
        raise CraneServoError("the bench needs cmake and arm-none-eabi-g++ (make system)")
    build_dir = Path(build_dir)
    root = source_dir()  # the bench's sources: firmware_sim/baseline_bench/ of the source tree
    toolchain = root / "cmake" / "cortex-m4f.cmake"
    for cmd in ([cmake, "-S", str(root / "firmware_sim" / "baseline_bench"), "-B", str(build_dir),
                 f"-DCMAKE_TOOLCHAIN_FILE={toolchain}"],
                [cmake, "--build", str(build_dir)]):
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        if done.returncode != 0:
            tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
            raise CraneServoError(f"bench build failed: {tail[0]}")
    return build_dir / "baseline_bench.elf"


def bench_instructions(elf: str | Path, qemu: str = "qemu-system-arm",
                       timeout: float = 60.0) -> dict[str, int]:
    """Run the bench ELF under ``qemu -icount shift=0`` (mps2-an386, Cortex-M4F) and return
    the instructions per step of each controller it times.

    Raises
    ------
    CraneServoError
        If QEMU is missing, the run fails or times out, or prints no figure.
    """
    if shutil.which(qemu) is None:
        raise CraneServoError(f"{qemu} is not installed (make system)")
    if not Path(elf).is_file():
        raise CraneServoError(f"{elf} is not a file (build it with build_bench)")
    cmd = [qemu, "-M", "mps2-an386", "-nographic", "-monitor", "none",
           "-semihosting-config", "enable=on,target=native", "-icount", "shift=0",
           "-kernel", str(elf)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise CraneServoError(f"the bench did not finish in {timeout:g} s") from None
    if done.returncode != 0:
        raise CraneServoError(f"the bench exited with {done.returncode}")
    out: dict[str, int] = {}
    # semihosting's SYS_WRITE0 goes to QEMU's stderr (serial and monitor are elsewhere)
    for line in (done.stderr + "\n" + done.stdout).splitlines():
        name, _, value = line.strip().partition(" ")
        if name in CONTROLLERS and value.isdigit():
            out[name] = int(value)
    if not out:
        raise CraneServoError("the bench printed no figure")
    if "paper" in out:
        out.setdefault("paper-no-swing", out["paper"])  # the same step, k_theta = 0
    return out


def default_sweep() -> Path:
    """The default robustness sweep, ``sweeps/default.toml`` of the source tree."""
    return source_dir() / "sweeps" / "default.toml"


def sweep_pass_rates(gains: Gains, names: Sequence[str], n_scenarios: int,
                     spec_path: str | Path | None = None, backend: str = "library",
                     scalar: str = "double", n_trips: int | None = None,
                     progress: ProgressFn | None = None) -> dict[str, tuple[int, int]]:
    """Run every controller through the first ``n_scenarios`` scenarios of a robustness sweep
    and count those that pass the paper's acceptance criteria.

    The scenarios are the sweep's (:func:`crane_servo.experiments.sweep.sampling.scenario_for`:
    plant mismatch, load, rope lengths, noise, initial swing, and the paper controller's swing
    switch, which only ``paper`` obeys), judged as the sweep judges them
    (:func:`crane_servo.experiments.acceptance.criteria_for`: the paper's acceptance
    criteria, the swing one only in the sweep's swing-control half): a scenario passes when
    no step faulted and every trip meets them. The ``paper`` row is the sweep's own result on
    those scenarios.

    Parameters
    ----------
    gains : Gains
        The design.
    names : sequence of str
        Controllers.
    n_scenarios : int
        How many of the sweep's scenarios, from its first (>= 1, at most its sample count).
    spec_path : path
        The sweep spec (default ``sweeps/default.toml``).
    backend, scalar : str
        As :func:`compare_controllers`.
    n_trips : int, optional
        Only the first trips of each scenario.
    progress : callable, optional
        ``progress(name, done, total)``.

    Returns
    -------
    dict
        ``(passed, of)`` by controller name.
    """
    from .acceptance import check_trips, criteria_for
    from .sweep.sampling import sample_table, scenario_for
    from .sweep.spec import load_spec

    spec = load_spec(spec_path if spec_path is not None else default_sweep())
    if isinstance(n_scenarios, bool) or not isinstance(n_scenarios, int) or \
            not 1 <= n_scenarios <= spec.samples:
        raise ConfigError(f"sweep scenarios must be 1..{spec.samples}, got {n_scenarios!r:.60}")
    table = sample_table(spec)
    scenarios = [scenario_for(spec, gains, i, {k: v[i] for k, v in table.items()})
                 for i in range(n_scenarios)]
    out: dict[str, tuple[int, int]] = {}
    for name in names:
        passed = 0
        for scenario in scenarios:
            trips = list(scenario.trips or paper_trips(gains.trajectories))[:n_trips]
            run = run_controller(name, gains, scenario, backend, scalar, trips, progress)
            swing = scenario.k_theta is None or scenario.k_theta > 0
            theta0 = math.degrees(abs(scenario.initial_swing[0]))
            checks = check_trips(run.trips, criteria_for(swing), initial_swing_deg=theta0)
            if run.faults == 0 and all(r.ok for r in checks):
                passed += 1
        out[name] = (passed, len(scenarios))
    return out
