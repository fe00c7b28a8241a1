"""Figures of a sweep: metric histograms, pass/fail over the two most influential parameters,
the sensitivity ranking (matplotlib, Agg, PNG)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..acceptance import PAPER_CRITERIA
from .runner import METRICS

__all__ = ["write_figures"]

_LIMITS = {m: c.limit for c in PAPER_CRITERIA for m in c.metrics}


def write_figures(cols: Any, summary: dict[str, Any], folder: Path) -> list[Path]:
    """Write ``histograms.png``, ``pass_fail.png`` and ``sensitivity.png`` into ``folder``;
    ``cols[name]`` gives a column (numpy; a :class:`~.summary.ResultColumns`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    fig, axes = plt.subplots(2, 5, figsize=(16, 6))
    for ax, m in zip(axes.flat, METRICS):
        v = np.array(cols[m], dtype=float)
        v = v[np.isfinite(v)]
        # the bulk, not the few diverged runs: up to the 99.5 % quantile (or past the limit)
        top = max(float(np.quantile(v, 0.995)) if v.size else 1.0, 1.2 * _LIMITS.get(m, 0.0))
        beyond = int(np.sum(v > top))
        ax.hist(v[v <= top], bins=40, range=(0.0, top), color="tab:blue")
        if m in _LIMITS:
            ax.axvline(_LIMITS[m], color="tab:red", lw=1, label="limit")
        ax.set_title(m + (f" ({beyond} beyond)" if beyond else ""), fontsize=8)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{summary['scenarios']} scenarios: worst value over the trips")
    fig.tight_layout()
    out.append(folder / "histograms.png")
    fig.savefig(out[-1], dpi=90)
    plt.close(fig)

    ranked = [s["parameter"] + (" (distance)" if s["form"] == "distance" else "")
              for s in summary["sensitivity"]]
    # the scatter needs two continuous parameters: discrete ones (swing on/off) are skipped
    names = [s["parameter"] for s in summary["sensitivity"]
             if np.unique(cols[s["parameter"]]).size > 8]
    fig, ax = plt.subplots(figsize=(6, 5))
    ok = np.array(cols["pass_all"], dtype=bool)
    if len(names) >= 2:
        px, py = names[0], names[1]
        x = np.array(cols[px], dtype=float)
        y = np.array(cols[py], dtype=float)
        ax.scatter(x[~ok], y[~ok], s=4, c="tab:red", alpha=0.4, label=f"fail ({(~ok).sum()})")
        ax.scatter(x[ok], y[ok], s=6, c="tab:green", label=f"pass ({ok.sum()})")
        ax.set_xlabel(px)
        ax.set_ylabel(py)
        ax.legend(fontsize=8)
    ax.set_title("pass / fail over the two most influential parameters", fontsize=9)
    fig.tight_layout()
    out.append(folder / "pass_fail.png")
    fig.savefig(out[-1], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 0.4 * len(ranked) + 1.5))
    rho = [s["spearman_rho"] for s in summary["sensitivity"]]
    ax.barh(ranked[::-1], rho[::-1], color=["tab:red" if r > 0 else "tab:blue"
                                            for r in rho[::-1]])
    ax.set_xlabel("Spearman rho with the score (worst / limit) of the value or the distance "
                  "from the middle", fontsize=8)
    ax.set_title("sensitivity ranking", fontsize=9)
    fig.tight_layout()
    out.append(folder / "sensitivity.png")
    fig.savefig(out[-1], dpi=90)
    plt.close(fig)
    return out
