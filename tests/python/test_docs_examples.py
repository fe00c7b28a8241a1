"""Every example of the documentation pages runs (docs/**/*.md; /work/notes/docs_convention.md).

- ``console`` blocks: each ``$ `` line is a command (a trailing ``\\`` continues it), run in
  order with ``sh`` from a copy of the repository root whose ``out/`` is a fresh, empty
  folder (the other top-level entries are links to the real ones), ``crane-servo`` being the
  package's CLI; it must exit 0. An HTML comment ``<!-- docs-test: CMD ... -->`` right after
  the block replaces the block's commands by its reduced ones (one per line).
- ``python`` blocks run in order in one namespace per page, from that same folder; a block
  with ``>>>`` prompts is a doctest (its shown output is checked).
- ``c`` blocks with ``int main`` are compiled against the headers and the library in use
  (with the gains header ``crane-servo design`` writes on the include path) and run: exit 0.

A page's examples are one test; its commands see what its earlier commands wrote.

README.md is run the same way, and every block of it must be one that runs (see
``test_readme_examples_run``): its ``sh`` blocks are commands, one per line (a docs-test
comment gives the reduced form as for ``console``), its ``python`` block is a doctest, its C
snippet is compiled and run by ctest (``tests/consumers/readme_snippet``), and its ``text``
block, the map of the tree, is checked path by path.
"""

from __future__ import annotations

import argparse
import doctest
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
PACKAGE = ROOT / "python" / "crane_servo"
README_MAX_LINES = 200  # issue 22: "a README of about 150-200 lines"
README_FIGURE_MAX_BYTES = 150_000  # a figure that keeps the clone small
#: The README heading whose ```c block ctest's readme_snippet consumer compiles and runs.
README_C_HEADING = "## Using the library from C or C++"
COMMAND_TIMEOUT_S = 600  # the longest reduced command (a paper run with plots) takes ~10 s


@dataclass(frozen=True)
class Example:
    """One fenced block of a page: its language, text and first line (1-based)."""

    lang: str
    text: str
    line: int
    reduced: tuple[str, ...] | None = None  # console, sh: the docs-test comment's commands


_FENCE = re.compile(r"^(?P<indent> {0,3})(?P<fence>`{3,}|~{3,})\s*(?P<info>[^`\s]*)[^`]*$")
_DOCS_TEST = re.compile(r"^\s*<!--\s*docs-test:(?P<body>.*?)-->", re.S)


def parse_examples(text: str) -> list[Example]:
    """The fenced blocks of a MyST page, with the reduced commands that follow a block."""
    lines = text.split("\n")
    examples: list[Example] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, lang, start = m.group("fence"), m.group("info").lower(), i + 1
        j = start
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        body = "\n".join(lines[start:j])
        reduced = None
        rest = "\n".join(lines[j + 1:]).lstrip("\n")
        comment = _DOCS_TEST.match(rest)
        if comment and lang in ("console", "sh"):
            reduced = tuple(line.strip().removeprefix("$ ").strip()
                            for line in comment.group("body").split("\n") if line.strip())
        examples.append(Example(lang, body, start + 1, reduced))
        i = j + 1
    return examples


def console_commands(example: Example) -> list[str]:
    """The commands of a console or sh block (its reduced form when it has one).

    A console block's commands are its ``$ `` lines; an sh block's every line that is not
    blank or a comment.
    """
    if example.reduced is not None:
        return list(example.reduced)
    prompt = "$ " if example.lang == "console" else ""
    commands: list[str] = []
    lines = iter(example.text.split("\n"))
    for line in lines:
        if not line.startswith(prompt) or not line.strip() or line.lstrip().startswith("#"):
            continue
        command = line[len(prompt):]
        while command.endswith("\\"):
            command = command[:-1].rstrip() + " " + next(lines, "").strip()
        commands.append(command.strip())
    return commands


def pages() -> list[Path]:
    """Every Markdown page of the site that has an example to run."""
    found = []
    for page in sorted(DOCS.rglob("*.md")):
        if "_generated" in page.parts:
            continue
        if any(e.lang in ("console", "python") or (e.lang == "c" and "int main" in e.text)
               for e in parse_examples(page.read_text())):
            found.append(page)
    return found


def _sandbox(tmp: Path) -> Path:
    """A repository root whose out/ is empty and private; everything else links the real one."""
    root = tmp / "root"
    root.mkdir()
    for entry in ROOT.iterdir():
        if entry.name not in ("out", ".git"):
            (root / entry.name).symlink_to(entry)
    (root / "out").mkdir()
    bin_dir = tmp / "bin"
    bin_dir.mkdir()
    cli = bin_dir / "crane-servo"
    cli.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m crane_servo "$@"\n')
    cli.chmod(0o755)
    return root


def _run_console(example: Example, root: Path, env: dict[str, str], where: str) -> None:
    for command in console_commands(example):
        done = subprocess.run(["sh", "-c", command], cwd=root, env=env, capture_output=True,
                              text=True, timeout=COMMAND_TIMEOUT_S)
        assert done.returncode == 0, (
            f"{where}: `{command}` exited {done.returncode}\n--- stdout\n{done.stdout[-3000:]}"
            f"\n--- stderr\n{done.stderr[-3000:]}")


def _run_python(example: Example, namespace: dict, where: str) -> None:
    if ">>>" in example.text:
        test = doctest.DocTestParser().get_doctest(example.text, namespace, where, where,
                                                   example.line - 1)
        runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS |
                                       doctest.NORMALIZE_WHITESPACE)
        lines: list[str] = []
        runner.run(test, out=lines.append, clear_globs=False)
        assert runner.failures == 0, f"{where}: doctest failed\n{''.join(lines)}"
        return
    code = compile("\n" * (example.line - 1) + example.text, where.split(":")[0], "exec")
    exec(code, namespace)  # noqa: S102 - running the page's example is the test


def _c_build_inputs(tmp: Path) -> tuple[Path, Path, Path]:
    """The header folder, the gains header folder and the shared library in use."""
    from crane_servo.controller.binding import header_path, library_path
    from crane_servo.design.codegen import write_header
    from crane_servo.design.gains import design

    gains_dir = tmp / "gains"
    gains_dir.mkdir(exist_ok=True)
    write_header(design(), gains_dir)
    return header_path().parents[1], gains_dir, library_path()


def _run_c(example: Example, tmp: Path, where: str) -> None:
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "a C compiler is needed (`make system` installs gcc)"
    include, gains_dir, library = _c_build_inputs(tmp)
    source = tmp / f"example_{example.line}.c"
    source.write_text(example.text + "\n")
    exe = tmp / f"example_{example.line}"
    build = subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", f"-I{include}",
                            f"-I{gains_dir}", str(source), "-o", str(exe), str(library), "-lm",
                            f"-Wl,-rpath,{library.parent}"],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, f"{where}: does not compile\n{build.stderr[-3000:]}"
    done = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, (f"{where}: exited {done.returncode}\n{done.stdout[-2000:]}"
                                  f"\n{done.stderr[-2000:]}")


def _enter_sandbox(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, dict]:
    """Make the sandbox root the working folder; return it and the commands' environment."""
    root = _sandbox(tmp_path)
    env = dict(os.environ, PATH=f"{tmp_path / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}",
               MPLBACKEND="Agg")
    monkeypatch.chdir(root)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    return root, env


@pytest.mark.parametrize("page", pages(), ids=lambda p: str(p.relative_to(DOCS)))
def test_page_examples_run(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root, env = _enter_sandbox(tmp_path, monkeypatch)
    namespace: dict = {"__name__": "__docs_example__"}
    name = str(page.relative_to(ROOT))
    ran = 0
    for example in parse_examples(page.read_text()):
        where = f"{name}:{example.line}"
        if example.lang == "console":
            _run_console(example, root, env, where)
        elif example.lang == "python":
            _run_python(example, namespace, where)
        elif example.lang == "c" and "int main" in example.text:
            _run_c(example, tmp_path, where)
        else:
            continue
        ran += 1
    assert ran > 0


def test_parser_reads_commands_reduced_forms_and_continuations() -> None:
    page = ("Text\n\n```console\n$ crane-servo sweep a.toml \\\n    --out out/s\nshown output\n"
            "$ crane-servo design\n```\n<!-- docs-test: crane-servo sweep a.toml --samples 8 -->\n"
            "\n```console\n$ crane-servo design --out out/d \\\n  --quiet\nwrote out/d\n```\n"
            "\n````python\nx = 1\n````\n\n```text\n$ not run\n```\n")
    examples = parse_examples(page)
    assert [e.lang for e in examples] == ["console", "console", "python", "text"]
    assert console_commands(examples[0]) == ["crane-servo sweep a.toml --samples 8"]
    assert console_commands(examples[1]) == ["crane-servo design --out out/d --quiet"]
    assert examples[2].text == "x = 1" and examples[2].line == 18


def test_the_guides_of_the_site_have_examples() -> None:
    # the issue: each guide is a page whose commands the tests run
    names = {str(p.relative_to(DOCS)) for p in pages()}
    for guide in ("guides/getting_started.md", "guides/paper_experiment.md", "guides/mcu.md",
                  "guides/hil_serial.md"):
        assert guide in names, f"{guide} has no example that the tests run"


def test_a_wrong_doctest_output_and_a_failing_command_fail(tmp_path: Path) -> None:
    with pytest.raises(AssertionError, match="doctest failed"):
        _run_python(Example("python", ">>> 1 + 1\n3", 1), {}, "page.md:1")
    _run_python(Example("python", ">>> 1 + 1\n2", 1), {}, "page.md:1")
    with pytest.raises(AssertionError, match="exited 3"):
        _run_console(Example("console", "$ true\n$ exit 3", 1), tmp_path, dict(os.environ),
                     "page.md:1")


def tree_map_paths(text: str) -> list[Path]:
    """The paths a map of the tree names: the first word of each line, an indented line's
    under the last unindented one (``model/`` under ``python/crane_servo/``)."""
    paths: list[Path] = []
    parent = Path()
    for line in text.splitlines():
        if not line.strip():
            continue
        path = Path(line.split()[0])
        if line.startswith(" "):
            path = parent / path
        else:
            parent = path
        paths.append(path)
    return paths


def _c_snippet_is_ctests(example: Example, text: str) -> None:
    # The README's C snippet has no main(): ctest's readme_snippet consumer wraps it in one
    # and runs it (tests/CMakeLists.txt); it takes the first ```c block after this heading.
    heading = text.find(f"\n{README_C_HEADING}\n")
    assert heading >= 0, f"README.md has no heading {README_C_HEADING!r} (ctest needs it)"
    first_c = next(e for e in parse_examples(text[heading:]) if e.lang == "c")
    assert first_c.text == example.text, (
        f"README.md:{example.line}: a C block that is not the one under {README_C_HEADING!r}, "
        f"which ctest runs")


def test_readme_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every block of the README runs as written, or is checked against what it shows.

    ``make demo`` and ``make test`` cannot run here: both install into the shared ``.venv``,
    and ``make test`` runs this very suite (13 minutes). Their block's docs-test comment
    checks with ``make -n`` that each target runs what the README says it does and runs the
    demo's command itself (without the figures, as the docs pages do).
    """
    text = README.read_text()
    root, env = _enter_sandbox(tmp_path, monkeypatch)
    namespace: dict = {"__name__": "__readme__"}
    for example in parse_examples(text):
        where = f"README.md:{example.line}"
        if example.lang == "sh":
            _run_console(example, root, env, where)
        elif example.lang == "python":
            _run_python(example, namespace, where)
        elif example.lang == "c":
            _c_snippet_is_ctests(example, text)
        elif example.lang == "text":
            missing = [str(p) for p in tree_map_paths(example.text) if not (ROOT / p).exists()]
            assert not missing, f"{where}: the map names paths that do not exist: {missing}"
        else:
            pytest.fail(f"{where}: a {example.lang or 'plain'} block, which no test runs")


def test_readme_map_and_command_table_match_the_code() -> None:
    text = README.read_text()
    maps = [e for e in parse_examples(text) if e.lang == "text"]
    assert len(maps) == 1, "README.md: one text block, the map of the tree"
    mapped = {p.name for p in tree_map_paths(maps[0].text)
              if p.parent == PACKAGE.relative_to(ROOT)}
    rooms = {d.name for d in PACKAGE.iterdir() if (d / "__init__.py").is_file()}
    assert rooms <= mapped, f"README.md's map leaves out {sorted(rooms - mapped)}"

    from crane_servo.cli import _parser  # the command line's own parser, as the docs use it
    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    listed = set(re.findall(r"^\| `crane-servo ([a-z-]+)` \|", text, re.M))
    assert listed == set(sub.choices), (
        f"README.md's command table: missing {sorted(set(sub.choices) - listed)}, "
        f"not commands {sorted(listed - set(sub.choices))}")


def test_readme_is_short_and_shows_a_figure() -> None:
    text = README.read_text()
    lines = len(text.splitlines())
    assert lines <= README_MAX_LINES, f"README.md has {lines} lines (at most {README_MAX_LINES})"
    for command in ("make demo", "make test"):  # .ci/run and CI rely on the README naming them
        assert command in text
    figures = re.findall(r"!\[[^\]]+\]\(([^)\s]+\.png)\)", text)
    assert figures, "README.md shows no PNG figure"
    for figure in figures:
        path = ROOT / figure
        assert path.is_file(), f"README.md's figure {figure} does not exist"
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{figure} is not a PNG"
        assert path.stat().st_size <= README_FIGURE_MAX_BYTES, f"{figure} is too large"
