"""The core's import arrows, checked on the source (AST) of every module under ur_surface/.

1. Only the command modules (``ur_surface/commands/``) may import the simulator
   (``ur_surface_sim``, installed from the folder ``sim/``; the tuning study lives there too, as
   ``ur_surface_sim.tune``): the library runs a real arm without it.
2. The pure maths (geometry, estimators, admittance, controller) knows nothing of drivers,
   files, clocks, the operating system, logging, the loop or the simulator.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "ur_surface"
SIMULATOR = {"sim", "ur_surface_sim"}
#: the top-level folders of ur_surface/ whose modules may import the simulator
SIM_USERS = ("commands",)
PURE = ("geometry", "admittance", "controller.py", "estimators")
#: modules the pure maths must not import (prefix match on the dotted name)
FORBIDDEN_IN_PURE = (
    "ur_surface.drivers", "ur_surface.log", "ur_surface.loop", "ur_surface.config.loader",
    "ur_surface.status", "ur_surface.commands", "ur_surface.cli", "os", "time", "pathlib", "io",
    "shutil", "tempfile", "socket", "datetime", "glob", "threading", "subprocess", "signal",
    "gc", "sched", "logging", "yaml", "rtde_control", "rtde_receive", "rtde_io", *SIMULATOR,
)


def _modules(root: Path) -> list[Path]:
    return sorted(root.rglob("*.py"))


def _imports(text: str, package: str) -> list[tuple[int, str]]:
    """Every module name the source ``text`` of a module in ``package`` imports (also inside
    functions, and ``importlib.import_module("...")`` with a literal), with its line."""
    names: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            names.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:  # relative: resolve against the module's package
                parts = package.split(".")
                base = parts[: len(parts) - node.level + 1]
                module = ".".join([*base, module] if module else base)
            names.append((node.lineno, module))
            names.extend((node.lineno, f"{module}.{a.name}") for a in node.names)
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant)):
            names.append((node.lineno, str(node.args[0].value)))
    return names


def _imports_of(path: Path) -> list[tuple[int, str]]:
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    return _imports(path.read_text(), package)


def _matches(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def test_the_checks_can_fail() -> None:
    """A module importing the simulator, the clock and (in a function) os is caught."""
    text = ("import time\nfrom ur_surface_sim.world import World\nfrom .drivers import base\n"
            "\ndef f():\n    import os\n")
    names = [name for _, name in _imports(text, "ur_surface")]
    assert any(_matches(n, SIMULATOR) for n in names)
    assert {"time", "os", "ur_surface.drivers"} <= set(names)
    assert all(_matches(n, FORBIDDEN_IN_PURE) for n in ("time", "os", "ur_surface.drivers.base"))


@pytest.mark.parametrize("path", _modules(PACKAGE), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_only_the_commands_import_the_simulator(path: Path) -> None:
    if path.relative_to(PACKAGE).parts[0] in SIM_USERS:
        return
    bad = [f"line {n}: {name}" for n, name in _imports_of(path) if _matches(name, SIMULATOR)]
    assert not bad, f"{path.relative_to(PACKAGE.parent)} imports the simulator: {bad}"


def _pure_modules() -> list[Path]:
    out: list[Path] = []
    for name in PURE:
        p = PACKAGE / name
        out.extend(_modules(p) if p.is_dir() else [p])
    return out


@pytest.mark.parametrize("path", _pure_modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_pure_maths_imports_no_driver_file_or_clock(path: Path) -> None:
    bad = [f"line {n}: {name}" for n, name in _imports_of(path)
           if _matches(name, FORBIDDEN_IN_PURE)]
    assert not bad, f"{path.relative_to(PACKAGE.parent)} imports {bad}"
    tree = ast.parse(path.read_text())
    opens = [n.lineno for n in ast.walk(tree)
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "open"]
    assert not opens, f"{path.name} opens files (lines {opens})"
