#!/usr/bin/env python3
"""Re-run issue 12's adversarial families against a fresh set-up; print `family | tried | clean | failed`.

    tools/env.sh .venv/bin/python tools/adversarial.py [--quick] [--json PATH] [--only FAMILY,...]
        [--keep DIR] [--seed N] [--verbose]

Families:
- cli: random argv for every sub-command (`siad-sim --help` lists them), in this process, the
  commands' work (integration, ROS graph, campaign, viewer) replaced by a stand-in;
- scenario: hostile scenario YAML (tags, alias bombs, huge numbers, NaN, non-UTF-8, deep
  nesting, keys twice), random mutations of a real scenario, dispersions, CSV profiles;
- bags: truncated, bit-flipped and zero-length copies of a bag recorded by a real `siad-sim
  run`, through `bag info --verify`, `bag repair`, `replay`, `compare`, `play` and
  `run --replay-sensors` (real processes);
- disk-full: outputs onto a 64 KiB tmpfs (skipped, with a message, where mount is refused);
- security: YAML tags that would run code, path traversal in metadata and names, symlinked
  outputs;
- concurrency: two commands at once on the same output;
- signals: SIGINT / SIGTERM / SIGKILL to a `run` (tests/signal_matrix.py, as fault_matrix.py).

Clean means: the exit status is in the documented set of that case; stderr has no traceback
and no internal error; on exit 2 exactly one line; no partial output left that the command did
not announce; the originals untouched. A measurement: exit status 0 unless --strict and a case
failed. Quick: a small sample (a few minutes); default: the full set.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import importlib
import io
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
SIAD_SIM = [sys.executable, "-m", "siad_sim_nodes.cli"]
SCENARIO = ROOT / "scenarios" / "nominal_iso_noise.yaml"
FAMILIES = ("cli", "scenario", "bags", "disk-full", "security", "concurrency", "signals")


@dataclass
class Result:
    family: str
    case: str
    clean: bool
    status: int | None
    why: str = ""


@dataclass
class Tally:
    results: list[Result] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    verbose: bool = False

    def add(self, family: str, case: str, status: int | None, problems: list[str]) -> None:
        result = Result(family, case, not problems, status, "; ".join(problems))
        self.results.append(result)
        if problems or self.verbose:
            mark = "clean " if result.clean else "FAILED"
            print(f"  {mark} {family:11} {case[:90]} -> {status} {result.why[:300]}", flush=True)


def problems_of(status, err: str, allowed, *, absent=(), originals=None, out: str = "") -> list[str]:
    """What is not clean about one command's outcome."""
    found = []
    if status is None:
        found.append(f"did not end: {err.strip()[:100]}")
    elif status not in allowed:
        found.append(f"exit {status}, documented {sorted(allowed, key=str)}")
    if "Traceback" in err or "internal error" in err or "Exception ignored" in err:
        found.append("traceback/internal error: " + err.strip().splitlines()[-1][:200])
    if status == 2:
        lines = err.splitlines()
        if len(lines) != 1 or "error:" not in err:
            found.append(f"exit 2 with {len(lines)} stderr lines: {err[:200]!r}")
    if status not in (0, None):
        for path in absent:
            if Path(path).exists() and str(path) not in err + out and Path(path).name not in err + out:
                found.append(f"partial output left unannounced: {path}")
    for path, digest in (originals or {}).items():
        if digest_of(path) != digest:
            found.append(f"original changed: {path}")
    return found


def digest_of(path) -> str | None:
    path = Path(path)
    if path.is_dir():
        h = hashlib.sha256()
        for p in sorted(path.rglob("*")):
            if p.is_file():
                h.update(p.name.encode() + hashlib.sha256(p.read_bytes()).digest())
        return h.hexdigest()
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


def run_process(argv, timeout=180.0, cwd=None, env=None):
    """(status, stdout, stderr) of `siad-sim ARGV` in a real process; status None if it hung."""
    try:
        done = subprocess.run(
            SIAD_SIM + [os.fsencode(a) if isinstance(a, bytes) else str(a) for a in argv],
            capture_output=True,
            timeout=timeout,
            cwd=cwd or ROOT,
            env=env,
        )
    except subprocess.TimeoutExpired:
        return None, "", f"hung for {timeout:g} s"
    return (
        done.returncode,
        done.stdout.decode("utf-8", "backslashreplace"),
        done.stderr.decode("utf-8", "backslashreplace"),
    )


# --- in process: cli and scenario families --------------------------------------------------------


class Reached(BaseException):
    """The command got as far as its work: its input was accepted."""


WORK = [
    ("siad_sim_nodes.core", "run_case"),
    ("siad_sim_nodes.core.validation", "solve_numerically"),
    ("siad_sim_nodes.paper.figures", "regenerate"),
    ("siad_sim_nodes.graph.rosenv", "ensure_ros_environment"),
    ("siad_sim_nodes.batch.sweep", "run_sweep"),
    ("siad_sim_nodes.batch.engine", "run_batch"),
    ("siad_sim_nodes.graph.bench", "bench_graph"),
    ("siad_sim_nodes.campaign", "run_campaign"),
    ("siad_sim_nodes.uq", "run_uq"),
    ("siad_sim_nodes.fsw.check", "check"),
    ("siad_sim_nodes.visualization.replay", "replay_bags"),
    ("siad_sim_nodes.recording.play", "play"),
]


@contextlib.contextmanager
def no_work():
    saved = []

    def stop(*_args, **_kwargs):
        raise Reached

    for module, name in WORK:
        target = importlib.import_module(module)
        saved.append((target, name, getattr(target, name)))
        setattr(target, name, stop)
    try:
        yield
    finally:
        for target, name, original in saved:
            setattr(target, name, original)


def in_process(argv) -> tuple[int, str, str]:
    from siad_sim_nodes.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main([str(a) for a in argv])
        except Reached:
            status = 0
        except SystemExit as exc:
            status = exc.code if isinstance(exc.code, int) else 2
        except BaseException as exc:  # noqa: BLE001 (what escapes main is the finding)
            status = -1
            err.write(f"Traceback: {type(exc).__name__}: {exc}\n")
    return status, out.getvalue(), err.getvalue()


ODD = [
    "",
    " ",
    "line\nbreak",
    "\x1b[31m",
    "\udcff",
    "\u202eevil",
    "é",
    "9" * 5000,
    "x" * 5000,
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e999",
    "-1",
    "0",
    "1",
    "0.5",
    "2147483648",
    str(2**64),
    "-0",
    "--",
    "-",
    "../" * 12 + "etc/passwd",
    "/dev/null",
    "/dev/zero",
    "/",
    "!!python/object:os.system",
    "{a: [1]}",
]


def leaves(parser, path=()):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
        return
    for name, child in subs[0].choices.items():
        yield from leaves(child, path + (name,))


def random_argv(rng: random.Random, path, parser, paths: list[str]) -> list[str]:
    from siad_sim_nodes.config import schema

    def value(action):
        pool = ODD + paths
        if action.choices:
            pool = [str(c) for c in action.choices] * 3 + ODD
        if action.dest == "set":
            return f"{rng.choice(schema.SCENARIO_KEYS)}={rng.choice(ODD)}"
        return rng.choice(pool)

    argv = list(path)
    actions = [a for a in parser._actions if not isinstance(a, argparse._HelpAction)]
    rng.shuffle(actions)
    for action in actions:
        if action.option_strings:
            if rng.random() < 0.6:
                continue
            argv.append(rng.choice(action.option_strings))
            if action.nargs != 0 and not (action.nargs == "?" and rng.random() < 0.5):
                argv.append(value(action))
        else:
            count = {"?": rng.randint(0, 1), "+": rng.randint(1, 2), "*": rng.randint(0, 2)}.get(
                action.nargs, 1
            )
            argv += [value(action) for _ in range(count)]
    if rng.random() < 0.2:
        argv.insert(rng.randint(len(path), len(argv)), rng.choice(["--bogus", "-x", "--json=1"] + ODD))
    return argv


def family_cli(tally: Tally, work: Path, bag: Path, quick: bool, rng: random.Random) -> None:
    from siad_sim_nodes.cli import build_parser

    paths = [str(bag), str(next(bag.glob("*.mcap"))), str(SCENARIO), str(work / "missing"), str(work)]
    originals = {p: digest_of(p) for p in (bag, SCENARIO)}
    scratch = work / "cli-cwd"
    scratch.mkdir()
    here = os.getcwd()
    os.chdir(scratch)
    try:
        with no_work():
            for path, parser in leaves(build_parser()):
                for _ in range(6 if quick else 60):
                    argv = random_argv(rng, path, parser, paths)
                    status, out, err = in_process(argv)
                    tally.add("cli", " ".join(map(repr, argv)), status, problems_of(status, err, {0, 1, 2}))
    finally:
        os.chdir(here)
    left = problems_of(0, "", {0}, originals=originals)
    tally.add("cli", "originals after the argv fuzz", 0, left)


HOSTILE_YAML = {
    "python tag": b"seed: !!python/object/apply:os.system ['true']\n",
    "binary tag": b"name: !!binary AAAA\n",
    "local tag": b"seed: !mine 3\n",
    "alias bomb": b'a: &a ["x","x","x"]\nb: &b [*a,*a,*a]\nc: &c [*b,*b,*b]\nd: [*c,*c,*c]\n',
    "huge integer": b"seed: " + b"9" * 5000 + b"\n",
    "huge float": b"initial: {mach: 1e999}\n",
    "nan": b"initial: {mach: .nan}\n",
    "inf": b"atmosphere: {density_scale: .inf}\n",
    "not UTF-8": b"name: \xff\xfe\n",
    "UTF-16": "seed: 3\n".encode("utf-16"),
    "NUL": b"seed: 3\x00\n",
    "deep nesting": b"initial: " + b"[" * 5000 + b"]" * 5000 + b"\n",
    "key twice": b"seed: 1\nseed: 2\n",
    "unknown key": b"sede: 1\n",
    "wrong type": b"initial: {mach: fast}\n",
    "a list": b"- 1\n- 2\n",
    "empty": b"",
    "impossible date": b"name: 2001-99-99\n",
    "dispersion sigma 1e308": b"dispersions: {damping: {scale: {dist: normal, sigma: 1e308}}}\n",
    "dispersion inverted bounds": b"dispersions: {damping: {scale: {dist: uniform, min: 2, max: 1}}}\n",
    "dispersion nan mean": (
        b"dispersions: {atmosphere: {density_scale: {dist: normal, sigma: 1, mean: .nan}}}\n"
    ),
    "csv profile not UTF-8": b"atmosphere: {model: tabulated, table: bad.csv}\n",
    "csv profile missing": b"atmosphere: {model: tabulated, table: nowhere.csv}\n",
    "csv profile a folder": b"atmosphere: {model: tabulated, table: .}\n",
}
BAD_CSV = b'altitude_m,temperature_K,pressure_Pa,density_kg_m3\n0,200,600,0.01\n\xff\x00,"\n'


def mutated_scenario(rng: random.Random) -> bytes:
    import yaml

    data = yaml.safe_load(SCENARIO.read_text())
    junk = [None, True, -1, 0, 1e308, -1e308, float("nan"), 2**70, "x", "", [1, 2], {"a": 1}, [[[[]]]]]
    for _ in range(rng.randint(1, 3)):
        node = data
        while isinstance(node, dict) and node and rng.random() < 0.7:
            key = rng.choice(sorted(node, key=str))
            if not isinstance(node[key], dict):
                break
            node = node[key]
        if not isinstance(node, dict) or not node:
            continue
        key = rng.choice(sorted(node, key=str))
        op = rng.random()
        if op < 0.6:
            node[key] = rng.choice(junk)
        elif op < 0.8:
            del node[key]
        else:
            node[rng.choice(["zz", "seedx", "\u202e", "1"])] = rng.choice(junk)
    return yaml.safe_dump(data, allow_unicode=True).encode("utf-8", "surrogatepass")


def family_scenario(tally: Tally, work: Path, quick: bool, rng: random.Random) -> None:
    import yaml

    folder = work / "scenarios"
    folder.mkdir()
    (folder / "bad.csv").write_bytes(BAD_CSV)
    base = SCENARIO.read_bytes()
    cases = {}
    for name, text in HOSTILE_YAML.items():
        cases[name + " (alone)"] = text
        if not text.startswith(b"-"):
            cases[name + " (in a scenario)"] = base + b"\n" + text
    for index in range(15 if quick else 200):
        cases[f"random mutation {index}"] = mutated_scenario(rng)
    with no_work():
        for name, text in cases.items():
            path = folder / f"case-{len(text)}.yaml"
            path.write_bytes(text)
            for argv in (["run", path], ["campaign", path, "--runs", "2"]):
                status, out, err = in_process(argv)
                found = problems_of(status, err, {0, 2})
                try:
                    doc = yaml.safe_load(text) if status == 0 else None
                except Exception:  # noqa: BLE001
                    doc = "unloadable"
                if status == 0 and name.endswith("(alone)") and doc == "unloadable":
                    found.append("accepted a document PyYAML cannot even load safely")
                tally.add("scenario", f"{argv[0]}: {name}", status, found)
            path.unlink()


# --- real processes: bags, disk full, security, concurrency, signals ---------------------------------


def damaged_copies(bag: Path, folder: Path, quick: bool, rng: random.Random) -> dict[str, Path]:
    mcap = next(bag.glob("*.mcap"))
    size = mcap.stat().st_size
    variants: dict[str, bytes | None] = {
        "truncated 50%": mcap.read_bytes()[: size // 2],
        "zero-length": b"",
        "bit flip": None,
    }
    if not quick:
        variants.update(
            {"truncated 99%": mcap.read_bytes()[: size * 99 // 100], "header only": b"\x89MCAP0\r\n"}
        )
        variants.update({f"bit flip {i}": None for i in range(2, 5)})
        variants["metadata garbled"] = mcap.read_bytes()
    out = {}
    for name, data in variants.items():
        copy = folder / name.replace(" ", "-").replace("%", "pct")
        shutil.copytree(bag, copy)
        target = copy / mcap.name
        if data is None:
            raw = bytearray(mcap.read_bytes())
            raw[rng.randrange(64, size - 64)] ^= 1 << rng.randrange(8)
            data = bytes(raw)
        target.write_bytes(data)
        if name == "metadata garbled":
            (copy / "metadata.yaml").write_bytes(b"rosbag2_bagfile_information: [\xff\n")
        out[name] = copy
    return out


def family_bags(tally: Tally, work: Path, run_dir: Path, quick: bool, rng: random.Random) -> None:
    bag = run_dir / "bag"
    originals = {bag: digest_of(bag)}
    copies = damaged_copies(bag, work / "damaged", quick, rng)
    for name, copy in copies.items():
        rrd = work / f"replay-{copy.name}.rrd"
        out = work / f"replayed-{copy.name}"
        cases = [
            (["bag", "info", copy, "--verify"], {2}, []),
            (["replay", copy, "--rrd", rrd], {0, 2}, [rrd]),
            (["compare", bag, copy], {0, 1, 2}, []),
            (["play", copy, "--wait", "0"], {2}, []),
            (["run", "--replay-sensors", copy, "--out", out, "--no-rrd"], {2}, [out]),
        ]
        for argv, allowed, absent in cases:
            status, stdout, err = run_process(argv)
            tally.add(
                "bags",
                f"{argv[0]} {argv[1] if argv[0] == 'bag' else ''} ({name})",
                status,
                problems_of(status, err, allowed, absent=absent, originals=originals, out=stdout),
            )
        status, stdout, err = run_process(["bag", "repair", copy])
        found = problems_of(status, err, {0, 2}, originals=originals)
        if status == 0:
            after, _, again = run_process(["bag", "info", copy, "--verify"])
            if after != 0:
                found.append(f"repaired bag does not verify: {again.strip()[:160]}")
        tally.add("bags", f"bag repair ({name})", status, found)


@contextlib.contextmanager
def tmpfs(folder: Path, size: str = "64k"):
    folder.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True
    )
    if done.returncode != 0:
        yield f"mount -t tmpfs refused: {done.stderr.decode(errors='replace').strip() or done.returncode}"
        return
    try:
        yield None
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def family_disk_full(tally: Tally, work: Path, run_dir: Path, quick: bool) -> None:
    bag = run_dir / "bag"
    full = work / "full"
    with tmpfs(full) as refused:
        if refused:
            tally.skipped["disk-full"] = refused
            print(f"  disk-full skipped: {refused}", flush=True)
            return
        originals = {bag: digest_of(bag)}
        cases = [
            ("replay onto a full disk", ["replay", bag, "--rrd", full / "a.rrd"], {1, 2}, [full / "a.rrd"]),
            (
                "compare --rerun onto a full disk",
                ["compare", bag, bag, "--rerun", full / "c.rrd"],
                {1, 2},
                [full / "c.rrd"],
            ),
            ("run onto a full disk", ["run", "--out", full / "run"], {1, 2}, []),
            (
                # 501 rows of about 150 bytes: more than the 64 KiB disk holds (two rows fit)
                "sweep onto a full disk",
                ["sweep", "cmq-scale", "--values", "0:1:0.002", "--out", full / "sweep", "--no-progress"],
                {1, 2},
                [],
            ),
        ]
        if quick:
            cases = cases[:3]
        for name, argv, allowed, absent in cases:
            # bounded: a normal replay of this bag takes seconds, a run about 15 s
            status, out, err = run_process(argv, timeout=120)
            found = problems_of(status, err, allowed, absent=absent, originals=originals, out=out)
            if status == 1 and len(err.strip().splitlines()) > 3:
                found.append(f"exit 1 with {len(err.strip().splitlines())} stderr lines")
            tally.add("disk-full", name, status, found)
            for entry in full.iterdir():  # the next case starts from an empty disk
                shutil.rmtree(entry) if entry.is_dir() else entry.unlink()


def family_security(tally: Tally, work: Path, run_dir: Path) -> None:
    bag = run_dir / "bag"
    folder = work / "security"
    folder.mkdir()
    mark = folder / "PWNED"
    evil = folder / "evil.yaml"
    evil.write_text(f"seed: !!python/object/apply:os.system ['touch {mark}']\n")
    status, out, err = run_process(["run", evil, "--out", folder / "r1"])
    found = problems_of(status, err, {2}, absent=[folder / "r1"])
    if mark.exists():
        found.append("a YAML tag ran code")
    tally.add("security", "run: scenario with !!python/object/apply", status, found)
    status, out, err = run_process(["campaign", evil, "--runs", "1", "--out", folder / "c1"])
    found = problems_of(status, err, {2}, absent=[folder / "c1"])
    if mark.exists():
        found.append("a YAML tag ran code")
    tally.add("security", "campaign: scenario with !!python/object/apply", status, found)

    # a bag whose metadata names a file outside its folder: nothing read or written there
    outside = folder / "outside.mcap"
    outside.write_bytes(b"not an mcap")
    sneaky = folder / "sneaky"
    shutil.copytree(bag, sneaky)
    meta = (sneaky / "metadata.yaml").read_text()
    (sneaky / "metadata.yaml").write_text(meta.replace("bag_0.mcap", "../outside.mcap"))
    originals = {outside: digest_of(outside), bag: digest_of(bag)}
    for argv, allowed in ((["bag", "info", sneaky, "--verify"], {0, 2}), (["bag", "repair", sneaky], {0, 2})):
        status, out, err = run_process(argv)
        found = problems_of(status, err, allowed, originals=originals)
        if any(p.name.startswith("outside.mcap.") for p in folder.iterdir()):
            found.append("wrote next to a file outside the bag folder")
        tally.add("security", f"{' '.join(argv[:2])}: metadata names ../outside.mcap", status, found)

    # an output path that is a symlink to an original: the original is never written through
    link = folder / "link.rrd"
    os.symlink(next(bag.glob("*.mcap")), link)
    status, out, err = run_process(["replay", bag, "--rrd", link])
    tally.add(
        "security",
        "replay --rrd a symlink to the bag",
        status,
        problems_of(status, err, {0, 2}, originals=originals),
    )
    # a scenario named with ../: the default campaign folder stays under the working folder
    cwd = folder / "cwd"
    cwd.mkdir()
    named = cwd / "..%2F..%2Fescape.yaml"
    named.write_text(SCENARIO.read_text().replace("name:", "name: ../../escape #", 1))
    before = set(os.listdir(folder))
    status, out, err = run_process(["campaign", named, "--runs", "1", "--no-progress"], cwd=cwd, timeout=300)
    found = problems_of(status, err, {0, 1, 2})
    if set(os.listdir(folder)) - before or (work / "escape").exists():
        found.append("wrote outside the working folder")
    tally.add("security", "campaign: scenario name with ../ (default out folder)", status, found)


def family_concurrency(tally: Tally, work: Path, run_dir: Path, quick: bool) -> None:
    from siad_sim_nodes.recording import open_bag

    bag = run_dir / "bag"
    same = work / "same-run"
    procs = [
        subprocess.Popen(
            SIAD_SIM + ["run", "--out", str(same), "--no-rrd"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=ROOT,
        )
        for _ in range(2)
    ]
    outcomes = [(p.wait(timeout=300), p.stderr.read().decode("utf-8", "backslashreplace")) for p in procs]
    for index, (status, err) in enumerate(outcomes):
        tally.add(
            "concurrency", f"two runs, one --out: run {index + 1}", status, problems_of(status, err, {0, 2})
        )
    found = []
    if sorted(s for s, _ in outcomes) not in ([0, 2], [0, 0]):
        found.append(f"exits {[s for s, _ in outcomes]}: accepted are one run and one refusal")
    try:
        open_bag(same / "bag", verify=True)
    except Exception as exc:  # noqa: BLE001
        found.append(f"the bag does not verify: {exc}")
    tally.add("concurrency", "two runs, one --out: the bag left", 0 if not found else 1, found)
    if quick:
        return
    rrd = work / "same.rrd"
    procs = [
        subprocess.Popen(
            SIAD_SIM + ["replay", str(bag), "--rrd", str(rrd)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=ROOT,
        )
        for _ in range(2)
    ]
    for index, p in enumerate(procs):
        status = p.wait(timeout=300)
        err = p.stderr.read().decode("utf-8", "backslashreplace")
        tally.add(
            "concurrency",
            f"two replays, one --rrd: replay {index + 1}",
            status,
            problems_of(status, err, {0, 2}),
        )
    copy = work / "repair-twice"
    shutil.copytree(bag, copy)
    raw = bytearray((copy / "bag_0.mcap").read_bytes())
    (copy / "bag_0.mcap").write_bytes(bytes(raw[: len(raw) // 2]))
    procs = [
        subprocess.Popen(
            SIAD_SIM + ["bag", "repair", str(copy)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT
        )
        for _ in range(2)
    ]
    for index, p in enumerate(procs):
        status = p.wait(timeout=300)
        err = p.stderr.read().decode("utf-8", "backslashreplace")
        tally.add(
            "concurrency",
            f"two bag repairs of one bag: repair {index + 1}",
            status,
            problems_of(status, err, {0, 2}),
        )
    status, _, err = run_process(["bag", "info", copy, "--verify"])
    tally.add(
        "concurrency",
        "two bag repairs of one bag: the bag left verifies",
        status,
        problems_of(status, err, {0}),
    )


def family_signals(tally: Tally, work: Path, quick: bool) -> None:
    from signal_matrix import run_cell

    if quick:
        cells = [
            ("parent", "SIGINT", "lockstep"),
            ("parent", "SIGTERM", "start"),
            ("sim", "SIGKILL", "lockstep"),
        ]
    else:
        cells = [
            (process, signame, phase)
            for phase in ("start", "lockstep", "shutdown")
            for process in ("parent", "sim", "deploy_logic", "recorder")
            for signame in ("SIGKILL", "SIGTERM", "SIGINT")
        ]
    for process, signame, phase in cells:
        out = work / f"signal-{phase}-{process}-{signame}"
        o = run_cell(process, signame, phase, out)
        found = problems_of(o.exit_status, o.stderr, {0, 1, 2, 130, 143, -9, -15, 137})
        if o.exit_status is None:
            found.append("did not end within the deadline")
        if o.orphans:
            found.append(f"orphans {o.orphans}")
        if not o.lock_free:
            found.append("domain lock held")
        if o.bag not in ("readable", "repaired", "no bag"):
            found.append(o.bag[:200])
        tally.add("signals", f"{signame} to {process} at {phase}", o.exit_status, found)


def record_run(work: Path) -> Path:
    """A real recording: `siad-sim run` (the ROS graph), else a synthetic one (bagfactory)."""
    out = work / "recorded"
    status, _, err = run_process(["run", "--out", out, "--no-rrd", "--json"], timeout=300)
    if status == 0 and (out / "bag").is_dir():
        return out
    print(f"  `siad-sim run` failed ({status}: {err.strip()[-200:]}); using a synthetic bag", flush=True)
    from bagfactory import recorded_typestore, write_synthetic_run

    out = work / "synthetic"  # the failed run may have left its own bag in `recorded`
    out.mkdir()
    write_synthetic_run(out / "bag", recorded_typestore(), steps=200, flush_every=50)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small sample (minutes)")
    parser.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    parser.add_argument("--only", help="comma-separated families: " + ",".join(FAMILIES))
    parser.add_argument("--keep", metavar="DIR", help="work in DIR (kept) instead of a temporary folder")
    parser.add_argument("--seed", type=int, default=12, help="seed of the random cases (default 12)")
    parser.add_argument("--verbose", action="store_true", help="print every case, not only failed ones")
    parser.add_argument("--strict", action="store_true", help="exit 1 if any case failed")
    args = parser.parse_args()
    only = args.only.split(",") if args.only else list(FAMILIES)
    unknown = set(only) - set(FAMILIES)
    if unknown:
        parser.error(f"--only {','.join(sorted(unknown))}: accepted are {', '.join(FAMILIES)}")
    rng = random.Random(args.seed)
    tally = Tally(verbose=args.verbose)
    started = time.monotonic()
    with contextlib.ExitStack() as stack:
        work = (
            Path(args.keep)
            if args.keep
            else Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="siad-adv-")))
        )
        work.mkdir(parents=True, exist_ok=True)
        need_run = {"cli", "bags", "disk-full", "security", "concurrency"} & set(only)
        run_dir = record_run(work) if need_run else None
        for family in only:
            print(f"{family} ...", flush=True)
            if family == "cli":
                family_cli(tally, work, run_dir / "bag", args.quick, rng)
            elif family == "scenario":
                family_scenario(tally, work, args.quick, rng)
            elif family == "bags":
                family_bags(tally, work, run_dir, args.quick, rng)
            elif family == "disk-full":
                family_disk_full(tally, work, run_dir, args.quick)
            elif family == "security":
                family_security(tally, work, run_dir)
            elif family == "concurrency":
                family_concurrency(tally, work, run_dir, args.quick)
            elif family == "signals":
                family_signals(tally, work, args.quick)
    rows = []
    for family in only:
        mine = [r for r in tally.results if r.family == family]
        rows.append(
            {
                "family": family,
                "tried": len(mine),
                "clean": sum(r.clean for r in mine),
                "failed": sum(not r.clean for r in mine),
                "skipped": tally.skipped.get(family),
            }
        )
    print(f"\n{'family':12} | {'tried':>5} | {'clean':>5} | {'failed':>6}")
    print(f"{'-' * 12}-+-{'-' * 5}-+-{'-' * 5}-+-{'-' * 6}")
    for row in rows:
        note = f"  (skipped: {row['skipped']})" if row["skipped"] else ""
        print(f"{row['family']:12} | {row['tried']:5} | {row['clean']:5} | {row['failed']:6}{note}")
    mode = "quick" if args.quick else "full"
    totals = [sum(r[k] for r in rows) for k in ("tried", "clean", "failed")]
    print(
        f"{'total':12} | {totals[0]:5} | {totals[1]:5} | {totals[2]:6}   "
        f"({time.monotonic() - started:.0f} s, {mode}, seed {args.seed})"
    )
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "mode": "quick" if args.quick else "full",
                    "seed": args.seed,
                    "seconds": round(time.monotonic() - started, 1),
                    "families": rows,
                    "failed": [asdict(r) for r in tally.results if not r.clean],
                    "cases": [asdict(r) for r in tally.results],
                },
                indent=1,
            )
        )
    return 1 if args.strict and any(not r.clean for r in tally.results) else 0


if __name__ == "__main__":
    sys.exit(main())
