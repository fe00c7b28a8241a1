"""The comparison's figure: the swing of every controller over time, and its residual swing
per trip (matplotlib, ``Agg``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
    from .compare_controllers import ControllerRun

__all__ = ["plot_comparison"]


def plot_comparison(runs: Sequence["ControllerRun"], path: str | Path,
                    swing_count: float = 2 * np.pi / 4096) -> Path:
    """Write the figure to ``path`` and return it.

    Top: theta [deg] against time for every run. Bottom: the residual swing over t_p per
    trip and run (bars), with one encoder count of theta (``swing_count`` [rad]) as a line.
    """
    path = Path(path)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(11.0, 7.5))
    for run in runs:
        top.plot(run.trace["t"], np.degrees(run.trace["theta"]), linewidth=0.8,
                 label=run.name)
    top.set_xlabel("t [s]")
    top.set_ylabel("theta [deg]")
    top.set_title("Swing angle, every controller, same trips and crane")
    top.legend(ncol=5, fontsize="small")
    top.grid(True, alpha=0.3)
    n = len(runs)
    width = 0.8 / max(n, 1)
    for i, run in enumerate(runs):
        trips = [t.trip for t in run.trips]
        bottom.bar(np.array(trips) + (i - (n - 1) / 2) * width,
                   [t.residual_swing_deg for t in run.trips], width, label=run.name)
    bottom.axhline(np.degrees(swing_count), color="black", linestyle="--", linewidth=1.0,
                   label="one count")
    if runs:
        bottom.set_xticks([t.trip for t in runs[0].trips])
    bottom.set_xlabel("trip")
    bottom.set_ylabel("residual swing over t_p [deg]")
    bottom.legend(ncol=5, fontsize="small")
    bottom.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
