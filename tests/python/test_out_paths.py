"""An output that names a device, a FIFO or a socket is refused before anything runs (issue 24,
item 4): every command's ``--out`` (and ``identify --report``, ``compare --plot``) goes through
one check (files/writers.py ``check_output``, called by cli.main), so no device node is ever
replaced or written into; ``compare --plot NAME`` writes exactly NAME and says so."""

from __future__ import annotations

import os
import socket
import stat
from pathlib import Path

import pytest

from crane_servo.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = str(ROOT / "examples" / "crane_paper.toml")
SCENARIO = str(ROOT / "examples" / "scenario_paper.toml")
SPEC = str(ROOT / "sweeps" / "default.toml")


def _char_device(tmp_path: Path) -> Path:
    """A character device: a copy of /dev/null's node in tmp_path (so that the unfixed code
    replaces a node of the test's own), or /dev/null itself where mknod is not permitted."""
    node = tmp_path / "null"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        return Path("/dev/null")
    return node


def _specials(tmp_path: Path) -> dict[str, Path]:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    sock = tmp_path / "sock"
    server = socket.socket(socket.AF_UNIX)
    server.bind(str(sock))
    server.close()  # the node stays
    return {"character device": _char_device(tmp_path), "FIFO": fifo, "socket": sock}


def _nodes(tmp_path: Path) -> dict[str, int]:
    return {p.name: p.lstat().st_mode for p in tmp_path.iterdir()}


#: Every command that writes an output, with what it needs besides --out.
COMMANDS = {
    "design": ["design", "--crane", PAPER],
    "paper": ["paper", "--no-plots"],
    "run": ["run", "--crane", PAPER, "--scenario", SCENARIO, "--no-plots"],
    "excite": ["excite", "--crane", PAPER],
    "identify": ["identify", "log.csv", "--crane", PAPER],
    "sweep": ["sweep", SPEC, "--workers", "0"],
    "rtdac": ["rtdac", "--backend", "sim"],
    "hil": ["hil", "--firmware", "python"],
    "compare-controllers": ["compare-controllers"],
}


@pytest.mark.parametrize("kind", ["character device", "FIFO", "socket"])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_out_that_is_a_device_fifo_or_socket_is_refused(tmp_path, capsys, command, kind):
    special = _specials(tmp_path)[kind]
    before = _nodes(tmp_path)
    assert main(COMMANDS[command] + ["--out", str(special)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"{special}: is a {kind}, not a folder or a new path" in err, err
    assert _nodes(tmp_path) == before  # the node is still a node, nothing beside it


@pytest.mark.parametrize("kind", ["character device", "FIFO"])
def test_identify_report_and_compare_plot_are_checked_too(tmp_path, capsys, kind):
    special = _specials(tmp_path)[kind]
    trace = tmp_path / "a.csv"
    trace.write_text("t,x\n0,0\n")
    before = _nodes(tmp_path)
    assert main(["compare", str(trace), str(trace), "--plot", str(special)]) == 2
    assert f"{special}: is a {kind}" in capsys.readouterr().err
    assert main(["identify", str(trace), "--out", str(tmp_path / "c.toml"), "--report",
                 str(special)]) == 2
    assert f"{special}: is a {kind}" in capsys.readouterr().err
    assert _nodes(tmp_path) == before  # no "null.png", no crane file


def test_compare_plot_writes_exactly_the_name_it_is_given(tmp_path, capsys):
    # Before: --plot NAME without a suffix wrote NAME.png and said "wrote NAME".
    trace = tmp_path / "a.csv"
    trace.write_text("t,x_m\n0,0\n0.01,0.5\n")
    plot = tmp_path / "overlay"
    assert main(["compare", str(trace), str(trace), "--plot", str(plot)]) == 0
    assert f"wrote {plot}\n" in capsys.readouterr().out
    assert plot.is_file() and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "overlay.png").exists()


def test_identify_out_that_is_a_folder_is_refused_before_the_fit(tmp_path, capsys):
    (tmp_path / "taken").mkdir()
    log = tmp_path / "log.csv"
    log.write_text("t,y_x\n0,0\n")
    assert main(["identify", str(log), "--out", str(tmp_path / "taken")]) == 2
    assert f"{tmp_path / 'taken'}: is a folder; give a file name" in capsys.readouterr().err


def test_identify_does_not_replace_a_device_node(tmp_path, capsys):
    # Before: the fit ran and the crane file replaced the node (exit 0).
    ex = tmp_path / "ex"
    assert main(["excite", "--crane", PAPER, "--out", str(ex), "--simulate"]) == 0
    node = _char_device(tmp_path)
    mode = node.lstat().st_mode
    assert main(["identify", *map(str, sorted(ex.glob("log_*.csv"))), "--out", str(node)]) == 2
    assert f"{node}: is a character device" in capsys.readouterr().err
    assert node.lstat().st_mode == mode and stat.S_ISCHR(mode)
