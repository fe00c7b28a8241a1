"""Tests of crane_servo.experiments.plots on a small synthetic experiment (no plant, no
controller)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

try:  # a missing matplotlib is a failure, not a skip
    import matplotlib  # noqa: F401
except ImportError as exc:  # pragma: no cover
    raise ImportError("matplotlib is not installed: `make install` puts it into .venv "
                      "(pyproject.toml dependencies)") from exc

from crane_servo.types.config import HoistZone  # noqa: E402
from crane_servo.design.gains import Gains, design  # noqa: E402
from crane_servo.experiments.metrics import trip_metrics  # noqa: E402
from crane_servo.experiments.paper import Run, Scenario  # noqa: E402
from crane_servo.experiments.plots import FIGURES, plot_experiment  # noqa: E402
from crane_servo.experiments.trace import TRACE_COLUMNS, Trace  # noqa: E402
from crane_servo.model.trips import Trip  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
N_FINAL, N_CORRECTION = 40, 20


@pytest.fixture(scope="module")
def gains() -> Gains:
    """The paper's design with short trips (t_f = 0.4 s, t_p = 0.2 s)."""
    g = design()
    return dataclasses.replace(
        g, config=g.config.replace(n_final=N_FINAL, n_correction=N_CORRECTION))


def synthetic_run(gains: Gains, name: str, k_theta: float, swing: float) -> Run:
    """Two short trips out and back, with smooth moves, a small lag and a decaying swing."""
    trips = (Trip(1, 0.50, 0.05, HoistZone.ACCELERATING),
             Trip(2, 0.05, 0.25, HoistZone.DECELERATING))
    ts, n_trip = gains.config.ts, N_FINAL + N_CORRECTION
    trace = Trace(n_trip * len(trips))
    metrics = []
    x0, l0 = 0.05, 0.25
    for trip in trips:
        first = len(trace)
        for j in range(n_trip):
            k = len(trace)
            s = min(j / N_FINAL, 1.0)
            shape = 3 * s ** 2 - 2 * s ** 3
            x_rm = x0 + (trip.x_target - x0) * shape
            l_rm = l0 + (trip.l_target - l0) * shape
            lag = 2e-4 * math.exp(-j / 10.0)
            x, l = x_rm - lag, l_rm + lag  # noqa: E741
            theta = swing * math.sin(0.5 * k) * math.exp(-k / 50.0)
            row = dict.fromkeys(TRACE_COLUMNS, 0.0)  # the signals the figures do not show
            row.update({
                "trip": trip.number, "k": k, "j": j, "t": k * ts,
                "x": x, "l": l, "v_x": 0.1 * (1 - s), "v_l": -0.05 * (1 - s),
                "theta": theta, "omega": 0.0,
                "x_rm": x_rm, "l_rm": l_rm, "v_xrm": 0.1 * (1 - s), "v_lrm": -0.05 * (1 - s),
                "xhat_x": x + 1e-5, "xhat_l": l - 1e-5,
                "xhat_vx": 0.1 * (1 - s), "xhat_vl": -0.05 * (1 - s),
                "u_x": 20.0 * math.sin(0.3 * j), "u_l": -10.0 * math.cos(0.3 * j),
                "phase": 1 if j < N_FINAL else 2,
            })
            trace.append(row)
        rows = trace.rows(np.arange(len(trace)) >= first)
        end = np.array([rows["x"][-1], 0.0, rows["l"][-1], 0.0, 0.0, 0.0])
        metrics.append(trip_metrics(trip, rows, end, N_FINAL))
        x0, l0 = trip.x_target, trip.l_target
    return Run(scenario=Scenario(name, k_theta=k_theta, trips=trips), trace=trace,
               trips=metrics, final_state=np.zeros(6), backend="python", scalar="double")


def assert_pngs(paths: list[Path], out: Path, names: tuple[str, ...]) -> None:
    assert [p.name for p in paths] == list(names)
    for path in paths:
        assert path.parent == out
        data = path.read_bytes()
        assert len(data) > 1000
        assert data[:8] == PNG_MAGIC


def test_writes_every_figure(gains: Gains, tmp_path: Path) -> None:
    runs = {"swing_control": synthetic_run(gains, "swing_control", 0.2, 0.003),
            "no_swing_control": synthetic_run(gains, "no_swing_control", 0.0, 0.01)}
    out = tmp_path / "plots"
    paths = plot_experiment(runs, gains, out)
    assert_pngs(paths, out, FIGURES)
    assert sorted(p.name for p in out.iterdir()) == sorted(FIGURES)


def test_single_run_and_other_names(gains: Gains, tmp_path: Path) -> None:
    only = {"swing_control": synthetic_run(gains, "swing_control", 0.2, 0.003)}
    assert_pngs(plot_experiment(only, gains, tmp_path / "a"), tmp_path / "a", FIGURES)
    other = {"heavy": synthetic_run(gains, "heavy", 0.2, 0.005)}
    assert_pngs(plot_experiment(other, gains, str(tmp_path / "b")), tmp_path / "b", FIGURES)


def test_no_runs_writes_nothing(gains: Gains, tmp_path: Path) -> None:
    assert plot_experiment({}, gains, tmp_path / "none") == []
    assert not (tmp_path / "none").exists()
