"""Sphinx extension of the crane_servo site: what the pages need that is made at build time.

At ``builder-inited`` (before any page is read):

- the Python API pages: one page per package of ``crane_servo`` (a section per module) under
  ``_generated/api/`` (autodoc directives for every public name: ``__all__``, or the public
  names the module defines), and an undocumented public name (module, class, function,
  method, property, data) is a warning, so ``-W`` fails on it;
- the C/C++ reference: Doxygen (``docs/Doxyfile``) writes the XML that breathe reads; a
  function, enumerator or struct field of a C header without a comment is a warning;
- the demo's figures and table: ``crane-servo paper`` writes them into ``_generated/demo/``,
  exactly what ``make demo`` writes into ``out/paper/``;
- the command reference (:mod:`command_reference`), from the command line's parser.

At ``build-finished``: MathJax copied into the site (the math renders offline), and the pages
checked as HTML (:mod:`html_check`: a raw tag from a broken Markdown construct is a warning).

Where the generated parts go: ``_generated/`` in the source folder (API pages, demo output),
``$CRANE_SERVO_DOCS_WORK`` (default ``build/docs``) for the Doxygen XML.
"""

from __future__ import annotations

import ast
import dataclasses
import enum
import importlib
import inspect
import os
import pkgutil
import re
import subprocess
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Iterator

from sphinx.application import Sphinx
from sphinx.errors import ExtensionError, PycodeError
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging

logger = logging.getLogger(__name__)

PACKAGE = "crane_servo"
SKIP_MODULES = {"crane_servo.__main__"}


# ---- Python API pages --------------------------------------------------------------------

# Public data names without a `#:` comment, in files whose owners document them at the next
# integration; listed by name so that any other undocumented name fails the build. Empty it.
KNOWN_UNDOCUMENTED = frozenset({
    "crane_servo.design.codegen.DEFAULT_HEADER_NAME",
    "crane_servo.target.budget.CONTROLLER_RAM_BUDGET",
    "crane_servo.target.replay_format.HEADER_DTYPE",
    "crane_servo.target.replay_format.MAGIC_IN",
    "crane_servo.target.replay_format.MAGIC_TRAILER",
    "crane_servo.target.replay_format.MAX_MOVES",
    "crane_servo.target.replay_format.MOVE_DTYPE",
    "crane_servo.target.replay_format.NO_FAULT",
    "crane_servo.target.replay_format.RECORD_DTYPE",
    "crane_servo.target.replay_format.SAMPLE_DTYPE",
    "crane_servo.target.replay_format.TRAILER_DTYPE",
})


def public_modules(package: str = PACKAGE) -> Iterator[str]:
    """Yield the package and every public module below it (no ``_private`` part), sorted."""
    root = importlib.import_module(package)
    names = [package]
    def failed(name: str) -> None:
        logger.warning(f"crane_servo API: the package {name} does not import: "
                       f"{sys.exc_info()[1]!r}")

    for info in pkgutil.walk_packages(root.__path__, prefix=package + ".", onerror=failed):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        if info.name not in SKIP_MODULES:
            names.append(info.name)
    yield from sorted(names)


def public_names(module: types.ModuleType) -> list[str]:
    """``__all__``, or the public classes and functions the module defines itself."""
    if hasattr(module, "__all__"):
        return [str(n) for n in module.__all__]
    return sorted(n for n, v in vars(module).items()
                  if not n.startswith("_") and (inspect.isclass(v) or inspect.isfunction(v))
                  and getattr(v, "__module__", None) == module.__name__)


def assigned_names(module: types.ModuleType) -> set[str]:
    """The names the module's own source assigns at top level (its data, not imports)."""
    try:
        tree = ast.parse(inspect.getsource(module))
    except (OSError, TypeError):
        return set()
    names: set[str] = set()
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, (ast.AnnAssign, ast.AugAssign)) else []
        for target in targets:
            names.update(n.id for n in ast.walk(target) if isinstance(n, ast.Name))
    return names


def data_home(module: types.ModuleType, name: str) -> str | None:
    """Where a data name that ``module`` imports is defined (a loaded crane_servo module)."""
    value = getattr(module, name)
    for other in sorted(m for m in sys.modules if m == PACKAGE or m.startswith(PACKAGE + ".")):
        mod = sys.modules[other]
        if mod is not module and vars(mod).get(name) is value and name in assigned_names(mod):
            return other
    return None


def _own_doc(obj: Any) -> str | None:
    """The docstring written for ``obj`` (None for a generated or inherited one)."""
    if inspect.isclass(obj):
        doc = obj.__dict__.get("__doc__")
        if doc and dataclasses.is_dataclass(obj) and doc.startswith(obj.__name__ + "("):
            return None  # the signature dataclasses writes when there is no docstring
        if doc and issubclass(obj, enum.Enum) and doc in (enum.Enum.__doc__, "An enumeration."):
            return None
        if doc and issubclass(obj, tuple) and doc.startswith(obj.__name__ + "("):
            return None  # a NamedTuple's generated docstring
        return doc.strip() if doc else None
    doc = inspect.getdoc(obj)
    return doc.strip() if doc else None


def undocumented(module: types.ModuleType) -> list[str]:
    """The public names of ``module`` (and their public methods) that have no docstring."""
    missing = [] if (module.__doc__ or "").strip() else [module.__name__]
    try:
        attr_docs = ModuleAnalyzer.for_module(module.__name__).find_attr_docs()
    except PycodeError:  # no source to read the `#:` comments from
        attr_docs = {}
    for name in public_names(module):
        obj = getattr(module, name, None)
        if obj is None or getattr(obj, "__module__", module.__name__) != module.__name__:
            continue  # re-exported: checked where it is defined
        if (inspect.isclass(obj) or inspect.isroutine(obj)) and not _own_doc(obj):
            missing.append(f"{module.__name__}.{name}")
        elif not (inspect.isclass(obj) or inspect.isroutine(obj) or inspect.ismodule(obj)):
            if name in assigned_names(module) and ("", name) not in attr_docs:
                missing.append(f"{module.__name__}.{name}")
        if inspect.isclass(obj):
            for attr, value in vars(obj).items():
                if attr.startswith("_"):
                    continue
                func = value.fget if isinstance(value, property) else \
                    getattr(value, "__func__", value)
                if not (inspect.isfunction(func) or isinstance(value, property)):
                    continue
                if not inspect.getdoc(getattr(obj, attr, None)) and not func.__doc__:
                    if not any(inspect.getdoc(getattr(base, attr, None))
                               for base in obj.__mro__[1:] if hasattr(base, attr)):
                        missing.append(f"{module.__name__}.{name}.{attr}")
    return missing


def _directive(module: types.ModuleType, name: str) -> str:
    """The autodoc directive that documents ``module.name``, or a pointer to its home."""
    obj = getattr(module, name)
    home = getattr(obj, "__module__", module.__name__)
    if (inspect.isclass(obj) or inspect.isroutine(obj)) and home != module.__name__:
        if home.startswith(PACKAGE + ".") or home == PACKAGE:
            return f"- ``{name}``: re-exported from :py:obj:`{home}.{name}`\n"
        return f"- ``{name}``: re-exported from ``{home}``\n"
    full = f"{module.__name__}.{name}"
    if inspect.ismodule(obj):
        return f"- ``{name}``: the module :py:mod:`{obj.__name__}`\n"
    if not (inspect.isclass(obj) or inspect.isroutine(obj)) and \
            name not in assigned_names(module):
        where = data_home(module, name)
        return (f"- ``{name}``: re-exported from :py:data:`{where}.{name}`\n" if where else
                f"- ``{name}``: imported from elsewhere\n")
    if inspect.isclass(obj):
        if issubclass(obj, BaseException):
            return f".. autoexception:: {full}\n   :show-inheritance:\n"
        return (f".. autoclass:: {full}\n   :members:\n   :undoc-members:\n"
                f"   :show-inheritance:\n   :member-order: bysource\n")
    if inspect.isroutine(obj):
        return f".. autofunction:: {full}\n"
    return f".. autodata:: {full}\n   :no-value:\n" if _long_value(obj) else \
        f".. autodata:: {full}\n"


def _long_value(obj: Any) -> bool:
    return len(repr(obj)) > 120


def page_of(name: str) -> str:
    """The API page a module is on: its package's (a package is on its own page)."""
    module = importlib.import_module(name)
    return name if hasattr(module, "__path__") else name.rpartition(".")[0]


def module_section(name: str, level: str) -> str:
    """The reST of one module: a heading (underlined with ``level``, none if empty), its
    docstring and a directive per public name."""
    module = importlib.import_module(name)
    title = f"``{name}``"
    parts = [f"{title}\n{level * len(title)}\n"] if level else []
    parts.append(f".. automodule:: {name}\n   :no-members:\n")
    entries = [_directive(module, n) for n in public_names(module)]
    pointers = [e for e in entries if e.startswith("- ")]
    parts += [e for e in entries if not e.startswith("- ")]
    if pointers:
        parts.append("Also exported here:\n\n" + "".join(pointers))
    return "\n".join(parts) + "\n"


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def write_api_pages(srcdir: Path) -> None:
    """Write one page per package (the package, then each of its modules as a section) and
    their index; warn on an undocumented public name."""
    folder = srcdir / "_generated" / "api"
    pages: dict[str, list[str]] = {}
    for name in public_modules():
        try:
            module = importlib.import_module(name)
            page = page_of(name)
            section = module_section(name, "" if name == page else "-")
        except Exception as exc:  # a module that does not import cannot be documented
            logger.warning(f"crane_servo API: {name} does not import: {exc!r}")
            continue
        for missing in undocumented(module):
            if missing in KNOWN_UNDOCUMENTED:
                continue
            logger.warning(f"crane_servo API: {missing} has no docstring (every public "
                           f"name needs one: numpydoc style; data: a `#:` comment above it)")
        pages.setdefault(page, []).append(section)
    for page, sections in pages.items():
        title = f"``{page}``"
        _write_if_changed(folder / f"{page}.rst",
                          f"{title}\n{'=' * len(title)}\n\n" + "\n".join(sections))
    for stale in folder.glob("*.rst"):
        if stale.stem not in pages and stale.name != "index.rst":
            stale.unlink()
    index = ("Python API\n==========\n\nEvery public name of the package, generated from the "
             "docstrings: one page per package, a section per module.\n\n.. toctree::\n"
             "   :maxdepth: 2\n\n" + "".join(f"   {n}\n" for n in sorted(pages)))
    _write_if_changed(folder / "index.rst", index)


# ---- Doxygen, demo figures ----------------------------------------------------------------

def root_dir(srcdir: Path) -> Path:
    """The repository root: ``$CRANE_SERVO_ROOT``, or the folder above ``docs/``."""
    env = os.environ.get("CRANE_SERVO_ROOT")
    return Path(env).resolve() if env else srcdir.resolve().parent


def start_doxygen(srcdir: Path, work: Path) -> tuple[subprocess.Popen, Path]:
    """Start Doxygen on the headers; return the process and its XML folder."""
    root = root_dir(srcdir)
    out = work / "doxygen"
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, CRANE_SERVO_DOXYGEN_OUT=str(out))
    try:
        process = subprocess.Popen(["doxygen", str(srcdir / "Doxyfile")], cwd=root, env=env,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    except FileNotFoundError:
        raise ExtensionError("doxygen is not installed (`make system` installs it)") from None
    return process, out / "xml"


# C ABI names without a comment in headers whose owners comment them at the next integration;
# listed by name so that any other undocumented function, enumerator or field fails the build.
KNOWN_UNDOCUMENTED_C = frozenset({
    # crane_servo.h, the enhanced-mode fields (the comment of a row names three fields)
    "cs_enhanced_d.travel_l_vel", "cs_enhanced_d.hoist_l_vel", "cs_enhanced_d.hoist_l_dist",
    "cs_enhanced_f.travel_l_vel", "cs_enhanced_f.hoist_l_vel", "cs_enhanced_f.hoist_l_dist",
    # crane_servo_baselines.h
    "cs_bl_profile_size_d", "cs_bl_lqr_size_d", "cs_bl_lqr_init_d", "cs_bl_lqr_reset_d",
    "cs_bl_pid_size_d", "cs_bl_pid_init_d", "cs_bl_pid_reset_d",
    "cs_bl_hoist_d.l0", "cs_bl_hoist_d.n_blend", "cs_bl_hoist_d.n_cruise",
    "cs_bl_hoist_d.accel", "cs_bl_hoist_d.start",
    "cs_bl_lqr_out_d.u_ff", "cs_bl_lqr_out_d.u_fb", "cs_bl_lqr_out_d.u_raw",
    "cs_bl_lqr_out_d.u", "cs_bl_lqr_out_d.friction",
    "cs_bl_lqr_table_d.count", "cs_bl_lqr_table_d.length", "cs_bl_lqr_table_d.a",
    "cs_bl_lqr_table_d.b", "cs_bl_lqr_table_d.k", "cs_bl_lqr_table_d.l",
    "cs_bl_pid_gains_d.kp_x", "cs_bl_pid_gains_d.kp_v", "cs_bl_pid_gains_d.ki_ts",
    "cs_bl_pid_gains_d.alpha", "cs_bl_pid_gains_d.u_max", "cs_bl_pid_gains_d.ts",
    "cs_bl_profile_settings_d.accel_max", "cs_bl_profile_settings_d.speed_max",
    "cs_bl_profile_settings_d.gravity", "cs_bl_profile_settings_d.ts",
    "cs_bl_shaper_d.delay", "cs_bl_shaper_d.weight", "cs_bl_shaper_d.count",
    "cs_bl_travel_d.phi", "cs_bl_travel_d.gamma", "cs_bl_travel_d.alpha1",
    "cs_bl_travel_d.u_max", "cs_bl_travel_d.ts",
})


def _described(node: ET.Element) -> bool:
    parts = (node.find("briefdescription"), node.find("detaileddescription"))
    return any("".join(part.itertext()).strip() for part in parts if part is not None)


def c_abi_undocumented(xml: Path) -> list[str]:
    """Every function, enumerator and struct field of the C headers without a comment."""
    missing: list[str] = []
    for path in sorted(xml.glob("*_8h.xml")):
        root = ET.parse(path).getroot()
        for member in root.iter("memberdef"):
            if member.get("kind") == "function" and not _described(member):
                missing.append(member.findtext("name", ""))
        missing += [v.findtext("name", "") for v in root.iter("enumvalue") if not _described(v)]
        for inner in root.iter("innerclass"):
            struct_xml = xml / f"{inner.get('refid')}.xml"
            if not struct_xml.is_file():
                continue
            for field in ET.parse(struct_xml).getroot().iter("memberdef"):
                if field.get("kind") == "variable" and not _described(field):
                    missing.append(f"{inner.text}.{field.findtext('name', '')}")
    return missing


def finish_doxygen(process: subprocess.Popen) -> None:
    """Wait for Doxygen; its warnings are the build's."""
    _, stderr = process.communicate(timeout=300)
    if process.returncode != 0:
        raise ExtensionError(f"doxygen failed: {stderr.strip()[-2000:]}")
    for line in stderr.splitlines():
        if "warning:" in line or "error:" in line:
            logger.warning(f"doxygen: {line.strip()}")


def start_demo(srcdir: Path) -> tuple[subprocess.Popen, Path]:
    """Start ``crane-servo paper`` (what ``make demo`` runs) into ``_generated/demo``."""
    out = srcdir / "_generated" / "demo"
    process = subprocess.Popen([sys.executable, "-m", "crane_servo", "paper", "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env=dict(os.environ, MPLBACKEND="Agg"))
    return process, out


def finish_demo(process: subprocess.Popen, out: Path) -> None:
    """Wait for the demo; keep what it printed and its metrics table (``table.md``)."""
    stdout, stderr = process.communicate(timeout=600)
    if process.returncode != 0:
        raise ExtensionError(f"crane-servo paper failed: {stderr.strip()[-2000:]}")
    (out / "stdout.txt").write_text(stdout)
    lines = stdout.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("run ")), None)
    end = next((i for i, line in enumerate(lines) if line.startswith("largest swing")), None)
    if start is None or end is None:
        raise ExtensionError("crane-servo paper printed no metrics table")
    table = "\n".join(lines[start:end + 1])
    (out / "table.md").write_text(f"```text\n{table}\n```\n")


# ``|x|`` in a docstring is an absolute value here (the project defines no substitutions);
# reST would read it as a substitution reference.
_ABS = re.compile(r"(?<![`\w|\\])\|([^|`\n]{1,60}?)\|(?![`\w|])")


def _process_docstring(app: Sphinx, what: str, name: str, obj: Any, options: Any,
                       lines: list[str]) -> None:
    """Docstring fixes at read time: ``|x|`` as literal text, no type docs for data."""
    if what in ("data", "attribute") and not inspect.isclass(obj) and lines:
        type_doc = inspect.getdoc(type(obj)) or ""
        if type_doc and "\n".join(lines).strip().startswith(type_doc.strip()[:40]):
            lines[:] = []
    in_literal = False
    for i, line in enumerate(lines):
        if line.rstrip().endswith("::"):
            in_literal = True
            continue
        if in_literal and line.strip() and not line.startswith((" ", "\t")):
            in_literal = False
        if not in_literal:
            lines[i] = _ABS.sub(lambda m: f"``|{m.group(1)}|``", line)


# Top-level pages the index's own toctrees list; any other top-level page (a feature's own,
# e.g. enhanced_mode.md) joins the algorithm in _generated/extra_pages.md (the index includes
# it), so a new page is in the site without an edit of the index.
INDEXED_PAGES = {"index", "algorithm", "numbers", "changelog", "serial_protocol"}


# The guides in reading order (the issue's); a guide not named here follows them by name.
GUIDE_ORDER = ("getting_started", "crane_files", "identification", "paper_experiment", "mcu",
               "hil_serial", "rtdac", "sweeps", "controllers")


def write_guides_toctree(srcdir: Path) -> None:
    """The index's "Guides" toctree (``_generated/guides.md``): every page of ``guides/``."""
    present = {p.stem for p in (srcdir / "guides").glob("*.md")}
    names = [n for n in GUIDE_ORDER if n in present] + sorted(present - set(GUIDE_ORDER))
    text = ("```{toctree}\n:caption: Guides\n:maxdepth: 1\n\n" +
            "".join(f"guides/{n}\n" for n in names) + "```\n")
    _write_if_changed(srcdir / "_generated" / "guides.md", text)


def write_extra_pages(srcdir: Path) -> None:
    """The index's "The controller" toctree: the algorithm, then any other top-level page."""
    extra = sorted(p.stem for p in srcdir.glob("*.md") if p.stem not in INDEXED_PAGES)
    text = ("```{toctree}\n:caption: The controller\n:maxdepth: 1\n\nalgorithm\n" +
            "".join(f"{n}\n" for n in extra) + "```\n")
    _write_if_changed(srcdir / "_generated" / "extra_pages.md", text)


def _struct_directives(header: Path) -> str:
    names = re.findall(r"^typedef struct (cs_\w+)\s*\{", header.read_text(), re.M)
    return "".join(f"```{{doxygenstruct}} {name}\n:members:\n```\n\n" for name in names)


def write_c_structs(srcdir: Path) -> None:
    """The C ABI page's generated parts: one breathe directive per struct of ``crane_servo.h``
    (``_generated/c_structs.md``: its fields with their comments; ``doxygenfile`` lists the
    structs only), and a section per other C header of the package (``_generated/c_more.md``,
    e.g. a feature's own C ABI)."""
    include = root_dir(srcdir) / "include" / "crane_servo"
    _write_if_changed(srcdir / "_generated" / "c_structs.md",
                      _struct_directives(include / "crane_servo.h"))
    more = []
    for header in sorted(include.glob("*.h")):
        if header.name == "crane_servo.h":
            continue
        more.append(f"## `{header.name}`\n\n```{{doxygenfile}} {header.name}\n:sections: "
                    f"enum typedef func define\n```\n\n{_struct_directives(header)}")
    _write_if_changed(srcdir / "_generated" / "c_more.md", "".join(more))


def write_commands(srcdir: Path) -> None:
    """The command reference (``_generated/commands.md``): every command and option."""
    from command_reference import command_reference

    from crane_servo.cli import _parser  # the command line's own parser

    _write_if_changed(srcdir / "_generated" / "commands.md", command_reference(_parser()))


#: What MathJax 2 needs to typeset TeX as HTML in the browser, copied from Debian's
#: libjs-mathjax into the site, so the pages' math renders with no network.
MATHJAX_PARTS = ("MathJax.js", "config/TeX-AMS_CHTML-full.js", "jax/input/TeX", "jax/element",
                 "jax/output/CommonHTML", "extensions", "fonts/HTML-CSS/TeX/woff")


def copy_mathjax(outdir: Path) -> None:
    """Copy :data:`MATHJAX_PARTS` into ``_static/mathjax`` (``$CRANE_SERVO_MATHJAX`` or
    ``/usr/share/javascript/mathjax``); a missing copy is a warning (so ``-W`` fails)."""
    import shutil

    source = Path(os.environ.get("CRANE_SERVO_MATHJAX", "/usr/share/javascript/mathjax"))
    target = outdir / "_static" / "mathjax"
    for part in MATHJAX_PARTS:
        src = source / part
        if not src.exists():
            logger.warning(f"MathJax: {src} is missing (Debian's libjs-mathjax; `make system` "
                           f"installs it): the math would need the network")
            return
        dst = target / part
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, dirs_exist_ok=True)
        else:
            shutil.copy2(src, dst)


def _build_finished(app: Sphinx, exception: Exception | None) -> None:
    if exception is not None or app.builder.format != "html":
        return
    from html_check import site_problems

    copy_mathjax(Path(app.outdir))
    for problem in site_problems(app.outdir):
        logger.warning(f"HTML: {problem}")


def _builder_inited(app: Sphinx) -> None:
    srcdir = Path(app.srcdir)
    write_guides_toctree(srcdir)
    write_extra_pages(srcdir)
    write_c_structs(srcdir)
    write_commands(srcdir)
    work = Path(os.environ.get("CRANE_SERVO_DOCS_WORK", root_dir(srcdir) / "build" / "docs"))
    doxygen, xml = start_doxygen(srcdir, work)      # the two subprocesses run side by side,
    demo, demo_out = start_demo(srcdir)             # while the API pages are written
    try:
        write_api_pages(srcdir)
    finally:
        finish_doxygen(doxygen)
        finish_demo(demo, demo_out)
    for name in c_abi_undocumented(xml):
        if name not in KNOWN_UNDOCUMENTED_C:
            logger.warning(f"C ABI: {name} has no comment in its header (every function, "
                           f"enumerator and struct field needs one)")
    app.config.breathe_projects = {"crane_servo": str(xml)}
    app.config.breathe_default_project = "crane_servo"


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the build-time steps."""
    app.connect("builder-inited", _builder_inited, priority=100)
    app.connect("build-finished", _build_finished)
    app.connect("autodoc-process-docstring", _process_docstring)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
