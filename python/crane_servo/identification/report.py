"""The fit report: a table per axis, JSON, and plots (measured vs simulated, residuals)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..model.params import CraneParams
from .estimate import AxisFit, Identification

__all__ = ["PARAMETERS", "report_lines", "report_dict", "errors_against", "plot_fit",
           "write_report"]

#: Physical parameters of an axis, in report order.
PARAMETERS = ("J", "B", "K", "alpha1", "alpha2")


def report_lines(ident: Identification, nominal: CraneParams) -> list[str]:
    """Return the report as text lines: per axis, each parameter with its 95 % interval and
    the nominal value, the discrete model, the residual; then the rope offset."""
    lines = []
    for fit in ident.axes():
        nom = getattr(nominal, fit.axis)
        lines.append(f"{fit.axis}: {fit.n_segments} segments, {fit.n_samples} samples from "
                     f"{len(fit.logs)} log(s), rms residual {fit.rms_residual * 1e6:.1f} um")
        for name in PARAMETERS:
            value, rel = getattr(fit.params, name), 100 * fit.relative_ci(name)
            lines.append(f"  {name:<6} = {value:.6g} +- {fit.ci95[name]:.2g} ({rel:.2f} %)"
                         f"   nominal {getattr(nom, name):.6g}")
        lines.append(f"  a = {fit.a:.6f} +- {fit.ci95['a']:.1g}  b = {fit.b:.6e} +- "
                     f"{fit.ci95['b']:.1g}  bd = {fit.bd:.6f} +- {fit.ci95['bd']:.1g}")
        lines.append(f"  equivalent mass J/c = {fit.params.J / fit.params.c:.4g} kg, "
                     f"time constant J/B = {1e3 * fit.params.J / fit.params.B:.4g} ms")
    if ident.rope_offset is None:
        lines.append("rope offset: no free swing in the logs")
    else:
        lines.append(f"rope offset (effective minus measured rope length): "
                     f"{ident.rope_offset * 1e3:+.2f} +- {ident.rope_offset_ci95 * 1e3:.2f} mm")
    return lines


def errors_against(ident: Identification, truth: CraneParams) -> dict[str, float]:
    """Relative errors ``identified / true - 1`` of every axis parameter (``travel.J`` ...)."""
    out = {}
    for fit in ident.axes():
        tp = getattr(truth, fit.axis)
        for name in PARAMETERS:
            true = getattr(tp, name)
            out[f"{fit.axis}.{name}"] = getattr(fit.params, name) / true - 1 if true else np.nan
    return out


def report_dict(ident: Identification) -> dict[str, Any]:
    """Return the report as JSON-ready data."""
    def axis(fit: AxisFit) -> dict[str, Any]:
        return {"params": dataclasses.asdict(fit.params), "ci95": fit.ci95, "a": fit.a,
                "b": fit.b, "bd": fit.bd, "rms_residual_m": fit.rms_residual,
                "n_samples": fit.n_samples, "n_segments": fit.n_segments,
                "logs": list(fit.logs)}
    return {"travel": axis(ident.travel), "hoist": axis(ident.hoist),
            "rope_offset_m": ident.rope_offset, "rope_offset_ci95_m": ident.rope_offset_ci95}


def plot_fit(fit: AxisFit, path: str | Path) -> Path:
    """Plot measured and simulated positions of every segment, and the residuals."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    offset = 0
    for i, (name, _idx, measured, simulated) in enumerate(fit.simulated):
        n = np.arange(offset, offset + len(measured))
        top.plot(n, measured, color="0.6", lw=2.5, label="measured" if i == 0 else None)
        top.plot(n, simulated, color="C0", lw=1, label="simulated" if i == 0 else None)
        bottom.plot(n, (measured - simulated) * 1e6, color="C3", lw=0.8)
        offset += len(measured) + 20
    top.set_ylabel("position [m]")
    top.set_title(f"{fit.axis}: segments of motion, measured vs simulated")
    top.legend(loc="best")
    bottom.set_ylabel("residual [um]")
    bottom.set_xlabel("sample (segments one after the other)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def write_report(ident: Identification, nominal: CraneParams, folder: str | Path,
                 plots: bool = True) -> list[Path]:
    """Write ``report.txt``, ``report.json`` and ``fit_travel.png`` / ``fit_hoist.png``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / "report.txt", folder / "report.json"]
    written[0].write_text("\n".join(report_lines(ident, nominal)) + "\n")
    written[1].write_text(json.dumps(report_dict(ident), indent=2) + "\n")
    if plots:
        for fit in ident.axes():
            written.append(plot_fit(fit, folder / f"fit_{fit.axis}.png"))
    return written
