"""Entity paths are spelled in one module: ``sinks/rerun/paths.py``. The loggers and the
blueprints of every study build theirs from it (checked on the source: no string literal that
starts with "/" elsewhere, docstrings aside), and blueprint contents derive from the paths."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import ops_replay.sinks.rerun as rerun_sinks
from ops_replay.sinks.rerun import paths

PACKAGE = Path(rerun_sinks.__file__).parent
# paths.py spells them; read.py only reads Rerun's own blueprint store ("/view/**", …).
# paths.py spells the recording's entity paths; read.py and viewer_check.py read the blueprint
# store's own paths (/container/…, /view/…, /viewport) as the viewer writes them.
SPELLERS = {"paths.py", "read.py", "viewer_check.py"}


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.FunctionDef | ast.ClassDef) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            ids.add(id(node.value))  # attribute docstrings
    return ids


def _path_literals(source: str) -> list[tuple[int, str]]:
    tree = ast.parse(source)
    skip = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr):
            head = node.values[0] if node.values else None
            if isinstance(head, ast.Constant) and str(head.value).startswith("/"):
                found.append((node.lineno, ast.unparse(node)))
            skip.update(id(v) for v in node.values)
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and id(node) not in skip
            and (node.value.startswith("/") or "$origin" in node.value)
        ):
            found.append((node.lineno, node.value))
    return found


@pytest.mark.parametrize(
    "module", sorted(p.name for p in PACKAGE.glob("*.py") if p.name not in SPELLERS)
)
def test_no_entity_path_spelled_outside_paths(module):
    found = _path_literals((PACKAGE / module).read_text())
    assert not found, f"{module} spells entity paths: {found}"


def test_the_check_sees_literals_and_f_strings():
    src = (
        'def f(s):\n    """/doc/string"""\n'
        '    return ["/world/earth", f"/cases/{s}", "+ $origin/x"]\n'
    )
    assert [v for _, v in _path_literals(src)] == ["/world/earth", "f'/cases/{s}'", "+ $origin/x"]


def test_blueprint_contents_from_paths():
    origin = paths.LOOK_ANGLES
    assert paths.relative(origin, paths.look_angle("BIAK", paths.EL_DEG)) == "+ $origin/BIAK/el_deg"
    assert paths.include(paths.OPEN_UTC_H) == "+ /year/open_utc_h"
    with pytest.raises(ValueError, match="not under"):
        paths.relative(paths.LOOK_ANGLES, paths.ALTITUDE)
    with pytest.raises(ValueError, match="not under"):  # a prefix is not a parent
        paths.relative("/series/look", paths.look_angle("BIAK"))
