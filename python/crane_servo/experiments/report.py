"""Outputs of an experiment: summary.json, trace CSVs, gains and parameters, metric table."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator, Mapping

from ..types.config import ControllerMode, CorrectionMode
from ..types.config_hash import config_hash
from ..design.codegen import write_gains_files
from ..design.gains import Gains
from ..files.writers import summary_text
from ..model.params import save_json
from .paper import Run

__all__ = ["write_outputs", "write_controller_files", "staged_folder", "summary",
           "metrics_table", "largest"]

_TABLE_COLUMNS = (
    ("trip", "trip", "{:d}"),
    ("max_swing_deg", "swing deg", "{:.3f}"),
    ("residual_swing_deg", "resid deg", "{:.4f}"),
    ("final_error_x_mm", "e_x end mm", "{:.4f}"),
    ("final_error_l_mm", "e_l end mm", "{:.4f}"),
    ("max_tracking_error_x_mm", "e_x max mm", "{:.3f}"),
    ("max_tracking_error_l_mm", "e_l max mm", "{:.3f}"),
    ("rms_tracking_error_x_mm", "e_x rms mm", "{:.3f}"),
    ("rms_tracking_error_l_mm", "e_l rms mm", "{:.3f}"),
    ("max_abs_voltage_x_v", "|u_x| V", "{:.2f}"),
    ("max_abs_voltage_l_v", "|u_l| V", "{:.2f}"),
)


def summary(runs: Mapping[str, Run], gains: Gains) -> dict[str, Any]:
    """Return the JSON-ready summary of the runs (metrics, backend, parameter sets)."""
    first = next(iter(runs.values()))
    out: dict[str, Any] = {
        "backend": first.backend,
        "scalar": first.scalar,
        "controller_crane": dataclasses.asdict(gains.crane),
        "trajectories": dataclasses.asdict(gains.trajectories),
        "design_settings": dataclasses.asdict(gains.settings),
    }
    for name, run in runs.items():
        plant = run.scenario.plant_crane or gains.crane
        out[name] = {
            "controller": _controller(run, gains),
            "k_theta": run.scenario.controller_config(gains).k_theta,
            "plant_crane": dataclasses.asdict(plant),
            "plant_options": dataclasses.asdict(run.scenario.plant_options),
            "initial_swing": list(run.scenario.initial_swing),
            "faults": run.faults,
            **run.metrics_dict(),
        }
    return out


def _controller(run: Run, gains: Gains) -> dict[str, Any]:
    """The controller that ran, as summary.json records it (and which gains files hold it)."""
    config = run.ran_config(gains)
    if config is None:
        return {"name": run.controller, "gains": None}
    return {"name": run.controller, "mode": ControllerMode(config.mode).name.lower(),
            "correction": CorrectionMode(config.correction).name.lower(),
            "k_theta": config.k_theta, "config_hash": f"0x{config_hash(config):016x}"}


def write_controller_files(runs: Mapping[str, Run], gains: Gains,
                           out: str | Path) -> dict[str, tuple[str, str] | None]:
    """Write the gains and header of the controller each run ran.

    ``gains.json`` and ``crane_servo_gains.h`` when every run ran one configuration;
    ``gains_<run>.json`` and ``crane_servo_gains_<run>.h`` per run when they differ (the paper's
    experiment: with and without swing control). A baseline's run has none.

    Returns
    -------
    dict
        Run name -> the two file names (None for a baseline).
    """
    configs = {name: run.ran_config(gains) for name, run in runs.items()}
    distinct = {config_hash(c) for c in configs.values() if c is not None}
    files: dict[str, tuple[str, str] | None] = {}
    for name, config in configs.items():
        if config is None:
            files[name] = None
            continue
        paths = write_gains_files(gains, config, out, "" if len(distinct) == 1 else f"_{name}")
        files[name] = (paths[0].name, paths[1].name)
    return files


def metrics_table(runs: Mapping[str, Run]) -> str:
    """Return a compact text table of every trip of every run."""
    head = f"{'run':<17}" + "".join(f"{label:>11}" for _, label, _ in _TABLE_COLUMNS)
    lines = [head, "-" * len(head)]
    for name, run in runs.items():
        for t in run.trips:
            lines.append(f"{name:<17}" + "".join(
                f"{fmt.format(getattr(t, key)):>11}" for key, _, fmt in _TABLE_COLUMNS))
    return "\n".join(lines)


def largest(runs: Mapping[str, Run], key: str) -> dict[str, float]:
    """Return the largest value of a metric over the trips, per run."""
    return {name: max(getattr(t, key) for t in run.trips) for name, run in runs.items()}


def write_outputs(runs: Mapping[str, Run], gains: Gains, out: str | Path,
                  plots: bool = True) -> Path:
    """Write everything of an experiment into one folder.

    Writes ``summary.json``, ``trace_<run>.csv``, the gains and header of each run's
    controller (:func:`write_controller_files`), ``controller_crane.json``,
    ``trajectories.json`` and, with ``plots``, the PNG figures.

    Returns
    -------
    pathlib.Path
        The output folder.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = summary(runs, gains)
    for name, files in write_controller_files(runs, gains, out).items():
        data[name]["controller"]["gains"] = list(files) if files else None
    (out / "summary.json").write_text(summary_text(data))
    for name, run in runs.items():
        run.trace.to_csv(out / f"trace_{name}.csv")
    save_json(gains.crane, out / "controller_crane.json")
    save_json(gains.trajectories, out / "trajectories.json")
    if plots:
        from .plots import plot_experiment
        plot_experiment(runs, gains, out)
    return out



@contextlib.contextmanager
def staged_folder(out: str | Path) -> Iterator[Path]:
    """Write an output folder all at once: yield a temporary folder beside ``out``, and when
    the block completes move what it holds into ``out``.

    A block that fails leaves ``out`` as it was (the old output, or no folder), never half of
    a new one. Everything that can be refused early is, before the block runs: an empty name,
    an ``out`` that is a file, a device, a FIFO or a socket, a folder that cannot be created
    or written. Files of ``out`` that the block does not write are kept; an entry that
    cannot replace its namesake in ``out`` (a file where a folder is) is refused before
    anything moves. The stage (``files/staging.py``) names the process that owns it, so a
    later run removes the stage of one killed by SIGKILL.

    Raises
    ------
    ConfigError
        If ``out`` is empty or exists and is not a folder, or an entry cannot be moved in.
    OSError
        If ``out`` or the folder beside it cannot be created or written.
    """
    from ..files.staging import check_moves, make_stage
    from ..files.writers import check_output

    out = check_output(out, folder=True)  # not a file, device, FIFO or socket
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)  # a bad name or place fails here, before the run
    stage: Path | None = None
    try:
        with tempfile.TemporaryFile(dir=out):  # out is writable
            pass
        if created:  # made again when the output moves in: a killed run leaves no folder
            out.rmdir()
        stage = make_stage(out)  # and the stages of killed runs go (files/staging.py)
        yield stage
        check_moves(stage, out)  # every entry can replace its old one, or none moves
        out.mkdir(exist_ok=True)
        for entry in sorted(stage.iterdir()):
            os.replace(entry, out / entry.name)  # same file system: each one atomic
    except BaseException:
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
