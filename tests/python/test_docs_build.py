"""The documentation site builds with -W (a warning fails): every page, the Python API from
the docstrings, the C ABI and C++ classes from the headers (Doxygen + breathe), the demo's
figures. This is `make docs` into a temporary folder (35-40 s on 2 cores); it skips
nothing (the slow parts are the autodoc import of the package and the demo, ~5 s).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

import crane_servo_docs  # noqa: E402  (docs/_ext: the site's build-time steps)
import doxygen_filter  # noqa: E402


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory, require_tool, require_module) -> Path:
    """Build the site from a copy of docs/ (generated pages stay out of the tree)."""
    require_tool("doxygen")
    for module in ("sphinx", "furo", "myst_parser", "numpydoc", "breathe"):
        require_module(module)
    tmp = tmp_path_factory.mktemp("docs")
    src = tmp / "src"
    shutil.copytree(DOCS, src, ignore=shutil.ignore_patterns("_generated", "__pycache__"))
    out = tmp / "html"
    env = dict(os.environ, CRANE_SERVO_ROOT=str(ROOT), CRANE_SERVO_DOCS_WORK=str(tmp / "work"),
               MPLBACKEND="Agg")
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                           "html", "-d", str(tmp / "doctrees"), str(src), str(out)],
                          env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"sphinx-build -W failed:\n{done.stderr[-6000:]}"
    return out


def test_site_builds_without_warning_and_has_its_pages(site: Path) -> None:
    for page in ("index", "algorithm", "numbers", "changelog", "guides/getting_started",
                 "guides/paper_experiment", "guides/mcu", "guides/hil_serial",
                 "reference/c_abi", "reference/cpp", "reference/file_formats",
                 "serial_protocol", "_generated/api/index"):
        assert (site / f"{page}.html").is_file(), f"{page}.html is missing"
    index = (site / "index.html").read_text()
    for page in ("guides/getting_started", "algorithm", "reference/index", "numbers",
                 "changelog"):
        assert f'href="{page}.html"' in index, f"the index does not link {page}"


def test_reference_documents_the_c_abi_and_the_python_api(site: Path) -> None:
    import re

    c_abi = (site / "reference" / "c_abi.html").read_text()
    # every function of the C ABI, with its comment; a struct field with its unit
    header = (ROOT / "include" / "crane_servo" / "crane_servo.h").read_text()
    body = header.split("/* cffi:begin */")[1].split("/* cffi:end */")[0]
    functions = set(re.findall(r"\b(cs_\w+)\s*\(", body))
    assert len(functions) >= 30
    for name in functions:
        assert f'id="c.{name}"' in c_abi, f"{name} is not in the C ABI reference"
    assert "Validate" in c_abi
    for struct, field in re.findall(r"typedef struct (cs_\w+)\s*\{\s*\w+\s+(\w+)", body):
        assert f'id="c.{struct}.{field}"' in c_abi, f"{struct}.{field} is not in the reference"
    assert "sample time [s]" in c_abi     # a field's comment, with its unit
    cpp = (site / "reference" / "cpp.html").read_text()
    assert "ServoController" in cpp
    sim = (site / "_generated" / "api" / "crane_servo.sim.html").read_text()
    assert 'id="crane_servo.sim.plant.CranePlant"' in sim
    assert 'id="crane_servo.sim.plant.CranePlant.step"' in sim
    # the demo's real figures are in the getting-started page
    start = (site / "guides" / "getting_started.html").read_text()
    assert "fig5_tracking.png" in start and "fig8_swing.png" in start


def test_an_undocumented_public_name_is_reported() -> None:
    module = types.ModuleType("crane_servo.fake", "A module.")

    def documented() -> None:
        """Yes."""

    def bare() -> None:
        pass

    class Thing:
        """A class."""

        def method(self) -> None:
            pass

    for obj in (documented, bare, Thing):
        obj.__module__ = module.__name__
        setattr(module, obj.__name__, obj)
    setattr(module, "__all__", ["documented", "bare", "Thing"])
    sys.modules[module.__name__] = module
    try:
        missing = crane_servo_docs.undocumented(module)
    finally:
        del sys.modules[module.__name__]
    assert missing == ["crane_servo.fake.bare", "crane_servo.fake.Thing.method"]


def test_doxygen_filter_documents_members_and_keeps_lines() -> None:
    header = ("/* The file. */\n#ifndef X\nnamespace ns {\n// A class.\nclass A {\n"
              "public:\n    int f() {\n        // inside a body: not API\n        return 1;\n"
              "    }\n    int v;  // a member [m]\n};\n}\ntypedef struct cs_p_d {\n"
              "    double a;   /* gain [V/m] */\n} cs_p_d;\ntypedef struct cs_p_f {\n"
              "    float a;\n} cs_p_f;\nCS_API int cs_go_f(int x);\n#endif\n")
    out = doxygen_filter.filter_text(header, "x.h").split("\n")
    assert len(out) == len(header.split("\n"))
    assert out[0] == "/** @file x.h The file. */"
    assert out[3] == "/// A class."
    assert out[7] == "        // inside a body: not API"
    assert out[10] == "    int v;  ///< a member [m]"
    assert out[14] == "    double a;   /**< gain [V/m] */"
    assert out[17] == "    float a; /**< gain [V/m] */"
    assert out[19].startswith("/** Single-precision (float) variant of cs_go_d(). */ CS_API")


def test_every_trace_column_is_in_the_file_formats_page() -> None:
    # a column added to the trace without a line (and a unit) here fails
    from crane_servo.experiments.trace import TRACE_COLUMNS

    page = (DOCS / "reference" / "file_formats.md").read_text()
    rows = {line.split("|")[1].strip().strip("`") for line in page.splitlines()
            if line.startswith("| `")}
    missing = [c for c in TRACE_COLUMNS if c not in rows]
    assert not missing, f"trace columns without a row in docs/reference/file_formats.md: {missing}"


def test_an_uncommented_c_function_or_field_is_reported(tmp_path: Path, require_tool) -> None:
    # the header's comments through docs/_ext/doxygen_filter.py and Doxygen, as the site reads them
    doxygen = require_tool("doxygen")
    (tmp_path / "inc").mkdir()
    (tmp_path / "inc" / "t.h").write_text(
        "/* A header. */\n#include <stddef.h>\n/* cffi:begin */\ntypedef struct cs_p_d {\n"
        "    double a;   /* gain [V/m] */\n    double b;\n} cs_p_d;\n"
        "/* Does it. */\nint cs_go_d(int x);\nint cs_bare_d(int x);\n/* cffi:end */\n")
    config = (DOCS / "Doxyfile").read_text() + f"\nINPUT = {tmp_path / 'inc'}\n"
    env = dict(os.environ, CRANE_SERVO_DOXYGEN_OUT=str(tmp_path / "out"))
    done = subprocess.run([doxygen, "-"], input=config, cwd=ROOT, env=env, text=True,
                          capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr
    missing = crane_servo_docs.c_abi_undocumented(tmp_path / "out" / "xml")
    assert sorted(missing) == ["cs_bare_d", "cs_p_d.b"]


# ---- the pages as a browser reads them ----------------------------------------------------

import html_check  # noqa: E402  (docs/_ext)

#: docs/algorithm.md's paragraph as it was: `k_theta` and `>= 0` on two lines, so the second
#: line starts a block quote, the code span breaks and `Config<S>` is left as a raw tag.
BROKEN_PARAGRAPH = ("Shared: `Ts > 0`, `k_theta\n>= 0`, `rope_min > 0`, the C struct and\n"
                    "`Config<S>`'s default.\n")


def test_every_built_page_is_well_formed_html(site: Path) -> None:
    problems = html_check.site_problems(site)
    assert not problems, "\n".join(problems[:20])


def test_the_html_check_catches_a_broken_code_span() -> None:
    """What MyST's Markdown parser (markdown-it, HTML on) makes of the broken paragraph is a
    page a browser strikes through; the mended paragraph is clean."""
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark")
    broken = md.render(BROKEN_PARAGRAPH)
    assert "<S>" in broken
    assert any("'<S>' is not an HTML tag" in p for p in html_check.page_problems(broken))
    fixed = BROKEN_PARAGRAPH.replace("`k_theta\n>= 0`", "`k_theta >= 0`\n")
    assert html_check.page_problems(md.render(fixed)) == []
    assert html_check.page_problems("<div><p>a</div>") == []  # </p> may be left out
    assert html_check.page_problems("<div><span>a</div>") == [
        "line 1: <span> is not closed (</div> at line 1)"]


def test_math_is_typeset_by_a_mathjax_the_site_carries(site: Path) -> None:
    """No page loads a script from the network; the pages with math load the site's MathJax
    (Debian's libjs-mathjax, copied at build time) with a configuration the copy holds."""
    import re

    page = (site / "algorithm.html").read_text()
    scripts = re.findall(r'<script[^>]*src="([^"]+)"', page)
    assert not [s for s in scripts if "://" in s or s.startswith("//")], scripts
    mathjax = [s for s in scripts if "MathJax.js" in s]
    assert mathjax == ["_static/mathjax/MathJax.js?config=TeX-AMS_CHTML-full"]
    assert (site / "_static" / "mathjax" / "MathJax.js").is_file()
    assert (site / "_static" / "mathjax" / "config" / "TeX-AMS_CHTML-full.js").is_file()
    assert "\\[" in page  # the math is there for MathJax to typeset


def test_the_command_reference_lists_every_command_and_option(site: Path) -> None:
    import argparse

    from crane_servo.cli import _parser

    page = (site / "reference" / "commands.html").read_text()
    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in sub.choices.items():
        assert f"crane-servo {name}" in page, name
        for action in command._actions:
            if isinstance(action, argparse._HelpAction):
                continue  # every command's -h; the page says --help once
            for flag in action.option_strings:
                assert f"<code class=\"docutils literal notranslate\"><span class=\"pre\">{flag}" \
                       f"</span></code>" in page, (name, flag)
