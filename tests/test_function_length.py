"""Functions stay under about 50 lines (signature and docstring included), AST over the package.

A new function over :data:`LIMIT` lines fails. The ones already over it are listed in
:data:`KNOWN` by qualified name, each with why it is still long; shortening one (by extracting
named steps) and deleting its line here is always welcome. Tools (``tools/``) are scripts and
not checked.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 50

#: "path::Qualified.name" -> why it is still over the limit
KNOWN: dict[str, str] = {
    "ur_surface/admittance/model.py::Admittance.step":
        "hot path, solves unrolled on floats; its NumPy reference is named above it",
}


def _functions(path: Path):
    """(qualified name, lines) of every function and method in the module at ``path``."""
    stack = [(ast.parse(path.read_text()), "")]
    while stack:
        node, prefix = stack.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield prefix + child.name, child.end_lineno - child.lineno + 1
                stack.append((child, prefix + child.name + "."))
            elif isinstance(child, ast.ClassDef):
                stack.append((child, prefix + child.name + "."))


def _long_functions() -> dict[str, int]:
    out = {}
    for top in ("ur_surface", "sim"):
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            for name, lines in _functions(path):
                if lines > LIMIT:
                    out[f"{rel}::{name}"] = lines
    return out


def test_the_check_can_fail(tmp_path: Path) -> None:
    # a method of LIMIT body lines is LIMIT + 1 lines long, over the limit
    body = "\n".join(f"        x{i} = {i}" for i in range(LIMIT))
    path = tmp_path / "m.py"
    path.write_text(f"class A:\n    def f(self):\n{body}\n\n    def g(self):\n        pass\n")
    assert dict(_functions(path)) == {"A.f": LIMIT + 1, "A.g": 2}


def test_no_new_function_over_the_limit() -> None:
    new = {name: n for name, n in _long_functions().items() if name not in KNOWN}
    assert not new, (f"functions over {LIMIT} lines (cut them into named steps, or, for an "
                     f"unrolled hot path, list it in KNOWN with why): {new}")
