"""Figures of the paper's experiment (Section V, Figs. 5-8) from the runs' traces.

:func:`plot_experiment` writes, into one folder:

* ``fig5_tracking.png``: desired and real positions of both axes, and the applied voltages
  against their limit (run with swing control);
* ``fig6_estimates.png``: the observer's position and velocity estimates over the true ones;
* ``fig7_zoom.png``: one panel per trip, the trolley position around the end of the trip in
  millimetres from the trip's target (desired, real, estimated);
* ``fig8_swing.png``: the swing angle with and without swing control, and the tracking error
  of each run;
* ``metrics.png``: per-trip bars of the swing and of the final errors of every run.

The figures are drawn with matplotlib's ``Agg`` backend (no display needed). Runs that are
missing are skipped: with only ``"swing_control"``, Fig. 8 shows that run alone; with only
other scenarios, Figs. 5-7 use the first run given and say so in their titles.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..design.gains import Gains  # noqa: E402
from .paper import Run  # noqa: E402
from ..model.trips import paper_trips  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.typing import LegendLocType

__all__ = ["FIGURES", "TripSpan", "trip_spans", "plot_experiment", "plot_tracking",
           "plot_estimates", "plot_zoom", "plot_swing", "plot_metrics"]

#: File names written by :func:`plot_experiment`, in order.
FIGURES = ("fig5_tracking.png", "fig6_estimates.png", "fig7_zoom.png", "fig8_swing.png",
           "metrics.png")

#: Names of the paper's two runs.
WITH_SWING = "swing_control"
WITHOUT_SWING = "no_swing_control"

DPI = 120
FIGSIZE = (10.0, 7.0)

# One colour per axis, one line style per kind of signal, used by every figure.
TRAVEL_COLOR = "tab:blue"
HOIST_COLOR = "tab:orange"
DESIRED_STYLE: dict[str, Any] = {"color": "black", "linestyle": "--", "linewidth": 1.0}
ESTIMATE_STYLE: dict[str, Any] = {"linestyle": ":", "linewidth": 1.6}
TRUE_FAINT_STYLE: dict[str, Any] = {"linewidth": 4.0, "alpha": 0.25}
RUN_COLORS = {WITH_SWING: "tab:green", WITHOUT_SWING: "tab:red"}
_OTHER_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")


@dataclass(frozen=True)
class TripSpan:
    """Where one trip sits in a run's time line.

    Attributes
    ----------
    number : int
        Trip number.
    start, t_final, end : float
        Start of the trip, end of its motion (t_f) and end of its correction time (t_p) [s].
    x_target, l_target : float
        Where the trip goes [m].
    """

    number: int
    start: float
    t_final: float
    end: float
    x_target: float
    l_target: float


# --------------------------------------------------------------------------------------------
# shared helpers
# --------------------------------------------------------------------------------------------

def trip_spans(run: Run, gains: Gains) -> list[TripSpan]:
    """Return the time spans and targets of a run's trips.

    Parameters
    ----------
    run : Run
        The run (its trace and scenario).
    gains : Gains
        The design (sample time, t_f in samples, default trips).

    Returns
    -------
    list of TripSpan
        One per trip present in the trace. Targets come from the scenario's trips (the
        paper's by default); a trip not found there takes the reference model's last value.
    """
    ts = gains.config.ts
    trips = {t.number: t for t in (run.scenario.trips or paper_trips(gains.trajectories))}
    spans = []
    for number, rows in run.trace.trips():
        t = rows["t"]
        trip = trips.get(number)
        x_target = trip.x_target if trip is not None else float(rows["x_rm"][-1])
        l_target = trip.l_target if trip is not None else float(rows["l_rm"][-1])
        start = float(t[0] - rows["j"][0] * ts)
        spans.append(TripSpan(number, start, start + gains.config.n_final * ts,
                              float(t[-1] + ts), x_target, l_target))
    return spans


def mark_trips(ax: Axes, spans: Sequence[TripSpan]) -> None:
    """Draw light vertical lines at each trip's t_f (dotted) and end (solid), t_p shaded.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    spans : sequence of TripSpan
        The trips.
    """
    for span in spans:
        ax.axvline(span.t_final, color="0.6", linestyle=":", linewidth=0.9, zorder=0)
        ax.axvline(span.end, color="0.75", linestyle="-", linewidth=0.9, zorder=0)
        ax.axvspan(span.t_final, span.end, color="0.5", alpha=0.06, zorder=0, linewidth=0)


def label_trips(ax: Axes, spans: Sequence[TripSpan], headroom: float = 0.12) -> None:
    """Write "trip n" over each trip's motion inside the top of a panel (call after plotting).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel (usually the top one).
    spans : sequence of TripSpan
        The trips.
    headroom : float
        Fraction of the data range added above the data for the labels.
    """
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + headroom * (hi - lo))
    for span in spans:
        ax.text((span.start + span.t_final) / 2, 0.985, f"trip {span.number}",
                transform=ax.get_xaxis_transform(), ha="center", va="top", fontsize=8,
                color="0.35")
    if spans:
        ax.text((spans[0].t_final + spans[0].end) / 2, 0.985, "t$_p$",
                transform=ax.get_xaxis_transform(), ha="center", va="top", fontsize=8,
                color="0.5")


def style_axes(ax: Axes, ylabel: str, title: str | None = None, xlabel: str | None = None,
               legend: bool = True, legend_loc: str = "outside", ncol: int = 1) -> None:
    """Label an axes, add its grid and legend.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    ylabel : str
        Y label (with unit).
    title : str, optional
        Panel title.
    xlabel : str, optional
        X label; ``None`` leaves it empty (shared time axes label only the bottom panel).
    legend : bool
        Add a legend of the labelled artists.
    legend_loc : str
        Legend location; ``"outside"`` puts it right of the panel, clear of the data.
    ncol : int
        Legend columns.
    """
    ax.set_ylabel(ylabel)
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if title is not None:
        ax.set_title(title, fontsize=10, loc="left")
    ax.grid(True, color="0.9", linewidth=0.6)
    ax.set_axisbelow(True)
    if legend and ax.get_legend_handles_labels()[0]:
        if legend_loc == "outside":
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, ncol=ncol,
                      frameon=False, borderaxespad=0.0)
        else:
            # any matplotlib location string; the stubs type ``loc`` as a Literal
            ax.legend(loc=cast("LegendLocType", legend_loc), fontsize=8, ncol=ncol,
                      framealpha=0.85)


def time_panels(nrows: int, suptitle: str, spans: Sequence[TripSpan],
                height_ratios: Sequence[float] | None = None) -> tuple[Figure, list[Axes]]:
    """Create a figure of stacked panels sharing the time axis, trips marked on each.

    Parameters
    ----------
    nrows : int
        Number of panels.
    suptitle : str
        Figure title.
    spans : sequence of TripSpan
        Trips to mark (labelled on the top panel).
    height_ratios : sequence of float, optional
        Relative panel heights.

    Returns
    -------
    fig, axes
        The figure and its panels, top to bottom.
    """
    fig, axes = plt.subplots(nrows, 1, sharex=True, figsize=FIGSIZE, squeeze=False,
                             gridspec_kw={"height_ratios": height_ratios} if height_ratios
                             else None)
    panels = list(axes[:, 0])
    for ax in panels:
        mark_trips(ax, spans)
    if spans:
        panels[0].set_xlim(spans[0].start, spans[-1].end)
    panels[-1].set_xlabel("time t [s]")
    fig.suptitle(suptitle, fontsize=12)
    fig.text(0.01, 0.005, "dotted: end of motion t$_f$;  shaded: position correction t$_p$;"
             "  solid: end of trip", fontsize=7, color="0.4", ha="left", va="bottom")
    return fig, panels


def save(fig: Figure, path: Path,
         rect: tuple[float, float, float, float] = (0.0, 0.02, 1.0, 1.0)) -> Path:
    """Lay out (within ``rect``, figure fraction), write as PNG and close a figure."""
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=DPI, format="png")  # exactly ``path``: no ".png" appended
    plt.close(fig)
    return path


def run_label(name: str, run: Run, gains: Gains) -> str:
    """Return a legend label for a run, e.g. ``"with swing control (k_θ = 0.2)"``."""
    k_theta = run.scenario.controller_config(gains).k_theta
    text = {WITH_SWING: "with swing control", WITHOUT_SWING: "without swing control"}
    return f"{text.get(name, name)} (k$_\\theta$ = {k_theta:g})"


def run_colors(names: Iterable[str]) -> dict[str, str]:
    """Return a colour per run name (green with swing control, red without, others after)."""
    others = iter(_OTHER_COLORS * 4)
    return {name: RUN_COLORS.get(name) or next(others) for name in names}


def _primary(runs: Mapping[str, Run]) -> tuple[str, Run]:
    """Return the run Figs. 5-7 show: with swing control, else the first one."""
    if WITH_SWING in runs:
        return WITH_SWING, runs[WITH_SWING]
    name = next(iter(runs))
    return name, runs[name]


def _letter(i: int) -> str:
    """Return the panel letter of the i-th panel (0 -> "a")."""
    return "abcdefghijklmnopqrstuvwxyz"[i] if i < 26 else str(i + 1)


def _subject(name: str) -> str:
    """Return how titles name a run ("with swing control", ...)."""
    return {WITH_SWING: "with swing control",
            WITHOUT_SWING: "without swing control"}.get(name, f"of run '{name}'")


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------

def plot_tracking(name: str, run: Run, gains: Gains, path: Path) -> Path:
    """Fig. 5: desired and real positions, and the applied voltages with their limits.

    Parameters
    ----------
    name : str
        Run name (for the title).
    run : Run
        The run to show.
    gains : Gains
        The design (voltage limits, timing).
    path : pathlib.Path
        PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    tr, spans = run.trace, trip_spans(run, gains)
    t = tr["t"]
    fig, (ax_pos, ax_u) = time_panels(2, f"Fig. 5 - Tracking {_subject(name)}", spans)
    ax_pos.plot(t, tr["x"], color=TRAVEL_COLOR, linewidth=2.4, label="trolley x (real)")
    ax_pos.plot(t, tr["l"], color=HOIST_COLOR, linewidth=2.4, label="rope l (real)")
    ax_pos.plot(t, tr["x_rm"], label="desired x$_{rm}$, l$_{rm}$", **DESIRED_STYLE)
    ax_pos.plot(t, tr["l_rm"], **DESIRED_STYLE)
    style_axes(ax_pos, "position [m]", "(a) desired and real positions")
    label_trips(ax_pos, spans)

    ax_u.plot(t, tr["u_x"], color=TRAVEL_COLOR, linewidth=0.9, label="travel u$_x$")
    ax_u.plot(t, tr["u_l"], color=HOIST_COLOR, linewidth=0.9, label="hoist u$_l$")
    limits = sorted({gains.config.travel.u_max, gains.config.hoist.u_max})
    for u_max in limits:
        for sign in (1, -1):
            ax_u.axhline(sign * u_max, color="tab:red", linestyle="--", linewidth=1.0,
                         label=f"±{u_max:g} V limit" if sign == 1 else None)
    style_axes(ax_u, "voltage [V]", "(b) applied voltages")
    u_top = max(limits)
    ax_u.set_ylim(-1.15 * u_top, 1.15 * u_top)
    return save(fig, path)


def plot_estimates(name: str, run: Run, gains: Gains, path: Path) -> Path:
    """Fig. 6: the observer's position and velocity estimates, the true states faint behind.

    Parameters
    ----------
    name : str
        Run name (for the title).
    run : Run
        The run to show.
    gains : Gains
        The design (timing).
    path : pathlib.Path
        PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    tr, spans = run.trace, trip_spans(run, gains)
    t = tr["t"]
    fig, (ax_p, ax_v) = time_panels(2, f"Fig. 6 - Estimated states {_subject(name)}", spans)
    for ax, pairs, unit, title in (
            (ax_p, (("x", "xhat_x", "x", "$\\hat{x}$"), ("l", "xhat_l", "l", "$\\hat{l}$")),
             "position [m]", "(a) position estimates"),
            (ax_v, (("v_x", "xhat_vx", "v$_x$", "$\\hat{v}_x$"),
                    ("v_l", "xhat_vl", "v$_l$", "$\\hat{v}_l$")),
             "velocity [m/s]", "(b) velocity estimates")):
        for (true, est, true_sym, est_sym), color in zip(pairs, (TRAVEL_COLOR, HOIST_COLOR),
                                                         strict=True):
            ax.plot(t, tr[true], color=color, label=f"true {true_sym}", **TRUE_FAINT_STYLE)
            ax.plot(t, tr[est], color=color, linewidth=1.0, label=f"estimate {est_sym}")
        style_axes(ax, unit, title)
    label_trips(ax_p, spans)
    return save(fig, path)


def _zoom_limits(values: Sequence[np.ndarray], window: np.ndarray) -> tuple[float, float]:
    """Y limits showing the settling detail: the data after t_f, at least 0.2 mm wide."""
    data = np.concatenate([v[window] for v in values])
    data = data[np.isfinite(data)]
    if data.size == 0:
        return -0.1, 0.1
    lo, hi = float(min(data.min(), 0.0)), float(max(data.max(), 0.0))
    pad = max(0.15 * (hi - lo), 0.05)
    lo, hi = lo - pad, hi + pad
    if hi - lo < 0.2:
        mid = (hi + lo) / 2
        lo, hi = mid - 0.1, mid + 0.1
    return lo, hi


def plot_zoom(name: str, run: Run, gains: Gains, path: Path, before: float = 0.5) -> Path:
    """Fig. 7: per trip, the trolley position near the target in millimetres.

    Parameters
    ----------
    name : str
        Run name (for the title).
    run : Run
        The run to show.
    gains : Gains
        The design (timing, targets).
    path : pathlib.Path
        PNG to write.
    before : float
        How long before t_f the zoom starts [s].

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    spans = {s.number: s for s in trip_spans(run, gains)}
    trips = list(run.trace.trips())
    ncols = 2 if len(trips) > 1 else 1
    nrows = max(1, math.ceil(len(trips) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=FIGSIZE, squeeze=False)
    for i, (ax, (number, rows)) in enumerate(zip(axes.ravel(), trips, strict=False)):
        span = spans[number]
        t = rows["t"]
        shown = t >= span.t_final - before
        after = t >= span.t_final
        curves = {key: (rows[key] - span.x_target) * 1e3 for key in ("x_rm", "x", "xhat_x")}
        ax.axhline(0.0, color="tab:red", linewidth=1.0, alpha=0.7,
                   label=f"target {span.x_target * 1e3:g} mm")
        ax.axvline(span.t_final, color="0.6", linestyle=":", linewidth=0.9, zorder=0)
        ax.axvspan(span.t_final, span.end, color="0.5", alpha=0.06, zorder=0, linewidth=0)
        ax.text(span.t_final, 1.0, " t$_f$", transform=ax.get_xaxis_transform(),
                ha="left", va="top", fontsize=8, color="0.35")
        ax.plot(t[shown], curves["x_rm"][shown], label="desired x$_{rm}$", **DESIRED_STYLE)
        ax.plot(t[shown], curves["x"][shown], color=TRAVEL_COLOR, linewidth=1.3,
                label="real x")
        ax.plot(t[shown], curves["xhat_x"][shown], color="tab:purple", label="estimate $\\hat{x}$",
                **ESTIMATE_STYLE)
        ax.set_xlim(span.t_final - before, span.end)
        ax.text(0.98, 0.96, f"at the end: x - target = {curves['x'][-1]:+.3f} mm",
                transform=ax.transAxes, ha="right", va="top", fontsize=8,
                bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": "0.8"})
        ax.set_ylim(*_zoom_limits(list(curves.values()), after))
        style_axes(ax, "x - target [mm]", f"({_letter(i)}) trip {number} to x = "
                   f"{span.x_target:g} m: end of motion and t$_p$", xlabel="time t [s]",
                   legend=(i == 0), legend_loc="lower right", ncol=2)
    for ax in axes.ravel()[len(trips):]:
        ax.set_visible(False)
    fig.suptitle(f"Fig. 7 - Zoom on the end of each trip {_subject(name)} "
                 f"(off-scale before t$_f$: still approaching)", fontsize=12)
    return save(fig, path)


def plot_swing(runs: Mapping[str, Run], gains: Gains, path: Path) -> Path:
    """Fig. 8: swing angle of every run, and the tracking error of each paper run.

    Parameters
    ----------
    runs : mapping of str to Run
        The runs (``"swing_control"``, ``"no_swing_control"``, or any).
    gains : Gains
        The design (timing).
    path : pathlib.Path
        PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    error_runs = [n for n in (WITH_SWING, WITHOUT_SWING) if n in runs] or [next(iter(runs))]
    _, first = _primary(runs)
    spans = trip_spans(first, gains)
    fig, panels = time_panels(1 + len(error_runs), "Fig. 8 - Load swing and tracking error",
                              spans)
    colors = run_colors(runs)
    ax_s = panels[0]
    for name, run in runs.items():
        ax_s.plot(run.trace["t"], np.degrees(run.trace["theta"]), color=colors[name],
                  linewidth=1.0, label=run_label(name, run, gains),
                  zorder=3 if name == WITH_SWING else 2)  # the controlled run in front
    style_axes(ax_s, "swing θ [deg]", "(a) load swing")
    label_trips(ax_s, spans)

    limit = 0.0
    for i, (ax, name) in enumerate(zip(panels[1:], error_runs, strict=True), start=1):
        tr = runs[name].trace
        e_x, e_l = (tr["x_rm"] - tr["x"]) * 1e3, (tr["l_rm"] - tr["l"]) * 1e3
        ax.plot(tr["t"], e_x, color=TRAVEL_COLOR, linewidth=1.0, label="travel x$_{rm}$ - x")
        ax.plot(tr["t"], e_l, color=HOIST_COLOR, linewidth=1.0, label="hoist l$_{rm}$ - l")
        ax.axhline(0.0, color="0.4", linewidth=0.6)
        limit = max(limit, float(np.nanmax(np.abs(np.concatenate([e_x, e_l]))))
                    if len(tr) else 0.0)
        style_axes(ax, "error [mm]", f"({_letter(i)}) tracking error {_subject(name)}")
    for ax in panels[1:]:  # same scale, so the runs compare at a glance
        ax.set_ylim(-1.15 * limit - 1e-3, 1.15 * limit + 1e-3)
    return save(fig, path)


_METRIC_PANELS = (
    ("max_swing_deg", "max |θ| in motion [deg]", "max swing during t$_f$"),
    ("residual_swing_deg", "max |θ| in t$_p$ [deg]", "residual swing during t$_p$"),
    ("final_error_x_mm", "|x - target| [mm]", "final trolley error"),
    ("final_error_l_mm", "|l - target| [mm]", "final rope-length error"),
)


def plot_metrics(runs: Mapping[str, Run], gains: Gains, path: Path) -> Path:
    """Per-trip bars of the swing and final errors of every run.

    Parameters
    ----------
    runs : mapping of str to Run
        The runs.
    gains : Gains
        The design (for the run labels).
    path : pathlib.Path
        PNG to write.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    fig, axes = plt.subplots(2, 2, figsize=FIGSIZE, squeeze=False)
    colors = run_colors(runs)
    width = 0.8 / max(1, len(runs))
    for ax, (key, ylabel, title) in zip(axes.ravel(), _METRIC_PANELS, strict=True):
        for i, (name, run) in enumerate(runs.items()):
            trips = [m.trip for m in run.trips]
            values = [getattr(m, key) for m in run.trips]
            pos = np.arange(len(trips)) + (i - (len(runs) - 1) / 2) * width
            bars = ax.bar(pos, values, width, color=colors[name],
                          label=run_label(name, run, gains))
            ax.bar_label(bars, fmt="%.3g", fontsize=7, padding=1)
        ax.set_xticks(np.arange(len(trips)), [f"trip {n}" for n in trips])
        ax.margins(y=0.15)
        style_axes(ax, ylabel, title, legend=False)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(runs), fontsize=9)
    fig.suptitle("Per-trip metrics", fontsize=12)
    return save(fig, path, rect=(0.0, 0.05, 1.0, 1.0))


def plot_experiment(runs: Mapping[str, Run], gains: Gains, out: str | Path) -> list[Path]:
    """Write the experiment's figures (Figs. 5-8 of the paper and a metrics chart) as PNGs.

    Parameters
    ----------
    runs : mapping of str to Run
        The runs, normally ``paper_experiment``'s ``"swing_control"`` and
        ``"no_swing_control"``. Figs. 5-7 show ``"swing_control"`` (else the first run);
        Fig. 8 and the metrics show whatever runs there are.
    gains : Gains
        The design the runs used (sample time, t_f, voltage limits, trips).
    out : str or pathlib.Path
        Folder to write into (created if needed).

    Returns
    -------
    list of pathlib.Path
        The PNGs written, in the order of :data:`FIGURES`; empty when there is no run or
        every run's trace is empty.
    """
    out = Path(out)
    runs = {name: run for name, run in runs.items() if len(run.trace) > 0}
    if not runs:
        return []
    out.mkdir(parents=True, exist_ok=True)
    name, primary = _primary(runs)
    paths = [
        plot_tracking(name, primary, gains, out / FIGURES[0]),
        plot_estimates(name, primary, gains, out / FIGURES[1]),
        plot_zoom(name, primary, gains, out / FIGURES[2]),
        plot_swing(runs, gains, out / FIGURES[3]),
    ]
    if any(run.trips for run in runs.values()):
        paths.append(plot_metrics(runs, gains, out / FIGURES[4]))
    return paths
