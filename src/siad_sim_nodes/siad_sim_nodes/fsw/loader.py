"""Loading a flight-software plug-in by name, and fingerprinting the software under test.

A plug-in is named `builtin`, `PATH.py:Class` (an absolute path once the scenario is loaded) or
`module:Class` (importable from the Python path). `load_plugin_class` imports it and checks that
the class is a DeployLogic; `make_plugin` instantiates it with its params. Any failure -- a
missing file, a syntax error, an import error, a missing class, a constructor that rejects its
params -- is a ConfigurationError naming deploy_logic.plugin (exit status 2 before the run
starts).

`fingerprint` is the sha256 of what runs: the plug-in's file, or every .py file of its package
(sorted by path), or siad-sim's flight_software package for the built-in logic; campaign
reports name the software under test by its spec and this hash.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

from ..errors import ConfigurationError
from .protocol import DeployLogic
from .spec import BUILTIN

BUILTIN_CLASS = "siad_sim_nodes.flight_software.plugin:BuiltinDeployLogic"
_loaded: dict[str, type] = {}


def _split(spec: str) -> tuple[str, str]:
    target, _, name = spec.rpartition(":")
    return target, name


def _first_line(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _with_workspace_packages() -> None:
    """Make the packages built in ros_ws importable (a team's package next to siad_msgs), also
    when this process did not start in the ROS environment (the in-process engine)."""
    from ..graph.rosenv import install_python_paths

    for path in install_python_paths():
        if path not in sys.path:
            sys.path.append(path)


def load_plugin_class(spec: str) -> type[DeployLogic]:
    """The DeployLogic subclass SPEC names (cached per process)."""
    spec = BUILTIN_CLASS if spec == BUILTIN else spec
    if spec in _loaded:
        return _loaded[spec]
    target, name = _split(spec)
    where = f"deploy_logic.plugin={spec}"
    try:
        if target.endswith(".py"):
            path = Path(target)
            if not path.is_file():
                raise ConfigurationError(f"{where}: no such file {path}; accepted is PATH.py:Class")
            module_name = "siad_fsw_plugin_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
            loader_spec = importlib.util.spec_from_file_location(module_name, path)
            if loader_spec is None or loader_spec.loader is None:
                raise ConfigurationError(f"{where}: {path} cannot be imported as a Python module")
            module = importlib.util.module_from_spec(loader_spec)
            sys.modules[module_name] = module
            loader_spec.loader.exec_module(module)
        else:
            _with_workspace_packages()
            module = importlib.import_module(target)
    except ConfigurationError:
        raise
    except Exception as exc:  # a team's module may fail in any way while importing
        raise ConfigurationError(f"{where}: importing it failed ({_first_line(exc)})") from None
    cls = getattr(module, name, None)
    if cls is None:
        raise ConfigurationError(
            f"{where}: {target} has no {name}; accepted is the name of a DeployLogic subclass"
        )
    if not (isinstance(cls, type) and issubclass(cls, DeployLogic)):
        raise ConfigurationError(
            f"{where}: {name} is not a subclass of siad_sim_nodes.fsw.DeployLogic; accepted is a DeployLogic "
            "subclass that implements step(sample)"
        )
    if cls.step is DeployLogic.step:
        raise ConfigurationError(f"{where}: {name} does not implement step(sample)")
    _loaded[spec] = cls
    return cls


def make_plugin(spec: str, params: dict[str, Any]) -> DeployLogic:
    """An instance of the plug-in SPEC with PARAMS; a constructor's error is exit status 2."""
    cls = load_plugin_class(spec)
    try:
        return cls(dict(params))
    except ConfigurationError as exc:
        raise ConfigurationError(f"deploy_logic.params: {exc}") from None
    except Exception as exc:
        raise ConfigurationError(
            f"deploy_logic.params: the plug-in {spec} rejected its parameters ({_first_line(exc)})"
        ) from None


def fingerprint(spec: str | None, command: tuple[str, ...] | None = None) -> str:
    """sha256 of the software under test (see the module docstring); '' if nothing to hash."""
    digest = hashlib.sha256()
    files: list[Path] = []
    if spec is None:  # an external node: hash the files its command names, if any
        files = [Path(w) for w in (command or ()) if Path(w).is_file()]
    elif spec == BUILTIN:
        files = sorted((Path(__file__).parents[1] / "flight_software").glob("*.py"))
    else:
        target, _ = _split(spec)
        if target.endswith(".py"):
            files = [Path(target)]
        else:
            try:
                _with_workspace_packages()
                module = importlib.import_module(target.split(".")[0])
            except Exception:
                return ""
            origin = getattr(module, "__file__", None)
            if origin is None:
                return ""
            root = Path(origin).parent
            files = sorted(root.rglob("*.py")) if Path(origin).name == "__init__.py" else [Path(origin)]
    if not files:
        return ""
    for path in files:
        digest.update(path.name.encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()
