"""What a campaign report must name for a reviewer to sign it: the software under test, the
siad-sim version, and a sha256 of every input (the scenario file and the files it names, the
resolved scenario, the data tables the runs read).

- Software under test: the scenario's flight software (RunSpec.fsw: kind, plug-in or command,
  node) and its fingerprint, `fsw.loader.fingerprint` (the sha256 of the files that run).
- siad-sim version: `git describe --always --dirty` of the source tree the package was
  imported from, when that tree is a git checkout that tracks the package (an editable
  install); otherwise the package version, with `dirty: unknown`. `--dirty` looks at tracked
  files only. Either way also `source_sha256`, a hash of the package's Python files.
- Data tables: the packaged CSV tables the runs read (the aeroshell's static table, the SIAD's
  when there is one, the C_mq table, the large-alpha shape table with the `newtonian` static
  model) and the atmosphere table when the atmosphere is tabulated. None of those choices is
  dispersible, so the nominal run's tables are every run's.
- The resolved scenario: a sha256 of the canonical JSON of what the runs are built from (every
  resolved value, overrides applied; the flight software; the dispersions; the requirements).
  It is also the fingerprint a resumed campaign must match (campaign/journal.py).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import subprocess
from dataclasses import asdict
from pathlib import Path

PACKAGE = "siad_sim_nodes"


def file_sha256(path) -> str | None:
    """sha256 hex digest of a file's bytes, or None if it cannot be read."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    except OSError:
        return None
    return digest.hexdigest()


def canonical_sha256(data) -> str:
    """sha256 of DATA as canonical JSON (sorted keys; floats as their shortest repr)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def _git(args, cwd: Path) -> str | None:
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0", "LC_ALL": "C"}  # never write the index
    try:
        done = subprocess.run(
            ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=20, env=env, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def version_of(package_dir: Path) -> dict:
    """{version, git_describe, dirty, source} of the siad_sim_nodes package in PACKAGE_DIR:
    git describe when a git checkout tracks it, else the installed package's version."""
    from importlib import metadata

    try:
        version = metadata.version(PACKAGE)
    except metadata.PackageNotFoundError:
        version = "unknown"
    tracked = _git(["ls-files", "--error-unmatch", "__init__.py"], package_dir)
    describe = _git(["describe", "--always", "--dirty"], package_dir) if tracked else None
    if describe:
        return {
            "version": version,
            "git_describe": describe,
            "dirty": describe.endswith("-dirty"),
            "source": "git checkout",
        }
    return {"version": version, "git_describe": None, "dirty": "unknown", "source": "installed package"}


def source_sha256(package_dir: Path) -> str:
    """sha256 over every .py file of the package in PACKAGE_DIR (its path relative to the
    package, NUL, its bytes; in path order). `git describe --dirty` says only *that* a tree is
    modified; this says how, so a resumed campaign can tell an edited engine from the one that
    computed its journaled runs."""
    digest = hashlib.sha256()
    for path in sorted(p for p in package_dir.rglob("*.py") if "__pycache__" not in p.parts):
        digest.update(path.relative_to(package_dir).as_posix().encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.cache
def siad_sim_version() -> dict:
    """version_of the siad_sim_nodes that runs (module docstring) and its source_sha256; once
    per process."""
    package_dir = Path(__file__).resolve().parents[1]
    return {**version_of(package_dir), "source_sha256": source_sha256(package_dir)}


def version_text(version: dict) -> str:
    if version["git_describe"]:
        return f"{version['git_describe']} (git describe; package {version['version']})"
    return f"{version['version']} (installed package; dirty: unknown)"


def software_under_test(fsw) -> dict:
    """The flight software of RunSpec.fsw, with its fingerprint."""
    from ..fsw.loader import fingerprint

    try:
        digest = fingerprint(fsw.plugin, fsw.command) or None
    except OSError:  # a file that went away: nothing to hash
        digest = None
    return {
        "kind": fsw.kind,
        "description": fsw.describe(),
        "plugin": fsw.plugin,
        "params": dict(fsw.params) if fsw.kind == "plugin" else None,
        "command": list(fsw.command) if fsw.command is not None else None,
        "cwd": fsw.cwd,
        "node": fsw.node,
        "fingerprint_sha256": digest,
    }


def data_tables(spec) -> list[dict]:
    """[{name, path, sha256}] of the tables the run SPEC reads (module docstring)."""
    from ..core.aerodynamics import LARGE_ALPHA_TABLE_FILE
    from ..core.damping import CMQ_TABLE_FILE
    from ..core.tables import data_path
    from ..core.vehicle import SIADS, Aeroshell

    case = spec.case
    names = [Aeroshell().table_file]
    if case.siad is not None:
        names.append(SIADS[case.siad].table_file)
    names.append(CMQ_TABLE_FILE)
    if case.static_model == "newtonian":
        names.append(LARGE_ALPHA_TABLE_FILE)
    tables = [{"name": n, "path": str(data_path(n)), "sha256": file_sha256(data_path(n))} for n in names]
    if case.atmosphere_table is not None:
        path = Path(case.atmosphere_table)
        tables.append({"name": f"atmosphere: {path.name}", "path": str(path), "sha256": file_sha256(path)})
    return tables


def resolved_scenario(scenario) -> dict:
    """What the runs are built from, as plain data (the fingerprint's scenario part)."""
    return {
        "values": scenario.base.values,
        "fsw": asdict(scenario.base.fsw),
        "dispersions": asdict(scenario.dispersions),
        "requirements": asdict(scenario.requirements) if scenario.requirements is not None else None,
    }


def inputs(scenario, overrides=()) -> dict:
    """The scenario file, the files it names, the overrides and the resolved scenario's hash."""
    files = []
    if scenario.path:
        files.append({"role": "scenario", "path": str(scenario.path), "sha256": file_sha256(scenario.path)})
    for role, path in sorted(scenario.sources.items()):
        files.append({"role": role, "path": str(path), "sha256": file_sha256(path)})
    return {
        "files": files,
        "overrides": [f"{k}={json.dumps(v, default=repr)}" for k, v in overrides],
        "resolved_scenario_sha256": canonical_sha256(resolved_scenario(scenario)),
    }


def provenance(scenario, overrides=()) -> dict:
    """The report's provenance entries (summary.json keys of the same names)."""
    return {
        "software_under_test": software_under_test(scenario.base.fsw),
        "siad_sim_version": siad_sim_version(),
        "inputs": inputs(scenario, overrides),
        "data_tables": data_tables(scenario.base),
    }


def campaign_fingerprint(scenario, runs: int, engine: str) -> dict:
    """The parts a resumed campaign must share with the one it resumes, and their digest."""
    software = software_under_test(scenario.base.fsw)
    parts = {
        "scenario_sha256": canonical_sha256(resolved_scenario(scenario)),
        "seed": scenario.seed,
        "runs": runs,
        "engine": engine,
        "software_sha256": software["fingerprint_sha256"],
        "tables_sha256": canonical_sha256([t["sha256"] for t in data_tables(scenario.base)]),
        "siad_sim": siad_sim_version()["git_describe"] or siad_sim_version()["version"],
        "siad_sim_source_sha256": siad_sim_version()["source_sha256"],
    }
    return {"sha256": canonical_sha256(parts), "parts": parts}
