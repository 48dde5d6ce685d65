"""Property-based fuzzing of the one parameter schema and the scenario loader (issue 12).

What must hold, for any input:
- every schema entry refuses every value of a wrong type, NaN and infinities, 1e308, integers
  far beyond 64 bits, nested structures and strings of odd encodings, with a ConfigurationError
  of one line that names the key and says what is "accepted" (and never a Python error such as
  OverflowError or RecursionError);
- every value inside an entry's range is accepted and comes back unchanged -- also after a trip
  through YAML text (a scenario file) and through `--set KEY=VALUE`;
- a whole scenario, randomly mutated (values replaced, keys added, removed, renamed, sections
  nested deep), loads or is refused the same way; a loaded one also yields its campaign runs,
  its ROS parameters and the same run again from those parameters;
- the bounded YAML reader (yamlio) turns any bytes into a document or one such error.

Deterministic (derandomize, no example database) and bounded: few examples per property, a
pytest-timeout per test; nothing here starts a process.
"""

from __future__ import annotations

import copy
import math

import pytest
import yaml
from fuzzing import FUZZ, JUNK, ODD_TEXT, SCALARS, deep, valid_values, wrong_values
from helpers import ROOT
from hypothesis import given
from hypothesis import strategies as st

from siad_sim_nodes.config import schema
from siad_sim_nodes.config.rosparams import schema_parameters, values_from_parameters
from siad_sim_nodes.config.scenario import build_spec, parse_override, scenario_from_dict
from siad_sim_nodes.errors import ConfigurationError
from siad_sim_nodes.yamlio import load_yaml_text

SCENARIOS = ROOT / "scenarios"
KEYS = [p.key for p in schema.PARAMS]
MAX_MESSAGE = 600  # characters: a message shows a value short, never a whole input


def refused(message: str, *names: str) -> None:
    """A refusal by the policy: one line, naming one of NAMES, saying what is accepted."""
    assert "\n" not in message and "\r" not in message, repr(message)
    assert len(message) <= MAX_MESSAGE, message[:200]
    assert "accepted" in message, message
    assert any(name in message for name in names), (names, message)


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b and type(a) is type(b)


# --- one entry at a time -------------------------------------------------------------------


@pytest.mark.timeout(120)
@pytest.mark.parametrize("key", KEYS)
def test_a_wrong_value_is_refused_naming_the_key(key):
    param = schema.param(key)

    @FUZZ(30)
    @given(value=wrong_values(param))
    def check(value):
        with pytest.raises(ConfigurationError) as caught:
            param.check(value, "scenario s.yaml: ")
        refused(str(caught.value), key)

    check()


@pytest.mark.timeout(120)
@pytest.mark.parametrize("key", KEYS)
def test_a_valid_value_round_trips(key):
    """check() keeps a valid value (ints as floats for float entries), twice, and so does a
    scenario file holding it, and `--set KEY=VALUE` for a scenario key."""
    param = schema.param(key)

    @FUZZ(30)
    @given(value=valid_values(param))
    def check(value):
        expected = float(value) if param.kind == "float" and value is not None else value
        checked = param.check(value)
        if param.kind == "faults":  # windows come back complete: the defaults filled in
            assert [{k: w[k] for k in v} for w, v in zip(checked, value)] == value
        else:
            assert same(checked, expected), (checked, expected)
        assert param.check(checked) == checked
        text = yaml.safe_dump({"v": value}, width=math.inf)
        assert param.check(load_yaml_text(text, "s.yaml")["v"]) == checked
        if param.scenario and param.kind != "faults":
            literal = yaml.safe_dump(value, width=math.inf, default_flow_style=True)
            literal = literal.removesuffix("\n...\n").strip()
            got_key, got = parse_override(f"{key}={literal}")
            assert got_key == key and param.check(got) == checked

    check()


def test_integers_are_compared_exactly_at_the_bounds():
    """2**63 rounds to the same float as 2**63 - 1: a seed must still be refused there."""
    seed = schema.param("seed")
    assert seed.check(2**63 - 1) == 2**63 - 1
    for value in (2**63, 2**63 + 1, 2**64, -1):
        with pytest.raises(ConfigurationError, match="seed"):
            seed.check(value)


# --- whole scenarios -------------------------------------------------------------------------


def base_scenario() -> dict:
    data = yaml.safe_load((SCENARIOS / "nominal_iso_noise.yaml").read_text())
    data["requirements"] = yaml.safe_load(
        (SCENARIOS / "requirements" / "parachute_phoenix.yaml").read_text()
    )["requirements"]
    return data


BASE = base_scenario()


def key_paths(node, prefix=()):
    """Every key path of a nested document (dict keys and list indexes), the root first."""
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from key_paths(value, prefix + (key,))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from key_paths(value, prefix + (index,))


PATHS = sorted(list(key_paths(BASE))[1:], key=repr)
MUTATION = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(PATHS), JUNK),
    st.tuples(st.just("set"), st.sampled_from(PATHS), st.sampled_from([deep(10_000), 1e308, 10**400])),
    st.tuples(st.just("add"), st.sampled_from([()] + PATHS), st.text(max_size=8) | ODD_TEXT, JUNK),
    st.tuples(st.just("delete"), st.sampled_from(PATHS)),
    st.tuples(st.just("rename"), st.sampled_from(PATHS), st.text(max_size=8) | ODD_TEXT),
)


def mutate(data: dict, mutation) -> dict:
    op, path, *rest = mutation
    node = data
    for key in path[:-1] if op != "add" else path:
        if not isinstance(node, (dict, list)):
            return data
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return data
    if op == "add":
        if isinstance(node, dict):
            node[rest[0]] = rest[1]
        return data
    if not isinstance(node, (dict, list)):
        return data
    leaf = path[-1]
    try:
        if op == "set":
            node[leaf] = rest[0]
        elif op == "delete":
            del node[leaf]
        elif op == "rename" and isinstance(node, dict):
            node[rest[0]] = node.pop(leaf)
    except (KeyError, IndexError, TypeError):
        pass
    return data


@pytest.mark.timeout(300)
@FUZZ(150)
@given(mutations=st.lists(MUTATION, min_size=1, max_size=3))
def test_a_mutated_scenario_loads_or_is_refused_in_one_line(mutations):
    data = copy.deepcopy(BASE)
    for mutation in mutations:
        data = mutate(data, mutation)
    try:
        scenario = scenario_from_dict(data, base_dir=SCENARIOS, name="fuzz")
    except ConfigurationError as exc:
        refused(
            str(exc), *(str(m[1][0]) for m in mutations if m[1]), "scenario", "dispersions", "requirements"
        )
        return
    # accepted: everything a run needs follows from it without another error class
    spec = scenario.nominal()
    params = schema_parameters(spec.values)
    values, fsw = values_from_parameters({n: {"ros__parameters": p} for n, p in params.items()}, "params")
    values["name"], values["description"] = spec.values["name"], spec.values["description"]
    assert build_spec(values, fsw, spec.scenario_name, 0).values == spec.values
    for index in range(2):
        try:
            scenario.run(index)
        except ConfigurationError as exc:  # a drawn value: named, one line
            refused(str(exc), "dispersions")


@pytest.mark.timeout(120)
@FUZZ(60)
@given(section=st.sampled_from(sorted(BASE)), depth=st.sampled_from([33, 1000, 10_000]))
def test_deep_nesting_anywhere_is_refused(section, depth):
    data = copy.deepcopy(BASE)
    data[section] = deep(depth, {"a": 1})
    with pytest.raises(ConfigurationError) as caught:
        scenario_from_dict(data, base_dir=SCENARIOS, name="fuzz")
    refused(str(caught.value), section)


@pytest.mark.timeout(120)
@FUZZ(60)
@given(
    key=st.sampled_from(schema.DISPERSIBLE),
    spec=st.fixed_dictionaries(
        {"dist": st.sampled_from(["normal", "uniform"])},
        optional={"sigma": SCALARS, "mean": SCALARS, "min": SCALARS, "max": SCALARS},
    ),
)
def test_dispersions_of_any_magnitude_load_or_are_refused(key, spec):
    """Huge sigmas, 1e308 bounds, NaN means: refused in one line, or drawn inside the range."""
    data = copy.deepcopy(BASE)
    node = data["dispersions"] = {}
    *parents, leaf = key.split(".")
    for name in parents:
        node = node.setdefault(name, {})
    node[leaf] = spec
    try:
        scenario = scenario_from_dict(data, base_dir=SCENARIOS, name="fuzz")
    except ConfigurationError as exc:
        refused(str(exc), f"dispersions.{key}")
        return
    param = schema.param(key)
    for index in range(3):
        try:
            drawn = scenario.run(index).values[key]
        except ConfigurationError as exc:
            refused(str(exc), "dispersions")
            continue
        assert param.check(drawn) == drawn


# --- the YAML reader -------------------------------------------------------------------------

TOKENS = st.sampled_from(
    [
        "[", "]", "{", "}", ",", ": ", "- ", "\n", "  ", "&a ", "*a", "!!", "!!binary ", "!!set ",
        "!!timestamp ", "!!float ", "!!int ", "!!python/object:os.system ", "? ", "|", ">", '"', "'",
        "\\", "#", "%YAML 1.1\n", "---\n", "...\n", "a", "1", "1e308", "1.0e999", "0b1", "0x1",
        "0o7", "2001-99-99", "2001-12-14", "9" * 5000, "\t", "\x00", "\udcff", "\u202e", "\ufeff",
    ]
)  # fmt: skip


def check_yaml(data) -> None:
    try:
        load_yaml_text(data, "scenario s.yaml")
    except ConfigurationError as exc:
        message = str(exc)
        assert message.startswith("scenario s.yaml: "), message
        refused(message, "s.yaml")


@pytest.mark.timeout(120)
@FUZZ(300)
@given(tokens=st.lists(TOKENS, max_size=40))
def test_yaml_token_soup_is_a_document_or_one_line(tokens):
    check_yaml("".join(tokens))


@pytest.mark.timeout(120)
@FUZZ(200)
@given(data=st.binary(max_size=200) | st.text(max_size=200).map(lambda t: t.encode("utf-8", "surrogatepass")))
def test_yaml_random_bytes_are_a_document_or_one_line(data):
    check_yaml(data)


@pytest.mark.parametrize(
    "text, what",
    [
        ("a: &a [1]\nb: *a\n", "alias"),
        ("seed: " + "9" * 5000 + "\n", "s.yaml"),
        ("a: !!timestamp 2001-99-99\n", "s.yaml"),
        ("a: 2001-99-99\n", "s.yaml"),
        ("a: !!float x\n", "s.yaml"),
        ("a: !!python/object:os.system x\n", "s.yaml"),
        ("a: !!binary AAAA\n", "s.yaml"),
        ("atmosphere: {model: glenn}\nseed: 1\natmosphere: {model: tabulated}\n", "twice"),
        ("[" * 10_000 + "]" * 10_000, "nesting"),
        ("a:\n" + "".join("  " * i + "- \n" for i in range(1, 200)), "nesting"),
    ],
)
def test_yaml_values_python_cannot_hold_are_refused(text, what):
    with pytest.raises(ConfigurationError) as caught:
        load_yaml_text(text, "scenario s.yaml")
    refused(str(caught.value), what)


# --- CSV tables (atmosphere.table) -------------------------------------------------------------


def profile_lines() -> list[str]:
    from siad_sim_nodes.core.atmosphere import GlennMarsAtmosphere

    model = GlennMarsAtmosphere()
    rows = ["# title: fuzz profile", "altitude_m,temperature_K,pressure_Pa,density_kg_m3"]
    for h in range(0, 100_001, 10_000):
        s = model(float(h))
        rows.append(f"{h},{s.temperature!r},{s.pressure!r},{s.density!r}")
    return rows


PROFILE = profile_lines()
CELLS = st.sampled_from(
    ["", " ", "nan", "inf", "-inf", "1e999", "-1", "0", "x", '"', '"1,2"', "1,2", "9" * 5000, "0x10", "1_0"]
)
CSV_MUTATION = st.one_of(
    st.tuples(st.just("cell"), st.integers(1, len(PROFILE) - 1), st.integers(0, 3), CELLS | ODD_TEXT),
    st.tuples(st.just("drop"), st.integers(0, len(PROFILE) - 1)),
    st.tuples(st.just("swap"), st.integers(2, len(PROFILE) - 1), st.integers(2, len(PROFILE) - 1)),
    st.tuples(st.just("line"), st.integers(0, len(PROFILE)), st.text(max_size=20) | ODD_TEXT | CELLS),
)


def mutate_csv(lines: list[str], mutation) -> list[str]:
    op, *rest = mutation
    lines = list(lines)
    if op == "cell" and rest[0] < len(lines):
        cells = lines[rest[0]].split(",")
        cells[min(rest[1], len(cells) - 1)] = rest[2]
        lines[rest[0]] = ",".join(cells)
    elif op == "drop" and rest[0] < len(lines):
        del lines[rest[0]]
    elif op == "swap" and max(rest) < len(lines):
        lines[rest[0]], lines[rest[1]] = lines[rest[1]], lines[rest[0]]
    elif op == "line":
        lines.insert(rest[0], rest[1])
    return lines


@pytest.mark.timeout(120)
@FUZZ(80)
@given(
    mutations=st.lists(CSV_MUTATION, max_size=3),
    tail=st.sampled_from([b"", b"\xff\xfe", b"\x00", b"\n\n", b"1,2,3,4,5\n", b'"unclosed\n']),
)
def test_a_mutated_atmosphere_table_loads_or_is_refused_in_one_line(tmp_path_factory, mutations, tail):
    folder = tmp_path_factory.mktemp("csv")
    lines = PROFILE
    for mutation in mutations:
        lines = mutate_csv(lines, mutation)
    (folder / "profile.csv").write_bytes("\n".join(lines).encode("utf-8", "surrogatepass") + b"\n" + tail)
    data = copy.deepcopy(BASE)
    data["atmosphere"] = {"model": "tabulated", "table": "profile.csv", "density_scale": 1.0}
    try:
        scenario_from_dict(data, base_dir=folder, name="fuzz").nominal()
    except ConfigurationError as exc:
        refused(str(exc), "atmosphere")


@pytest.mark.parametrize("name", ["missing.csv", ".", "/dev/null"])
def test_an_atmosphere_table_that_is_no_file_is_refused(name, tmp_path):
    data = copy.deepcopy(BASE)
    data["atmosphere"] = {"model": "tabulated", "table": name}
    with pytest.raises(ConfigurationError) as caught:
        scenario_from_dict(data, base_dir=tmp_path, name="fuzz").nominal()
    refused(str(caught.value), "atmosphere.table")
