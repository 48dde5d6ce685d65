"""The package's layering, checked: the physics core is plain numpy/scipy, dependencies run one
way (nothing below the command line imports it), and every command is registered.

- core/ imports no ROS, Rerun, MCAP or plotting package (core/__init__.py docstring), and
  nothing of siad_sim_nodes but itself and siad_sim_nodes.errors.
- No module outside siad_sim_nodes/cli (and the package's __main__) imports
  siad_sim_nodes.cli (statically: every import statement, also those inside functions).
"""

from __future__ import annotations

import ast
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import siad_sim_nodes
import siad_sim_nodes.core as core

FORBIDDEN = ("rclpy", "rerun", "mcap", "matplotlib")
MODULES = sorted(f"siad_sim_nodes.core.{m.name}" for m in pkgutil.iter_modules(core.__path__))
PACKAGE = Path(siad_sim_nodes.__file__).parent


def test_the_core_modules_are_all_listed():
    expected = {
        "aerodynamics",
        "atmosphere",
        "damping",
        "metrics",
        "pitch",
        "planet",
        "rk45",
        "sensors",
        "simulation",
        "stepper",
        "tables",
        "trajectory",
        "validation",
        "vehicle",
    }
    assert expected <= {m.rsplit(".", 1)[1] for m in MODULES}


def test_core_imports_no_ros_rerun_mcap_or_matplotlib():
    """A fresh interpreter (nothing imported by pytest or conftest) imports every core module
    and reports which top-level packages ended up in sys.modules."""
    code = (
        "import importlib, json, sys\n"
        f"for name in {MODULES!r}:\n"
        "    importlib.import_module(name)\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    loaded = set(json.loads(done.stdout))
    assert "siad_sim_nodes" in loaded and "numpy" in loaded  # the probe really ran
    assert not loaded & set(FORBIDDEN), sorted(loaded & set(FORBIDDEN))


def imported_modules(path: Path) -> set[str]:
    """Absolute names of every module PATH imports (relative imports resolved)."""
    relative = path.relative_to(PACKAGE.parent).with_suffix("")
    package = list(relative.parts[:-1]) if relative.name != "__init__" else list(relative.parts[:-1])
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def library_files(exclude: str) -> list[Path]:
    """Every module but those of the sub-package EXCLUDE and the package's __main__ (the
    `python -m siad_sim_nodes` entry point, which is the command line)."""
    return [
        p
        for p in PACKAGE.rglob("*.py")
        if exclude not in p.relative_to(PACKAGE).parts and p != PACKAGE / "__main__.py"
    ]


def test_core_depends_on_nothing_of_the_package_but_errors():
    offending = {}
    for path in (PACKAGE / "core").rglob("*.py"):
        inside = {m for m in imported_modules(path) if m.startswith("siad_sim_nodes.")}
        bad = {m for m in inside if not m.startswith(("siad_sim_nodes.core", "siad_sim_nodes.errors"))}
        if bad:
            offending[str(path.relative_to(PACKAGE))] = sorted(bad)
    assert not offending, offending


def test_no_library_module_imports_the_command_line():
    offending = {}
    for path in library_files("cli"):
        bad = {
            m
            for m in imported_modules(path)
            if m == "siad_sim_nodes.cli" or m.startswith("siad_sim_nodes.cli.")
        }
        if bad:
            offending[str(path.relative_to(PACKAGE))] = sorted(bad)
    assert library_files("cli")  # the walk found the package
    assert not offending, offending


def test_the_package_help_lists_every_command():
    done = subprocess.run(
        [sys.executable, "-m", "siad_sim_nodes", "--help"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    for command in (
        "case",
        "validate",
        "paper",
        "run",
        "sweep",
        "bench",
        "bag",
        "play",
        "compare",
        "replay",
        "campaign",
    ):
        assert f"    {command} " in done.stdout, command
