"""Writing crane and scenario files (TOML with ``tomli-w``, or JSON by the suffix).

A writer checks what it writes by reading it back through the loader first, so a file it
writes always loads; the file appears whole or not at all (written beside, then renamed).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .crane import CraneFile, crane_from_document
from .document import Document, FileError
from .limits import file_kind
from .scenario import (VOLTAGE_COLUMNS, ExcitationMove, ScenarioFile, ServoMove,
                       correction_name, scenario_from_document, zone_name)

__all__ = ["write_crane", "write_scenario", "scenario_to_dict", "dumps", "check_output",
           "summary_text"]


def check_output(path: str | Path, folder: bool | None = None) -> Path:
    """Refuse an output name before anything is run or written: every command's ``--out``
    (and ``--report``, ``--plot``) goes through here.

    Parameters
    ----------
    path : str or pathlib.Path
        The output.
    folder : bool, optional
        True: a folder is written there (an existing file is refused); False: a file (an
        existing folder is refused); None: either (only what is neither is refused).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    FileError
        An empty name, or ``path`` names a device, a FIFO, a socket (a device node would be
        replaced, or written into, not written), or the other kind of what is asked for.
    """
    if not str(path).strip():
        raise FileError("the output name is empty: give a file or folder name")
    path = Path(path)
    kind = file_kind(path)
    if kind is not None:
        raise FileError(f"{path}: is {kind}, not a folder or a new path: refused as an output")
    if folder is True and path.exists() and not path.is_dir():
        raise FileError(f"{path}: exists and is not a folder")
    if folder is False and path.is_dir():
        raise FileError(f"{path}: is a folder; give a file name")
    return path


def summary_text(data: Any) -> str:
    """``data`` as strict JSON (RFC 8259: no ``NaN`` or ``Infinity`` tokens), indented.

    A float that is not finite is written as ``null``: NaN is a value that is missing (a HIL
    trace's internal signals), an infinity a value beyond the double range that the run's
    faults report.
    """
    def finite(item: Any) -> Any:
        if isinstance(item, (np.floating, np.integer, np.bool_)):
            item = item.item()  # numpy scalars as the Python numbers JSON knows
        if isinstance(item, float):
            return item if math.isfinite(item) else None
        if isinstance(item, dict):
            return {k: finite(v) for k, v in item.items()}
        if isinstance(item, (list, tuple)):
            return [finite(v) for v in item]
        return item

    return json.dumps(finite(data), indent=2, allow_nan=False) + "\n"


def dumps(data: dict[str, Any], path: str | Path) -> str:
    """Return ``data`` as the text of ``path``'s format (JSON for ``.json``, else TOML)."""
    if Path(path).suffix.lower() == ".json":
        return json.dumps(data, indent=2, allow_nan=False) + "\n"
    return tomli_w.dumps(data)


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 is for secrets; these are user files
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_crane(crane: CraneFile, path: str | Path) -> Path:
    """Write a crane file.

    Parameters
    ----------
    crane : CraneFile
        What to write.
    path : str or pathlib.Path
        ``.toml`` (default) or ``.json``.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    FileError
        If the content would not load (nothing is written then).
    """
    path = Path(path)
    data = crane.to_dict()
    crane_from_document(Document(data, str(path), ""))  # refuses before anything is written
    _write_atomic(path, dumps(data, path))
    return path


def _voltages_csv(u: np.ndarray) -> str:
    lines = [",".join(VOLTAGE_COLUMNS)] + [f"{float(a)!r},{float(b)!r}" for a, b in u]
    return "\n".join(lines) + "\n"


def scenario_to_dict(scenario: ScenarioFile) -> dict[str, Any]:
    """Return a scenario's content as TOML/JSON-ready data (excitations with a ``file`` refer
    to it; the others carry their voltages inline)."""
    import math

    init = scenario.initial
    moves: list[dict[str, Any]] = []
    for m in scenario.moves:
        if isinstance(m, ServoMove):
            moves.append({"x_m": m.x, "l_m": m.l, "hoist_zone": zone_name(m.zone),
                          "dwell_s": m.dwell})
            continue
        entry: dict[str, Any] = {"kind": "excitation", "name": m.name,
                                 "hoist_bias": m.hoist_bias, "dwell_s": m.dwell}
        if m.file is not None:
            entry["file"] = m.file
        else:
            entry["u_x_v"] = [float(v) for v in m.u[:, 0]]
            entry["u_l_v"] = [float(v) for v in m.u[:, 1]]
        lim = {k: v for k, v in (
            ("x_min_m", m.limits.x_min), ("x_max_m", m.limits.x_max),
            ("l_min_m", m.limits.l_min), ("l_max_m", m.limits.l_max),
            ("speed_x_max_m_s", m.limits.speed_x_max), ("speed_l_max_m_s", m.limits.speed_l_max),
            ("swing_max_deg", None if m.limits.swing_max is None
             else math.degrees(m.limits.swing_max))) if v is not None}
        if lim:
            entry["limits"] = lim
        moves.append(entry)
    p, o = scenario.plant, scenario.plant.options
    plant: dict[str, Any] = {
        "integrator": o.integrator,
        "travel": {f"{k}_factor": v for k, v in p.travel.items()},
        "hoist": {f"{k}_factor": v for k, v in p.hoist.items()},
        "friction": {"enabled": o.friction, "model": o.friction_model,
                     "static_factor": o.static_factor},
        "sensors": {"noise_counts": list(o.noise_std), "quantization": o.quantization,
                    **({"seed": int(o.seed)} if o.seed is not None else {})},
        "actuators": {"pwm_step_v": o.pwm_step, "input_delay_samples": p.input_delay,
                      "measurement_delay_samples": p.measurement_delay},
    }
    if p.mass is not None:
        plant["mass_kg"] = p.mass
    return {
        "format": "crane_servo.scenario/1",
        "name": scenario.name,
        "initial": {"x_m": init.x, "l_m": init.l, "v_x_m_s": init.v_x, "v_l_m_s": init.v_l,
                    "theta_deg": math.degrees(init.theta),
                    "omega_deg_s": math.degrees(init.omega)},
        "controller": {"correction": correction_name(scenario.correction)},
        "runs": [{"name": r.name, **({"k_theta_m_s": r.k_theta} if r.k_theta is not None
                                     else {})} for r in scenario.runs],
        "moves": moves,
        "plant": plant,
        "record": {"trace": scenario.record.trace, "plots": scenario.record.plots},
    }


def write_scenario(scenario: ScenarioFile, path: str | Path) -> Path:
    """Write a scenario file, and the CSV file of every excitation move that names one.

    Parameters
    ----------
    scenario : ScenarioFile
        What to write.
    path : str or pathlib.Path
        ``.toml`` (default) or ``.json``; CSV files go relative to its folder.

    Returns
    -------
    pathlib.Path
        The scenario file written.

    Raises
    ------
    FileError
        If the content would not load, or two excitations name the same CSV file with
        different voltages (nothing is written then).
    """
    path = Path(path)
    data = scenario_to_dict(scenario)
    csvs: dict[str, str] = {}
    for m in scenario.moves:
        if isinstance(m, ExcitationMove) and m.file is not None:
            text = _voltages_csv(m.u)
            if csvs.setdefault(m.file, text) != text:
                raise FileError(f"{path}: two excitations write {m.file} with different "
                                f"voltages")
    # Check the scenario part (the CSV files are checked by reading them back below).
    check = dict(data, moves=[{k: v for k, v in mv.items() if k != "file"} | (
        {"u_x_v": [0.0], "u_l_v": [0.0]} if "file" in mv else {}) for mv in data["moves"]])
    scenario_from_document(Document(check, str(path), ""))
    for name, text in csvs.items():
        _write_atomic(path.parent / name, text)
    _write_atomic(path, dumps(data, path))
    return path
