"""The generic reader of user files: every refusal reads FILE: FIELD: RULE."""

from __future__ import annotations

import json

import pytest

from crane_servo.errors import ConfigError
from crane_servo.files.document import Document, FileError, read_document


def _doc(data, name="f.toml"):
    return Document(data, name, "")


def test_toml_and_json_read_to_the_same_table(tmp_path):
    (tmp_path / "a.toml").write_text('x = 1.5\n[t]\nn = 3\n')
    (tmp_path / "a.json").write_text(json.dumps({"x": 1.5, "t": {"n": 3}}))
    assert read_document(tmp_path / "a.toml").data == read_document(tmp_path / "a.json").data


def test_a_file_that_does_not_parse_is_named_with_the_parser_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("x = = 1\n")
    with pytest.raises(FileError, match=r"bad\.toml: not valid TOML: .*line 1"):
        read_document(bad)
    with pytest.raises(FileError, match=r"missing\.json: cannot read"):
        read_document(tmp_path / "missing.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(FileError, match="the top level must be a table"):
        read_document(tmp_path / "list.json")
    assert issubclass(FileError, ConfigError)  # the CLI prints it as one line


def test_numbers_are_checked_against_their_bounds_with_the_dotted_field():
    t = _doc({"a": {"m": -1.0, "p": 0.0, "s": "x", "i": 2.5, "b": 1}}).table("a")
    with pytest.raises(FileError, match=r"^f\.toml: a\.m: must be >= 0, got -1$"):
        t.number("m", min=0.0)
    with pytest.raises(FileError, match=r"a\.p: must be > 0, got 0"):
        t.number("p", min=0.0, min_exclusive=True)
    with pytest.raises(FileError, match=r"a\.s: must be a number, got 'x'"):
        t.number("s")
    with pytest.raises(FileError, match=r"a\.i: must be an integer, got 2\.5"):
        t.integer("i")
    with pytest.raises(FileError, match=r"a\.b: must be true or false, got 1"):
        t.boolean("b")
    with pytest.raises(FileError, match=r"a\.q: is required"):
        t.number("q", required=True)
    assert t.number("absent", 4.0) == 4.0 and t.optional_number("absent") is None


def test_json_infinity_is_refused_as_not_finite(tmp_path):
    (tmp_path / "inf.json").write_text('{"x": Infinity}')
    with pytest.raises(FileError, match="x: must be (a )?finite"):  # files/limits.py
        read_document(tmp_path / "inf.json").number("x")


def test_an_unknown_key_names_the_nearest_known_one():
    d = _doc({"mass_kgg": 1.0, "name": "c"})
    d.string("name")
    d.known("mass_kg")  # an optional key that is absent still counts for the suggestion
    with pytest.raises(FileError, match=r"mass_kgg: unknown key \(did you mean 'mass_kg'\?\)"):
        d.done()


def test_choices_lists_and_arrays_of_tables():
    d = _doc({"mode": "papr", "poles": [0.5, True], "moves": [{"x": 1}, 2]})
    with pytest.raises(FileError, match=r"mode: must be one of 'paper', 'smooth', got 'papr' "
                                        r"\(did you mean 'paper'\?\)"):
        d.string("mode", choices=("paper", "smooth"))
    with pytest.raises(FileError, match="poles: must be a list of numbers"):
        d.numbers("poles")
    with pytest.raises(FileError, match="moves: must be an array of tables"):
        list(d.tables("moves"))
    rows = list(_doc({"moves": [{"x": 1}, {"x": 2}]}).tables("moves"))
    with pytest.raises(FileError, match=r"moves\[1\]\.x: must be >= 5"):
        rows[1].number("x", min=5)
    with pytest.raises(FileError, match="moves: needs at least one entry"):
        list(_doc({"moves": []}).tables("moves", required=True))
