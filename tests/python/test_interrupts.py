"""A command that is interrupted ends in one line and leaves nothing behind (issue 24, items 6
and 8): Ctrl-C is exit 130, SIGTERM exit 143, both without a traceback, and neither leaves the
new output nor its stage folder; after a SIGKILL (which no handler sees) the next run into the
same folder removes the killed run's stage (files/staging.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import crane_servo
from crane_servo.cli import main

PACKAGE_ROOT = Path(crane_servo.__file__).resolve().parents[1]


@pytest.mark.parametrize("command, argv", [
    ("paper", ["paper", "--no-plots"]),
    ("hil", ["hil", "--firmware", "python"]),
])
def test_ctrl_c_is_one_line_and_exit_130(tmp_path, capsys, monkeypatch, command, argv):
    # Before: the KeyboardInterrupt's traceback.
    import importlib
    module = importlib.import_module(f"crane_servo.commands.{command}")

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(module, "_run", interrupted)
    assert main(argv + ["--out", str(tmp_path / "out")]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "crane-servo: error: interrupted (Ctrl-C)", err


def _start_paper(out: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(PACKAGE_ROOT))
    return subprocess.Popen([sys.executable, "-m", "crane_servo", "paper", "--out", str(out),
                             "--no-plots", "--backend", "python"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _stages(folder: Path) -> list[Path]:
    return sorted(folder.glob(".crane-servo-*.tmp"))


def _wait_for_stage(proc: subprocess.Popen, folder: Path) -> None:
    deadline = time.monotonic() + 60.0
    while not _stages(folder):
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() < deadline, "the run made no stage folder within 60 s"
        time.sleep(0.02)


@pytest.mark.parametrize("sig, code, says", [
    (signal.SIGTERM, 143, "terminated by SIGTERM"),
    (signal.SIGINT, 130, "interrupted (Ctrl-C)"),
])
def test_a_signal_during_a_run_leaves_no_output_and_no_stage(tmp_path, sig, code, says):
    # Before (SIGTERM): the process died at once and left .crane-servo-*.tmp/ beside --out.
    out = tmp_path / "out"
    proc = _start_paper(out)
    _wait_for_stage(proc, tmp_path)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == \
        f"crane-servo: error: {says}", err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_the_next_run_removes_the_stage_of_a_killed_one(tmp_path, capsys):
    out = tmp_path / "out"
    proc = _start_paper(out)
    _wait_for_stage(proc, tmp_path)
    proc.kill()
    proc.communicate(timeout=60)
    stale = _stages(tmp_path)
    assert len(stale) == 1 and not out.exists()  # what SIGKILL leaves: the stage, no output
    other = tmp_path / "design"
    assert main(["design", "--out", str(other)]) == 0  # another output in the same folder
    assert _stages(tmp_path) == [] and other.is_dir()


def test_a_live_runs_stage_is_kept(tmp_path, capsys):
    live = tmp_path / f".crane-servo-{os.getpid()}-abc.tmp"  # this process: alive
    live.mkdir()
    foreign = tmp_path / ".crane-servo-x.tmp"                  # not a name the stages have
    foreign.mkdir()
    assert main(["design", "--out", str(tmp_path / "design")]) == 0
    assert live.is_dir() and foreign.is_dir()
