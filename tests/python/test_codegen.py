"""The generated gains header: it holds the gains of Table I, compiles as C and C++, and
configures the same controller as the run-time configuration. A missing compiler fails."""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess

import numpy as np
import pytest

from crane_servo.controller.binding import LibraryController, header_path, library_path
from crane_servo.types.config import ControllerConfig
from crane_servo.design.codegen import render_header, write_header

PROGRAM = r"""
#include <cstdio>
#include <cstdlib>
#include "crane_servo/crane_servo.h"
#include "crane_servo_gains.h"

// Reads n x 3 doubles from stdin, runs the controller configured by the generated header in
// double and float, writes n x 4 doubles (u_x, u_l in double, then float) to stdout.
static_assert(crane_servo_gains_d.n_final == 900u, "constexpr data");
alignas(64) static unsigned char storage_d[4096];
alignas(64) static unsigned char storage_f[4096];

int main() {
    cs_controller_d* d = nullptr;
    cs_controller_f* f = nullptr;
    if (cs_init_d(storage_d, sizeof storage_d, &crane_servo_gains_d, &d) != CS_OK ||
        cs_init_f(storage_f, sizeof storage_f, &crane_servo_gains_f, &f) != CS_OK) {
        std::fprintf(stderr, "init: %s\n", cs_last_error());
        return 1;
    }
    cs_reset_d(d, 0.05, 0.25);
    cs_reset_f(f, 0.05f, 0.25f);
    cs_start_move_d(d, 0.50, 0.05, CS_HOIST_ACCELERATING);
    cs_start_move_f(f, 0.50f, 0.05f, CS_HOIST_ACCELERATING);
    double y[3];
    while (std::fread(y, sizeof y, 1, stdin) == 1) {
        double ud[2];
        float uf[2];
        cs_step_d(d, y[0], y[1], y[2], ud);
        cs_step_f(f, (float)y[0], (float)y[1], (float)y[2], uf);
        double out[4] = {ud[0], ud[1], uf[0], uf[1]};
        std::fwrite(out, sizeof out, 1, stdout);
    }
    return 0;
}
"""


TS = 0.01
#: Table I (docs/paper_readings.md) and the paper's poles: what a, b, bd and K must come from.
TABLE_I = {"travel": (75e-4, 96.3e-3, 14e-4, (0.62, 0.88)),
           "hoist": (66e-4, 24.55e-2, 14e-4, (0.73, 0.74))}
AXES = ("travel", "hoist")


def parse_initializer(text: str, name: str) -> dict[str, dict[str, float] | float]:
    """Read ``name = { ... };`` of the header back into numbers, by the field comments: the
    nested ``{ ... }, /* travel */`` blocks become dicts."""
    body = re.search(rf"{name} = \{{\n(.*?)\n\}};", text, re.S)
    assert body is not None, name
    leaf = re.compile(r"^\s*([-+0-9.eE]+)[uf]?, /\* (\w+) \*/$", re.M)
    out: dict[str, dict[str, float] | float] = {}
    top = body.group(1)
    for block in re.finditer(r"^\s*\{\n(.*?)\n\s*\}, /\* (\w+) \*/$", top, re.S | re.M):
        out[block.group(2)] = {n: float(v) for v, n in leaf.findall(block.group(1))}
        top = top.replace(block.group(0), "")
    out.update({n: float(v) for v, n in leaf.findall(top)})
    return out


def config_numbers(config: ControllerConfig) -> dict[str, dict[str, float] | float]:
    """The configuration as the header must hold it: every field, as a number."""
    return {k: ({f: float(x) for f, x in v.items()} if isinstance(v, dict) else float(v))
            for k, v in dataclasses.asdict(config).items()}


def closed_form(axis: str) -> dict[str, float]:
    """a, b, bd (ZOH closed form) and K (trace/determinant pole placement) from Table I."""
    j, b_visc, k_motor, (p1, p2) = TABLE_I[axis]
    a = math.exp(-b_visc * TS / j)
    b = k_motor * (1 - a) / b_visc
    k_vel = (1 + a - (p1 + p2)) / b
    return {"a": a, "b": b, "bd": (1 - a) / b_visc, "k_vel": k_vel,
            "k_pos": (p1 * p2 - a + b * k_vel) / (TS * b)}


def test_header_holds_the_designed_numbers(gains):
    """The double initializer holds the gains computed here from Table I (to the few roundings
    that separate scipy from the closed forms: measured 9e-15 relative on k_vel), and every
    field of the configuration exactly (repr() round-trips a double)."""
    text = render_header(gains)
    assert "inline constexpr" in text and "static const" in text
    d = parse_initializer(text, "crane_servo_gains_d")
    assert d == config_numbers(gains.config)         # every field, none missing or extra
    for axis in AXES:
        for key, value in closed_form(axis).items():
            assert d[axis][key] == pytest.approx(value, rel=3e-14), (axis, key)
    assert (d["ts"], d["n_final"], d["n_correction"], d["k_theta"]) == (TS, 900, 500, 0.2)


def test_float_initializer_is_the_run_time_rounding_of_the_double_one(gains):
    """Each float literal is exactly float32(double value): what cs_init_f would get from a
    run-time conversion, so the firmware and the float library are bit-identical."""
    text = render_header(gains)
    d = parse_initializer(text, "crane_servo_gains_d")
    f = parse_initializer(text, "crane_servo_gains_f")
    assert f.keys() == d.keys()
    for key, value in d.items():
        if isinstance(value, dict):
            assert f[key].keys() == value.keys()
            for field, x in value.items():
                assert f[key][field] == float(np.float32(x)), (key, field)
        else:
            assert f[key] == float(np.float32(value)), key


def test_generated_header_runs_like_the_runtime_configuration(gains, stream, tmp_path,
                                                            require_tool):
    """Bit-identical (bound 0): the same library configured from the header's constants and
    from gains.config at run time gives the same doubles and floats over the first trip."""
    gxx = require_tool("g++")
    write_header(gains, tmp_path)
    (tmp_path / "prog.cpp").write_text(PROGRAM)
    lib = library_path()
    include = header_path().parents[1]
    subprocess.run([gxx, "-std=c++17", "-Wall", "-Wextra", "-Werror", f"-I{include}",
                    f"-I{tmp_path}", str(tmp_path / "prog.cpp"), "-o", str(tmp_path / "prog"),
                    f"-L{lib.parent}", f"-l:{lib.name}", f"-Wl,-rpath,{lib.parent}"],
                   check=True)
    y = stream.y[:1400]
    run = subprocess.run([str(tmp_path / "prog")], input=y.astype("<f8").tobytes(),
                         capture_output=True, check=True)
    out = np.frombuffer(run.stdout, dtype="<f8").reshape(-1, 4)

    trip = stream.trips[0]
    for scalar, cols in (("double", slice(0, 2)), ("float", slice(2, 4))):
        ctl = LibraryController(gains.config, scalar)
        ctl.reset(0.05, 0.25)
        ctl.start_move(trip.x_target, trip.l_target, trip.zone)
        np.testing.assert_array_equal(out[:, cols], ctl.step_many(y), err_msg=scalar)


def test_generated_header_is_valid_c_and_holds_the_gains(gains, tmp_path, require_tool):
    """A C99 program reads the gains from the header's `static const` struct; they are those
    of Table I's closed forms (3e-14 relative, as above)."""
    gcc = require_tool("gcc")
    write_header(gains, tmp_path)
    (tmp_path / "use.c").write_text(
        '#include <stdio.h>\n#include "crane_servo_gains.h"\n'
        "int main(void) {\n"
        '    printf("%.17g %.17g %.17g %.17g\\n", crane_servo_gains_d.travel.k_pos,\n'
        "           crane_servo_gains_d.travel.k_vel, crane_servo_gains_d.hoist.k_pos,\n"
        "           crane_servo_gains_d.hoist.a);\n"
        "    return crane_servo_gains_d.n_final == 900u ? 0 : 1;\n}\n")
    subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror",
                    f"-I{header_path().parents[1]}", f"-I{tmp_path}", str(tmp_path / "use.c"),
                    "-o", str(tmp_path / "use")], check=True)
    out = subprocess.run([str(tmp_path / "use")], capture_output=True, text=True, check=True)
    got = [float(v) for v in out.stdout.split()]
    travel, hoist = closed_form("travel"), closed_form("hoist")
    expected = [travel["k_pos"], travel["k_vel"], hoist["k_pos"], hoist["a"]]
    np.testing.assert_allclose(got, expected, rtol=3e-14)


def test_committed_firmware_gains_are_a_design_of_today_within_its_rounding(gains):
    """firmware_sim/config holds the paper's firmware configuration as designed on one machine.

    A design on another machine must not have to equal it bit for bit, only within what the
    design's arithmetic can round: the observer gains come from the DARE refined in long
    double (relative condition of L in its inputs at most 3, measured by central differences
    in test_design.py), the rest from closed forms and scipy's expm (a few u). Both rounded to
    a double: 64 u (1.4e-14) covers that on a platform whose long double is a double; the
    float block can differ by one float ulp where a double lies on a rounding boundary.
    """
    from pathlib import Path

    from crane_servo.target.image_gains import image_config
    from crane_servo.target.pil import default_config

    committed = image_config(Path(__file__).resolve().parents[2] / "firmware_sim" / "config")
    fresh = default_config()
    u = np.finfo(float).eps / 2
    for name in ("travel", "hoist"):
        c, f = getattr(committed, name), getattr(fresh, name)
        for field in dataclasses.fields(c):
            a, b = getattr(c, field.name), getattr(f, field.name)
            assert abs(a - b) <= 64 * u * abs(b), f"{name}.{field.name}: {a!r} vs {b!r}"
    same = committed.replace(travel=fresh.travel, hoist=fresh.hoist)
    assert same == fresh  # every other field is a constant of the paper, exactly

