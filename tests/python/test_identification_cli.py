"""`crane-servo excite` and `identify`: the experiment as files, the harness playing its
open-loop scenarios, the walk-through excite -> identify -> check, and the refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from crane_servo.cli import main
from crane_servo.experiments.scenario_run import run_files
from crane_servo.files import ExcitationMove, load_crane, load_scenario
from crane_servo.identification.estimate import identify, read_logs
from crane_servo.identification.report import errors_against

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PAPER = str(EXAMPLES / "crane_paper.toml")

PLANT = """\
format = "crane_servo.scenario/1"
[initial]
x_m = 0.05
l_m = 0.25
[controller]
correction = "paper"
[[moves]]
x_m = 0.50
l_m = 0.05
hoist_zone = "accelerating"
[[moves]]
x_m = 0.05
l_m = 0.25
hoist_zone = "decelerating"
[plant.hoist]
K_factor = 2.0
[plant.travel]
alpha1_factor = 2.0
alpha2_factor = 2.0
"""


def test_excite_writes_the_experiment_and_its_open_loop_scenarios(tmp_path, capsys):
    out = tmp_path / "excite"
    assert main(["excite", "--crane", PAPER, "--out", str(out)]) == 0
    assert "hoist_added_load" in capsys.readouterr().out
    crane = load_crane(PAPER)
    main_scenario = load_scenario(out / "scenario.toml", crane)
    moves = main_scenario.moves
    assert [m.name for m in moves] == ["hoist", "travel"]
    assert all(isinstance(m, ExcitationMove) and m.hoist_bias == "none" for m in moves)
    for m in moves:
        assert np.max(np.abs(m.u)) <= crane.params.u_max
    added = load_scenario(out / "scenario_added_load.toml", crane)
    assert added.plant.mass == pytest.approx(crane.params.mass + 0.4)
    # The experiment file reads back to the experiment excite designed (to replay it).
    from crane_servo.identification.excitation import design_excitation, load_excitation
    assert load_excitation(out / "excitation.toml", crane.params).sessions == \
        design_excitation(crane.params).sessions
    assert not list(out.glob("log_*.csv"))  # only with --simulate


def test_the_harness_plays_the_open_loop_scenarios_and_identify_reads_its_traces(tmp_path):
    # `crane-servo run` of both scenarios on the nominal crane, then identification from
    # its traces (every move of a trace is a log of its own): the open-loop path of a
    # machine that is its crane file. Achieved: 0.15 % at most; the bounds 2 / 10 %.
    assert main(["excite", "--crane", PAPER, "--out", str(tmp_path / "ex")]) == 0
    crane = load_crane(PAPER)
    logs = []
    for name, mass in (("scenario", 0.8), ("scenario_added_load", 1.2)):
        result = run_files(crane, load_scenario(tmp_path / "ex" / f"{name}.toml", crane),
                           backend="python")
        assert result.stopped == {}
        path = tmp_path / f"{name}.csv"
        result.runs["excitation"].trace.to_csv(path)
        logs += read_logs(str(path), crane.params, mass)
    assert sorted(lg.axis for lg in logs) == ["hoist", "hoist", "travel"]
    for key, err in errors_against(identify(logs, crane.params), crane.params).items():
        assert abs(err) <= (0.10 if "alpha" in key else 0.02), key


def test_excite_simulate_identify_check(tmp_path, capsys):
    plant = tmp_path / "plant.toml"
    plant.write_text(PLANT)
    ex = tmp_path / "ex"
    # Noisy encoders in the experiment; the check runs the paper's setting (quantization only).
    assert main(["excite", "--crane", PAPER, "--out", str(ex), "--simulate",
                 "--plant", str(plant), "--noise", "0.3"]) == 0
    logs = sorted(str(p) for p in ex.glob("log_*.csv"))
    assert [Path(p).stem for p in logs] == ["log_hoist", "log_hoist_added_load", "log_travel"]
    out = tmp_path / "crane_identified.toml"
    capsys.readouterr()
    assert main(["identify", *logs, "--crane", PAPER, "--out", str(out), "--report",
                 str(tmp_path / "report"), "--check", str(plant), "--backend", "python"]) == 0
    printed = capsys.readouterr().out
    identified = load_crane(out).params
    assert identified.hoist.K == pytest.approx(2 * 14e-4, rel=0.02)
    assert identified.travel.alpha1 == pytest.approx(2 * 23e-4, rel=0.10)
    assert "identified design, run swing_control: PASSED" in printed
    assert "nominal design, run swing_control: FAILED" in printed
    for name in ("report.txt", "report.json", "fit_travel.png", "fit_hoist.png"):
        assert (tmp_path / "report" / name).is_file()


@pytest.mark.parametrize("extra, message", [
    (["--load", "nonsense"], "--load wants LOG=KG"),
    (["--load", "other.csv=1.0"], "which is not a log given"),
])
def test_identify_refuses_bad_options_and_writes_nothing(tmp_path, capsys, extra, message):
    log = tmp_path / "log.csv"
    log.write_text("t,y_x\n0,0\n")
    out = tmp_path / "crane.toml"
    assert main(["identify", str(log), "--crane", PAPER, "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_identify_names_a_missing_column(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_text("t,y_x,y_l,y_theta,u_x\n" + "".join(f"{k / 100},0,0.25,0,0\n"
                                                      for k in range(60)))
    out = tmp_path / "crane.toml"
    assert main(["identify", str(log), "--crane", PAPER, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no column(s) u_l" in err and str(log) in err
    assert not out.exists()
