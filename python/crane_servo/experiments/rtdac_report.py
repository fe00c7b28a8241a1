"""What an RT-DAC run writes and prints: ``crane-servo paper``'s outputs plus the board's."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..design.gains import Gains
from .acceptance import check_run, passed
from .report import metrics_table, write_outputs
from ..files.writers import summary_text
from .rtdac_run import RtdacResult
from ..links.rtdac.profile import Profile

__all__ = ["write_rtdac_outputs", "rtdac_lines", "acceptance"]


def acceptance(result: RtdacResult) -> list[Any]:
    """The paper's acceptance checks on the run's complete trips (the swing rule only with
    swing control); empty when no trip completed."""
    if not result.run.trips:
        return []
    return check_run(result.run, (result.run.scenario.k_theta or 0) > 0)


def write_rtdac_outputs(result: RtdacResult, gains: Gains, profile: Profile,
                        out: str | Path) -> Path:
    """Write ``summary.json`` (the paper's keys and ``"rtdac"``), ``trace_<run>.csv`` (the
    paper's columns plus raw counts and timing), gains and parameters into ``out``."""
    name = result.run.scenario.name
    out = write_outputs({name: result.run}, gains, out, plots=False)
    summary = json.loads((out / "summary.json").read_text())
    checks = acceptance(result)
    summary["rtdac"] = {**result.summary(), "profile": profile.source,
                        "profile_name": profile.name,
                        "acceptance": {r.criterion.name: {"worst": r.worst, "ok": r.ok}
                                       for r in checks},
                        "acceptance_passed": bool(checks) and passed(checks)}
    (out / "summary.json").write_text(summary_text(summary))
    return out


def rtdac_lines(result: RtdacResult) -> list[str]:
    """What ``crane-servo rtdac`` prints after a run."""
    t = result.timing.as_dict()
    ex, jit = t["exchange"], t["period_jitter"]
    b = result.board
    lines = []
    if b is not None:
        lines.append(f"board: logic 0x{b.logic_version:04x}, application {b.application!r}, "
                     f"{b.config.pwm} PWM, {b.config.encoder} encoders, "
                     f"{b.config.encoder_index} encoders with index")
    lines.append(f"{len(result.run.trace)} samples, {t['pacing']}; exchange (read + write) "
                 f"p50 {ex['p50_us']} us, p99 {ex['p99_us']} us; link {result.link}")
    if result.timing.realtime:
        lines.append(f"period jitter p50 {jit['p50_us']} us, p99 {jit['p99_us']} us, max "
                     f"{jit['max_us']} us; late samples {t['late_samples']}; "
                     f"{t['scheduling']}")
    if result.run.trips:
        lines.append(metrics_table({result.run.scenario.name: result.run}))
        lines += [r.line() for r in acceptance(result)]
    if result.stopped:
        lines.append(f"stopped ({result.ended}): {result.stopped}")
    if result.stop_error:
        lines.append(f"THE STOP FRAME WAS NOT WRITTEN OR NOT READ BACK: {result.stop_error} "
                     f"-- switch the power interface off")
    elif result.last_command is not None:
        lines.append("motors stopped: last frame written (and read back) has every PWM "
                     f"width at {'0' if result.last_command.all_pwm_zero else 'its stop width'}")
    return lines
