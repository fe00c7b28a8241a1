"""The package's import order holds: a room imports only rooms below it or beside it.

``errors, types -> model -> design -> controller -> sim, files, links -> experiments,
identification, target -> commands``. Every import counts, the lazy ones inside functions and
those under ``TYPE_CHECKING`` too: a lazy import against the order is the same tangle, only
found later.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "python" / "crane_servo"

#: Each room (a subpackage, or a top-level module) and its layer; a room may import its own
#: layer and those below.
LAYERS = {
    "errors": 0, "types": 0, "validation": 0,
    "model": 1,
    "design": 2,
    "controller": 3,
    "sim": 4, "files": 4, "links": 4,
    "experiments": 5, "identification": 5, "target": 5,
    "commands": 6, "cli": 6, "__main__": 6,
}


def _module(path: Path, root: Path = PACKAGE) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, root: Path = PACKAGE) -> list[tuple[str, int]]:
    """Every ``crane_servo`` module ``path`` imports, anywhere in it, with the line."""
    module = _module(path, root)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                names = [node.module] if node.module else [a.name for a in node.names]
                found += [(f"{base}.{name}", node.lineno) for name in names]
            elif node.module:
                found.append((node.module, node.lineno))
    return [(name, line) for name, line in found if name.split(".")[0] == "crane_servo"]


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def wrong_edges(root: Path = PACKAGE) -> list[str]:
    """``file:line: a -> b`` for every import of a room above the importer's."""
    out = []
    for path in sorted(root.rglob("*.py")):
        here = _room(_module(path, root))
        for name, line in imports(path, root):
            there = _room(name)
            if here in LAYERS and there in LAYERS and LAYERS[there] > LAYERS[here]:
                out.append(f"{path.relative_to(root.parent)}:{line}: {here} -> {there} "
                           f"({name})")
    return out


def test_every_room_of_the_package_has_a_layer() -> None:
    rooms = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    rooms |= {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert rooms - set(LAYERS) == set(), "a new room needs its place in LAYERS"


def test_no_import_runs_against_the_order() -> None:
    wrong = wrong_edges()
    assert not wrong, "imports against the layer order:\n" + "\n".join(wrong)


def test_a_wrong_import_is_found_lazy_or_under_type_checking(tmp_path: Path) -> None:
    root = tmp_path / "crane_servo"
    (root / "model").mkdir(parents=True)
    (root / "experiments").mkdir()
    for folder in (root, root / "model", root / "experiments"):
        (folder / "__init__.py").write_text("")
    (root / "experiments" / "run.py").write_text("from ..model import params\n")
    (root / "model" / "params.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
        "    from ..experiments.run import x\n\n\ndef f():\n"
        "    import crane_servo.experiments.run\n")
    assert wrong_edges(root) == [
        "crane_servo/model/params.py:3: model -> experiments (crane_servo.experiments.run)",
        "crane_servo/model/params.py:7: model -> experiments (crane_servo.experiments.run)"]


@pytest.mark.parametrize("module, expected", [
    ("crane_servo/links/serial/session.py", "crane_servo.types.config_hash"),
])
def test_relative_imports_resolve_to_their_module(module: str, expected: str) -> None:
    assert expected in {name for name, _ in imports(PACKAGE.parent / module)}
