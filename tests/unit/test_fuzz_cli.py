"""Property-based fuzzing of the command line (issue 12): every sub-command, random argv.

For any argv drawn from a command's own options (values of any magnitude and encoding, paths
that do not exist, are directories, devices, too long, hold NUL, climb out with ../, link in
a loop, or are real but damaged recordings and scenarios), unknown options and stray words:
- the exit status is 0, 1 or 2 (130 never: nothing interrupts);
- stderr holds no traceback and no internal error; on exit 2 it is exactly one line;
- the files the arguments point at are untouched.

In-process (siad_sim_nodes.cli.main) and bounded: the expensive work of each command (an
integration, the ROS graph, a campaign, a sweep, a viewer) is replaced by a stand-in that
stops the command there; reaching it means the argv was accepted. What a command checks
before its work (the arguments, the scenario, the recordings, the output paths) runs for real.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
from pathlib import Path

import pytest
from bagfactory import recorded_typestore, siad_sim, write_synthetic_run
from fuzzing import FUZZ, ODD_TEXT, number_texts, one_line_error
from helpers import ROOT
from hypothesis import given
from hypothesis import strategies as st

from siad_sim_nodes.cli import build_parser
from siad_sim_nodes.config import schema


class Reached(BaseException):
    """The command got as far as its work: its argv was accepted."""


WORK = [  # (module, attribute): the work each command starts once its input is checked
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


def leaves(parser, path=()):
    """(command words, parser) of every runnable sub-command."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
        return
    for name, child in subs[0].choices.items():
        yield from leaves(child, path + (name,))


LEAVES = dict(leaves(build_parser()))
COMMANDS = sorted(" ".join(p) for p in LEAVES)


@pytest.fixture(scope="module")
def pool(tmp_path_factory):
    """Paths an argument may name: good, damaged and hostile ones."""
    root = tmp_path_factory.mktemp("pool")
    bag = root / "run"
    write_synthetic_run(bag, recorded_typestore(), steps=60, flush_every=20)
    mcap = next(bag.glob("*.mcap"))
    truncated = root / "truncated.mcap"
    truncated.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    flipped = root / "flipped.mcap"
    data = bytearray(mcap.read_bytes())
    data[len(data) // 3] ^= 0x10
    flipped.write_bytes(bytes(data))
    (root / "empty.mcap").write_bytes(b"")
    (root / "garbage.yaml").write_bytes(b"\xff\xfe\x00garbage: [")
    (root / "tagged.yaml").write_text("seed: !!python/object/apply:os.system [true]\n")
    (root / "bomb.yaml").write_text('a: &a ["x","x"]\nb: &b [*a,*a]\nc: [*b,*b]\n')
    shutil.copy(ROOT / "scenarios" / "nominal_iso_noise.yaml", root / "scenario.yaml")
    (root / "dir").mkdir()
    loop = root / "loop"
    os.symlink(loop, loop)
    os.symlink("/dev/zero", root / "zero.mcap")
    names = [
        bag,
        mcap,
        truncated,
        flipped,
        root / "empty.mcap",
        root / "garbage.yaml",
        root / "tagged.yaml",
        root / "bomb.yaml",
        root / "scenario.yaml",
        root / "dir",
        loop,
        root / "zero.mcap",
        root / "missing",
        root / "dir" / "new-out",
        root / "missing" / "deeper" / "out.rrd",
        Path("/dev/null"),
        Path("/"),
    ]
    texts = [str(p) for p in names] + [
        "",
        "-",
        "a\x00b",
        "x" * 5000,
        "../" * 20 + "etc/passwd",
        "out/../../escape",
        str(ROOT / "scenarios" / "nominal_iso_noise.yaml"),
    ]
    return root, texts


def snapshot(root: Path) -> dict:
    """sha256 of every regular file under ROOT (the links not followed)."""
    out = {}
    for path in sorted(root.rglob("*")):
        if path.is_file() and not path.is_symlink():
            out[str(path.relative_to(root))] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def no_work():
    """The work of every command replaced by Reached (module scope: hypothesis reuses it)."""
    import importlib

    patch = pytest.MonkeyPatch()

    def stop(*_args, **_kwargs):
        raise Reached

    for module, name in WORK:
        patch.setattr(importlib.import_module(module), name, stop)
    yield
    patch.undo()


def is_numeric(action) -> bool:
    name = getattr(action.type, "__qualname__", "") or ""
    return any(word in name for word in ("float", "int", "schema_value", "port", "limit", "grid"))


def value_strategy(action, paths):
    if action.choices:
        return st.one_of(st.sampled_from(sorted(map(str, action.choices))), ODD_TEXT)
    if action.dest == "set":
        keys = st.sampled_from(schema.SCENARIO_KEYS) | st.text(max_size=8)
        return st.tuples(keys, number_texts() | ODD_TEXT).map(lambda kv: f"{kv[0]}={kv[1]}")
    if is_numeric(action):
        return number_texts()
    if action.type is None and action.nargs != 0:
        return st.one_of(st.sampled_from(paths), ODD_TEXT, st.text(max_size=8))
    return st.one_of(number_texts(), st.sampled_from(paths), ODD_TEXT)


def argv_strategy(path, parser, paths):
    """argv for one command: its own options in any order, some wrong, and stray words."""
    pieces = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        value = value_strategy(action, paths)
        if action.option_strings:
            flag = st.sampled_from(action.option_strings)
            if action.nargs == 0:
                item = flag.map(lambda f: [f])
            elif action.nargs == "?":
                item = st.tuples(flag, st.lists(value, max_size=1)).map(lambda t: [t[0], *t[1]])
            else:
                item = st.tuples(flag, value).map(list)
            pieces.append(st.lists(item, max_size=1).map(lambda x: x[0] if x else []))
        else:
            low, high = {"?": (0, 1), "+": (1, 3), "*": (0, 3)}.get(action.nargs, (1, 1))
            pieces.append(st.lists(value, min_size=low, max_size=high))
    stray = st.lists(
        st.sampled_from(["--bogus", "-x", "--json=1", "--", "-", "--out"]) | ODD_TEXT, max_size=1
    )
    pieces.append(stray)
    return st.tuples(*pieces).map(lambda parts: [*path, *(w for part in parts for w in part)])


def call(capsys, argv):
    try:
        result = siad_sim(capsys, *argv)
    except Reached:
        capsys.readouterr()
        return 0, ""
    return result.returncode, result.stderr


@pytest.mark.timeout(180)
@pytest.mark.parametrize("command", COMMANDS)
def test_any_argv_exits_cleanly(command, pool, no_work, capsys, monkeypatch, tmp_path):
    root, paths = pool
    monkeypatch.chdir(tmp_path)  # relative outputs (runs/..., *.rrd) land in a scratch folder
    before = snapshot(root)
    words = tuple(command.split())

    @FUZZ(40)
    @given(argv=argv_strategy(words, LEAVES[words], paths))
    def check(argv):
        status, err = call(capsys, argv)
        one_line_error(status, err)

    check()
    after = snapshot(root)
    for name, digest in before.items():  # untouched, or (bag repair) kept as NAME.orig[.N]
        kept = [after.get(name)] + [d for n, d in after.items() if n.startswith(name + ".orig")]
        assert digest in kept, name


@pytest.mark.timeout(120)
@FUZZ(150)
@given(
    argv=st.lists(
        st.sampled_from([*{c.split()[0] for c in COMMANDS}, "info", "repair", "graph", "--help", "-h"])
        | ODD_TEXT
        | st.text(max_size=10),
        max_size=5,
    )
)
def test_random_words_exit_cleanly(argv, no_work, capsys):
    status, err = call(capsys, argv)
    one_line_error(status, err)


@pytest.mark.parametrize("command", COMMANDS)
def test_help_of_every_command_exits_0(command, capsys):
    status, err = call(capsys, [*command.split(), "--help"])
    assert status == 0 and err == ""


def test_every_command_is_fuzzed():
    """A command added later is fuzzed too (COMMANDS comes from the parser); this guards the
    walk itself against finding nothing."""
    assert {"run", "bag info", "bag repair", "play", "compare", "replay", "campaign", "uq"} <= set(COMMANDS)


@pytest.mark.timeout(120)
@pytest.mark.parametrize(
    "argv",
    [
        [b"bag", b"info", b"\xff\xfe.mcap"],  # not UTF-8: arrives as surrogate escapes
        [b"bag", b"info", b"line\nbreak\x1b[31m"],
        [b"compare", b"a\rb", b"c"],
        [b"case", b"--siad", b"\xe9"],
    ],
)
def test_a_real_process_prints_one_line(argv):
    """The same in a real process: its stderr encoding, its argv decoding."""
    import subprocess

    from helpers import SIAD_SIM

    result = subprocess.run(
        [os.fsencode(a) for a in SIAD_SIM] + argv, capture_output=True, timeout=100, cwd=ROOT
    )
    one_line_error(result.returncode, result.stderr.decode("utf-8", "backslashreplace"))
    assert result.returncode == 2


HOSTILE_PATHS = [
    "x" * 300,
    "d/" * 3000 + "x",
    "loop",
    "loop/inside",
    "/dev/null/inside",
    "dir",
    "/proc/self/mem",
]


@pytest.mark.timeout(120)
@pytest.mark.parametrize("command", COMMANDS)
def test_every_path_argument_takes_a_hostile_path(command, pool, no_work, capsys, monkeypatch, tmp_path):
    """Each positional of each command, given a name too long, a loop of links, a path under a
    device, a folder or a file no command reads; the other positionals a good recording."""
    root, paths = pool
    monkeypatch.chdir(root)  # "loop" and "dir" are in the pool folder
    words = tuple(command.split())
    positionals = [a for a in LEAVES[words]._actions if not a.option_strings]
    for index, _ in enumerate(positionals):
        for hostile in HOSTILE_PATHS:
            argv = list(words)
            for other, _ in enumerate(positionals):
                argv.append(hostile if other == index else str(root / "run"))
            status, err = call(capsys, argv)
            one_line_error(status, err)


@pytest.mark.parametrize(
    "make_argv",
    [
        lambda bag, out: ["replay", bag, "--rrd", out],
        lambda bag, out: ["compare", bag, bag, "--rerun", out],
        lambda bag, out: ["sweep", "cmq-scale", "--values", "1", "--rerun", out],
    ],
    ids=["replay --rrd", "compare --rerun", "sweep --rerun"],
)
@pytest.mark.parametrize("kind", ["symlink to the bag", "the bag itself"])
def test_an_output_never_writes_into_an_input(make_argv, kind, no_work, capsys, tmp_path):
    """An .rrd output that is a link to the recording, or the recording's own file: refused
    (exit 2, one line), and the recording is unchanged. (A sweep has no recording as input:
    for it only the link is refused.)"""
    bag = tmp_path / "run"
    write_synthetic_run(bag, recorded_typestore(), steps=20)
    mcap = next(bag.glob("*.mcap"))
    if kind == "symlink to the bag":
        out = tmp_path / "out.rrd"
        os.symlink(mcap, out)
    else:
        out = mcap.with_suffix(".rrd")
        os.link(mcap, out)  # the same file under an .rrd name
    before = hashlib.sha256(mcap.read_bytes()).hexdigest()
    status, err = call(capsys, make_argv(bag, out))
    one_line_error(status, err)
    if kind == "symlink to the bag" or make_argv(bag, out)[0] != "sweep":
        assert status == 2, err
    assert hashlib.sha256(mcap.read_bytes()).hexdigest() == before
