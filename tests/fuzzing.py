"""Test helper: hypothesis strategies for the fuzz suite (tests/unit/test_fuzz_*.py).

- `FUZZ(n)`: deterministic settings (derandomize, no example database, no deadline: the
  pytest-timeout of each test bounds its time, and a test never times anything);
- `JUNK`: any YAML-representable value, nested a little: wrong types, NaN and infinities,
  1e308, integers far beyond 64 bits, strings of odd encodings (control characters, NUL,
  lone surrogates, right-to-left marks, astral characters, newlines);
- `wrong_values(param)` / `valid_values(param)`: values a schema entry must refuse / accept;
- `number_texts()`: numbers of any magnitude as command-line text, and near-numbers;
- `one_line_error(text)`: the checks of the policy on a command's stderr.
"""

from __future__ import annotations

import math

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st


def FUZZ(examples: int) -> settings:
    """Deterministic examples (the same in every run: CI cannot flake), bounded in number."""
    return settings(
        max_examples=examples,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


ODD_TEXT = st.sampled_from(
    [
        "",
        " ",
        "\x00",
        "a\x00b",
        "line\nbreak",
        "cr\rreturn",
        "\x1b[31mred\x1b[0m",
        "\udcff",  # a lone surrogate (what a Latin-1 byte decodes to with surrogateescape)
        "\ud800x",
        "\u202eevil\u202c",  # right-to-left override
        "\ufeffbom",
        "ÿþ",
        "é" * 3,
        "𝔘𝔫𝔦𝔠𝔬𝔡𝔢",
        "١٢٣",  # Arabic-Indic digits: int() accepts them
        "1_000",
        "0x10",
        "1e308",
        "-1e308",
        "nan",
        "inf",
        "9" * 5000,  # beyond Python's int-string conversion limit
        "x" * 5000,
        "*alias",
        "&anchor",
        "!!python/object:os.system",
        "{a: [1, 2]}",
        "../../../../etc/passwd",
        "/dev/zero",
    ]
)
HUGE_INTS = st.one_of(
    st.integers(min_value=2**63, max_value=2**70),
    st.integers(max_value=-(2**63), min_value=-(2**70)),
    st.sampled_from([2**64, 2**1023, 2**1024, 10**400, -(10**400), 10**4000]),
)
SPECIAL_FLOATS = st.sampled_from(
    [math.nan, math.inf, -math.inf, 1e308, -1e308, 1.7976931348623157e308, 5e-324, -0.0]
)
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    HUGE_INTS,
    st.floats(allow_nan=True, allow_infinity=True),
    SPECIAL_FLOATS,
    st.text(max_size=12),
    ODD_TEXT,
)
JUNK = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6) | ODD_TEXT, inner, max_size=3)
    ),
    max_leaves=8,
)


def deep(depth: int, leaf=0):
    """A list nested DEPTH deep."""
    value = leaf
    for _ in range(depth):
        value = [value]
    return value


def outside_numbers(param) -> st.SearchStrategy:
    """Finite numbers outside PARAM's accepted range (compared exactly, as Python does)."""
    low, high = param.low, param.high
    parts = []
    if low is not None:
        below = st.floats(max_value=float(low), allow_nan=False, allow_infinity=False)
        parts.append(below.filter(lambda x: x < low or (param.low_open and x == low)))
        if param.kind == "int":
            parts.append(st.integers(max_value=int(low) - (0 if param.low_open else 1)))
    if high is not None:
        above = st.floats(min_value=float(high), allow_nan=False, allow_infinity=False)
        parts.append(above.filter(lambda x: x > high or (param.high_open and x == high)))
        if param.kind == "int":
            parts.append(st.integers(min_value=int(high) + (0 if param.high_open else 1)))
    return st.one_of(*parts)


def wrong_values(param) -> st.SearchStrategy:
    """Values PARAM must refuse: wrong types, non-finite, out of range, too large, nested."""
    kind = param.kind
    containers = st.one_of(
        st.lists(SCALARS, max_size=3),
        st.dictionaries(st.text(max_size=4), SCALARS, max_size=3),
        st.just(deep(10_000)),
    )
    if kind in ("float", "int"):
        parts = [
            outside_numbers(param),
            st.sampled_from([math.nan, math.inf, -math.inf]),
            HUGE_INTS,
            st.booleans(),
            st.text(max_size=12),
            ODD_TEXT,
            containers,
        ]
        if param.high is None or param.high < 1e308:
            parts.append(st.just(1e308))
        if param.low is None or param.low > -1e308:
            parts.append(st.just(-1e308))
        if kind == "int":
            inside = st.floats(
                min_value=float(param.low), max_value=float(param.high), allow_nan=False, allow_infinity=False
            )
            parts.append(inside.filter(lambda x: not float(x).is_integer()))
    elif kind == "bool":
        parts = [st.integers(), st.floats(), st.text(max_size=8), ODD_TEXT, containers]
    elif kind == "choice":
        accepted = set(param.choices)
        if param.key == "siad.type":
            accepted |= {"iso", "tc"}
        parts = [
            st.text(max_size=12).filter(lambda s: s not in accepted),
            ODD_TEXT,
            st.integers(),
            st.floats(),
            st.booleans(),
            containers,
        ]
    elif kind in ("str", "path"):
        parts = [
            st.integers(),
            st.floats(),
            st.booleans(),
            containers,
            st.sampled_from(["a\x00b", "\x00", "x" * 4097]),
        ]
        if kind == "path":
            parts.append(st.just(""))
    elif kind == "faults":
        fault_value = st.fixed_dictionaries(
            {"kind": st.sampled_from(["dropout", "frozen", "bias_step"]), "channel": st.just("mach")},
            optional={"start_s": JUNK, "end_s": JUNK, "bias": JUNK, "junk": JUNK},
        )
        parts = [
            st.integers(),
            st.text(max_size=8),
            st.dictionaries(st.text(max_size=4), SCALARS, max_size=2),
            st.lists(st.none() | st.integers() | st.text(max_size=4), min_size=1, max_size=3),
            st.just([{"kind": "dropout", "channel": "mach", "start_s": 1.0}] * 65),
            st.lists(fault_value, min_size=1, max_size=2).filter(_faults_are_bad),
        ]
    else:
        raise AssertionError(f"no strategy for kind {kind}")
    if not param.nullable and kind != "faults":
        parts.append(st.none())
    return st.one_of(*parts)


def _faults_are_bad(faults) -> bool:
    from siad_sim_nodes.config.schema import check_faults
    from siad_sim_nodes.errors import ConfigurationError

    try:
        check_faults(faults, "k")
    except ConfigurationError:
        return True
    return False


def valid_values(param) -> st.SearchStrategy:
    """Values PARAM must accept (and give back unchanged, ints as floats for float entries)."""
    kind = param.kind
    if kind == "float":
        low = param.low if param.low is not None else -1e300
        high = param.high if param.high is not None else 1e300
        parts = [
            st.floats(
                min_value=low,
                max_value=high,
                exclude_min=param.low_open,
                exclude_max=param.high_open,
                allow_nan=False,
            ),
            st.sampled_from(sorted({x for x in (low, high, param.default) if x is not None})).filter(
                param._in_range
            ),
        ]
        if math.ceil(low) <= math.floor(high):
            parts.append(
                st.integers(min_value=math.ceil(low), max_value=math.floor(high)).filter(param._in_range)
            )
    elif kind == "int":
        parts = [st.integers(min_value=int(param.low), max_value=int(param.high))]
    elif kind == "bool":
        parts = [st.booleans()]
    elif kind == "choice":
        parts = [st.sampled_from(param.choices)]
    elif kind in ("str", "path"):
        parts = [st.text(min_size=1 if kind == "path" else 0, max_size=40).filter(lambda s: "\x00" not in s)]
    elif kind == "faults":
        window = st.fixed_dictionaries(
            {
                "kind": st.sampled_from(["dropout", "frozen", "bias_step"]),
                "channel": st.sampled_from(["mach", "alpha", "both"]),
                "start_s": st.floats(0.0, 100.0),
            },
            optional={"bias": st.floats(-2.0, 2.0)},
        )
        parts = [st.lists(window, max_size=4), st.just([])]
    else:
        raise AssertionError(f"no strategy for kind {kind}")
    if param.nullable:
        parts.append(st.none())
    return st.one_of(*parts)


def number_texts() -> st.SearchStrategy:
    """Command-line text of numbers of any magnitude, and of things that look almost like one."""
    return st.one_of(
        st.integers().map(str),
        HUGE_INTS.map(str),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.floats(min_value=1e300, max_value=1e308).map(repr),
        st.floats(min_value=-1e-300, max_value=1e-300).map(repr),
        st.sampled_from(["0", "-0", "1", "-1", "2", "0.5", "1e308", "-1e308", "1e-308", "1e999"]),
        ODD_TEXT,
        st.text(max_size=10),
    )


def one_line_error(status: int, err: str, *names: str) -> None:
    """The policy for a command's stderr: exit 0/1/2; when 2, exactly one line (naming one of
    NAMES if given), and never a traceback or an internal error."""
    assert status in (0, 1, 2), (status, err[-600:])
    assert "Traceback" not in err and "internal error" not in err, err[-600:]
    assert "Exception ignored" not in err, err[-600:]
    if status == 2:
        lines = err.splitlines()
        assert len(lines) == 1 and err.endswith("\n"), err[-600:]
        assert "error:" in lines[0], lines[0]
        if names:
            assert any(name in lines[0] for name in names), (names, lines[0])
