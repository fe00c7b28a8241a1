"""Nothing half-written (issue 24, item 8): an output whose names are taken by something the new
output cannot replace is refused before anything of it moves in, and a replay file cut inside
its last block keeps every complete sample and says that the last one was partial."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from crane_servo.cli import main
from crane_servo.model.trips import Trip
from crane_servo.types.config import HoistZone
from crane_servo.target import replay_format


@pytest.mark.parametrize("taken", ["gains.json", "crane_servo_gains.h"])
def test_a_name_taken_by_a_folder_leaves_the_old_output_as_it_was(tmp_path, capsys, taken):
    # Before: the entries sorted before the taken name moved in, then IsADirectoryError.
    out = tmp_path / "out"
    (out / taken).mkdir(parents=True)
    (out / taken / "keep.txt").write_text("mine")
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    assert main(["design", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{out / taken}: is a folder" in err, err
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no stage left


def test_a_new_output_moves_in_whole(tmp_path, capsys):
    out = tmp_path / "out"
    (out).mkdir()
    (out / "notes.txt").write_text("kept")
    assert main(["design", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} >= {"notes.txt", "gains.json",
                                                 "crane_servo_gains.h"}


def _replay(tmp_path, n: int = 10):
    y = np.column_stack([np.linspace(0.05, 0.5, n), np.full(n, 0.25), np.zeros(n)])
    trips = [Trip(1, 0.5, 0.05, HoistZone.ACCELERATING)]
    return replay_format.write_replay(tmp_path / "in.bin", y, trips, 0.05, 0.25), y


@pytest.mark.parametrize("cut", [1, 5, 11])
def test_a_replay_cut_inside_its_last_sample_keeps_every_complete_one(tmp_path, cut):
    # Before: a ValueError from numpy (the header's count does not fit the bytes).
    path, y = _replay(tmp_path)
    path.write_bytes(path.read_bytes()[:-cut])
    with pytest.warns(replay_format.PartialBlockWarning,
                      match=rf"the last sample is partial \({12 - cut} of 12 bytes\): kept "
                            rf"the 9 complete samples of 10"):
        y_back, trips, x0, l0 = replay_format.read_replay(path)
    np.testing.assert_array_equal(y_back, y[:9].astype(np.float32))
    assert len(trips) == 1 and (x0, l0) == (np.float32(0.05), np.float32(0.25))


def test_a_whole_replay_reads_without_a_warning(tmp_path):
    path, y = _replay(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        y_back, *_ = replay_format.read_replay(path)
    assert len(y_back) == 10


def test_an_output_with_a_partial_last_record_says_so(tmp_path):
    # Before: the partial record was dropped silently.
    n = 3
    records = np.zeros(n, replay_format.RECORD_DTYPE)
    trailer = np.zeros(1, replay_format.TRAILER_DTYPE)
    trailer["magic"], trailer["n_samples"] = replay_format.MAGIC_TRAILER, n
    out = tmp_path / "out.bin"
    out.write_bytes(records.tobytes() + b"\0" * 5 + trailer.tobytes())
    with pytest.warns(replay_format.PartialBlockWarning, match="the last record is partial"):
        got, info = replay_format.read_output(out)
    assert len(got) == n and info["n_samples"] == n
