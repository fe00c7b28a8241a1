"""``crane-servo compare-controllers`` on a reduced run, the registry, the extra metrics."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from crane_servo.cli import main
from crane_servo.experiments.registry import CONTROLLERS, backends, build_controller
from crane_servo.errors import ConfigError
from crane_servo.experiments.controller_metrics import swing_metrics
from crane_servo.experiments.trace import SIGNAL_COLUMNS, TRACE_COLUMNS, Trace

REDUCED = ("paper", "paper-no-swing", "zvd-rope", "lqr", "pid")


def test_reduced_comparison_writes_the_table_json_and_figure(tmp_path, capsys, gains):
    out = tmp_path / "cmp"
    code = main(["compare-controllers", "--out", str(out), "--trips", "1", "--backend",
                 "python", "--controllers", ",".join(REDUCED)])
    assert code == 0
    printed = capsys.readouterr().out
    table = (out / "comparison.md").read_text()
    assert table.strip() in printed
    assert [line.split("|")[1].strip() for line in table.splitlines()[2:]] == list(REDUCED)
    assert (out / "comparison.png").stat().st_size > 10_000
    data = json.loads((out / "comparison.json").read_text())["controllers"]
    assert [c["controller"] for c in data] == list(REDUCED)
    by_name = {c["controller"]: c for c in data}
    # the paper's row is the paper experiment's trip 1 (same plant, controller, metrics code)
    from crane_servo.experiments.paper import paper_scenarios, run_scenario
    from crane_servo.model.trips import paper_trips
    swing = dataclasses.replace(paper_scenarios()[0],
                                trips=tuple(paper_trips(gains.trajectories)[:1]))
    paper = run_scenario(gains, swing, backend="python")
    assert by_name["paper"]["trips"][0] == dataclasses.asdict(paper.trips[0])
    # the physics the table must show: swing damping beats none, the drive without swing
    # feedback leaves the most swing, every voltage within the limit
    resid = {n: c["residual_swing_deg"] for n, c in by_name.items()}
    assert resid["paper"] < resid["paper-no-swing"] < resid["pid"]
    assert resid["zvd-rope"] < resid["paper"]
    assert all(c["max_abs_voltage_v"] <= 24.0 for c in data)


def test_failed_comparison_leaves_no_output(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare-controllers", "--out", str(out), "--controllers", "paper,nope",
                 "--trips", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("crane-servo: error:") and "nope" in err and err.count("\n") == 1
    assert not out.exists()
    assert main(["compare-controllers", "--out", str(out), "--trips", "9"]) == 2
    assert not out.exists()


def test_registry_builds_every_controller_and_refuses_the_rest(gains):
    for name in CONTROLLERS:
        ctl = build_controller(name, gains, backend="python")
        ctl.reset(0.05, 0.25)
        ctl.start_move(0.5, 0.05)
        u, signals = ctl.step(0.05, 0.25, 0.0)
        assert set(signals) == set(SIGNAL_COLUMNS) and u.shape == (2,)
    with pytest.raises(ConfigError, match="unknown controller"):
        build_controller("bang-bang", gains)
    assert backends("lqr") == ("library", "python")
    with pytest.raises(ConfigError, match="double only"):
        build_controller("pid", gains, backend="library", scalar="float")
    with pytest.raises(ConfigError, match="unknown backend"):
        build_controller("zv", gains, backend="fpga")


def test_swing_settling_counts_from_t_f_to_the_last_sample_outside_one_count():
    count = 2 * math.pi / 4096
    n, n_final = 20, 10
    trace = Trace(n)
    theta = np.zeros(n)
    theta[:12] = 2 * count       # outside up to j = 11
    theta[15] = -1.5 * count     # once more at j = 15
    for j in range(n):
        row = dict.fromkeys(TRACE_COLUMNS, 0.0)
        row.update(j=j, theta=theta[j], u_x=2.0, u_l=24.0 if j == 3 else 1.0)
        trace.append(row)
    m = swing_metrics(1, trace, 0.01, n_final, count, 24.0)
    assert m.swing_settling_s == pytest.approx(0.06)  # from t_f (j = 10) to after j = 15
    assert m.energy_x_v2s == pytest.approx(20 * 4.0 * 0.01)
    assert m.saturated_fraction == pytest.approx(1 / 20)
    assert m.residual_last_second_deg == pytest.approx(math.degrees(2 * count))


def test_bench_counts_instructions_per_step_on_the_cortex_m4f(tmp_path, require_tool):
    from crane_servo.experiments.compare_controllers import bench_instructions, build_bench

    for tool in ("cmake", "arm-none-eabi-g++", "qemu-system-arm"):
        require_tool(tool)
    counts = bench_instructions(build_bench(tmp_path / "bench"))
    assert set(counts) == {"paper", "paper-no-swing", "zv", "zvd", "zv-rope", "zvd-rope", "lqr",
                           "pid"}
    # measured (float, -O2): paper 479, zv 615, zvd 666, zv-rope 1228, zvd-rope 1850,
    # lqr 1011 (LQR travel + the paper's step for the hoist), pid 85
    assert counts["paper"] <= 600  # the README's M4F float budget
    for name in ("zv", "zvd", "zv-rope", "zvd-rope", "lqr"):
        assert counts["paper"] < counts[name]  # the paper's core plus the baseline's part
    assert counts["zv-rope"] < 2 * 1228 and counts["zvd-rope"] < 2 * 1850
    assert counts["lqr"] < 2 * 1011
    assert counts["pid"] < counts["paper"] / 2  # two PI cascades, no observer


def test_sweep_pass_rate_judges_scenarios_as_the_sweep_does(gains):
    from crane_servo.experiments.compare_controllers import default_sweep, sweep_pass_rates
    from crane_servo.experiments.sweep.sampling import sample_table, scenario_for
    from crane_servo.experiments.sweep.spec import load_spec

    # scenario 1 of the default sweep: a 1.19 kg load (the design: 0.8 kg), swing control
    # off. The paper's law (no integral action) ends 0.24 mm short on the hoist (limit
    # 0.1 mm); the enhanced mode's disturbance estimate removes it.
    spec = load_spec(default_sweep())
    table = sample_table(spec)
    assert table["mass_kg"][1] > 1.1 and not table["swing_control"][1]
    assert scenario_for(spec, gains, 1, {k: v[1] for k, v in table.items()}).k_theta == 0.0
    rates = sweep_pass_rates(gains, ["paper", "enhanced"], 2, backend="python", n_trips=1)
    assert rates["paper"][1] == rates["enhanced"][1] == 2
    assert rates["enhanced"][0] > rates["paper"][0]
    with pytest.raises(ConfigError):
        sweep_pass_rates(gains, ["paper"], 0)
