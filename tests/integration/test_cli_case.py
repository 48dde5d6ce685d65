"""Whole runs through the `siad-sim` command line (and, where histories are needed, the core).

Expected values: the paper's nominal results (Sec. III.B: M_alpha=10 = 2.37 isotensoid,
2.15 tension cone; "the two solutions are identical prior to SIAD deployment"; Fig. 7:
the aeroshell alone "becomes dynamically unstable at Mach 2.8 and oscillation amplitude
growth is observed") and its sweep trends (Sec. III.C, Figs. 10-13). The tolerance of
+-0.05 on the nominal Mach numbers is the brief's; the tables are reconstructed and
calibrated (tools/calibrate.py, docs/calibration.md) to 2.350 and 2.133, so the tests hold
with margin.

M_alpha=10 = None means |alpha| stays below 10 deg down to the end of the run
(Mach 0.8, EndConditions); in orderings such a case counts as below every number.
"""

from __future__ import annotations

import csv
import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from helpers import run_cli

from siad_sim_nodes.core import CaseConfig, run_case

PAPER = {"isotensoid": 2.37, "tension_cone": 2.15}
NOMINAL_TOLERANCE = 0.05
SIADS = ("isotensoid", "tension_cone")


def run_json(*args):
    done = run_cli(*args, "--json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.fixture(scope="module")
def nominal():
    """`siad-sim case --siad X --json` for iso, tc and none (3 processes, 2 at a time)."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        out = dict(
            zip(
                ("iso", "tc", "none"),
                pool.map(lambda s: run_json("case", "--siad", s), ("iso", "tc", "none")),
            )
        )
    return out


def below(a, b):
    """a < b for M_alpha=10 values, None meaning 'below the Mach floor'; both None: True
    (neither reaches 10 deg, nothing to order)."""
    if a is None:
        return True
    return b is not None and a < b


# --- case ---------------------------------------------------------------------------------


def test_case_json_keys_and_types(nominal):
    for summary in nominal.values():
        assert {"mach_alpha_10", "time_alpha_10_s", "mach_final", "siad"} <= set(summary)
        assert summary["mach_alpha_10"] is None or isinstance(summary["mach_alpha_10"], float)
        assert summary["time_alpha_10_s"] is None or isinstance(summary["time_alpha_10_s"], float)
        assert isinstance(summary["mach_final"], float)
        assert (summary["mach_alpha_10"] is None) == (summary["time_alpha_10_s"] is None)
    assert [nominal[k]["siad"] for k in ("iso", "tc", "none")] == ["isotensoid", "tension_cone", "none"]


@pytest.mark.parametrize("key,siad", [("iso", "isotensoid"), ("tc", "tension_cone")])
def test_nominal_mach_alpha_10_is_the_papers(nominal, key, siad):
    summary = nominal[key]
    assert summary["mach_alpha_10"] == pytest.approx(PAPER[siad], abs=NOMINAL_TOLERANCE)
    assert summary["deploy_mach"] == pytest.approx(5.0, abs=0.01)  # first node at or below 5
    assert summary["mach_final"] <= 0.8 and summary["end_reason"] == "mach_floor"
    assert summary["max_abs_alpha_deg"] > 10.0


def test_isotensoid_reaches_10_deg_first(nominal):
    """Paper Sec. III.B: higher Mach (and earlier) for the isotensoid than the tension cone."""
    iso, tc = nominal["iso"], nominal["tc"]
    assert iso["mach_alpha_10"] > tc["mach_alpha_10"]
    assert iso["time_alpha_10_s"] < tc["time_alpha_10_s"]


def test_aeroshell_alone_exceeds_10_deg_only_below_mach_2_8(nominal):
    summary = nominal["none"]
    assert summary["deploy_time_s"] is None
    assert summary["mach_alpha_10"] is not None and summary["mach_alpha_10"] < 2.8


def test_aeroshell_alone_is_damped_to_mach_2_8_then_grows():
    """Measured on the harmonic envelope E = sqrt(alpha^2 + alpha_dot^2 / C) (C of Eq. 6b,
    CaseResult.alpha_envelope_deg), the amplitude of the local oscillator of Eq. 15:
    from Mach 6 to 2.8 E never increases from one 10 ms node to the next (1e-6 deg allowed
    for the solver); below 2.8, sampled every 0.1 in Mach, E increases at every sample,
    and it ends more than 10x its value at Mach 2.8 (paper Fig. 7)."""
    result = run_case(CaseConfig(siad=None))
    env, mach = result.alpha_envelope_deg, result.mach
    onset = int(np.argmax(mach <= 2.8))
    assert np.all(np.diff(env[: onset + 1]) <= 1e-6)
    assert env[onset] < env[0]
    samples = np.arange(2.8, mach[-1], -0.1)
    sampled = np.interp(-samples, -mach, env)  # mach decreases with time
    assert np.all(np.diff(sampled) > 0.0)
    assert env[-1] > 10 * env[onset]


def test_iso_and_tc_alpha_histories_are_identical_before_deployment():
    """Paper Sec. III.B. Bit for bit up to 0.1 s before the deploy node; from there RK45's
    step that straddles the deploy node is built from different coefficients, and the dense
    output sampled inside it differs by rounding-level amounts (measured 5e-7 deg; bound
    1e-5 deg = 5 rtol x 2 deg, scipy's e < 5)."""
    iso, tc = run_case(CaseConfig(siad="iso")), run_case(CaseConfig(siad="tc"))
    td = iso.trajectory.deploy_time
    assert td == tc.trajectory.deploy_time
    k = int(round(td / 0.01))
    early = int(round((td - 0.1) / 0.01))
    np.testing.assert_array_equal(iso.alpha_deg[: early + 1], tc.alpha_deg[: early + 1])
    np.testing.assert_allclose(iso.alpha_deg[: k + 1], tc.alpha_deg[: k + 1], rtol=0, atol=1e-5)
    np.testing.assert_array_equal(iso.mach[: k + 2], tc.mach[: k + 2])
    assert np.max(np.abs(iso.alpha_deg[k + 200 : k + 300] - tc.alpha_deg[k + 200 : k + 300])) > 0.01


def test_case_json_has_both_figures_of_merit_and_the_model_ranges(nominal):
    """Issue 13: both figures of merit in case --json, and the ranges a run leaves with their
    first time and maximum. The nominal SIAD runs grow into limit cycles of 65-70 deg, beyond
    the 30 deg C_mq table and the 22.5 deg linear static model, after the 10 deg crossing."""
    for key in ("iso", "tc"):
        s = nominal[key]
        assert s["mach_alpha_10_envelope"] == pytest.approx(s["mach_alpha_10"], abs=0.06)  # one half-cycle
        assert s["static_model"] == "linear"
        ranges = {r["name"]: r for r in s["model_ranges"]}
        assert set(ranges) == {"cmq_table", "linear_static"} and set(s["model_range_exceeded"]) == set(ranges)
        for r in ranges.values():
            assert r["exceeded"] and r["first_time_s"] > s["time_alpha_10_s"]
            assert r["max_abs_alpha_deg"] == pytest.approx(s["max_abs_alpha_deg"], abs=0.01)
            assert r["max_abs_alpha_deg"] > r["limit_deg"] and r["first_mach"] < s["mach_alpha_10"]


def test_case_text_warns_when_alpha_leaves_a_model_range():
    done = run_cli("case", "--siad", "tc")
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stdout.splitlines() if "WARNING" in line]
    assert len(warnings) == 2 and "cmq_table" in warnings[0] and "linear_static" in warnings[1]
    assert "M_alpha=10 by the envelope" in done.stdout


def test_case_with_the_newtonian_static_model():
    """The large-angle option changes M_alpha=10 by little (C_m departs from linear by 2 % at
    10 deg) but the limit cycle, and it reports its own ranges."""
    s = run_json("case", "--siad", "iso", "--static-model", "newtonian")
    linear = run_json("case", "--siad", "iso")
    assert s["static_model"] == "newtonian"
    assert s["mach_alpha_10"] == pytest.approx(linear["mach_alpha_10"], abs=0.01)
    assert {r["name"] for r in s["model_ranges"]} == {
        "cmq_table",
        "newtonian_static",
        "siad_static_extrapolation",
    }
    assert "siad_static_extrapolation" in s["model_range_exceeded"]
    assert s["max_abs_alpha_deg"] < 90.0  # inside the Newtonian forebody's range


# --- validate -------------------------------------------------------------------------------


def test_validate_tolerance_sets_the_exit_status():
    """--tolerance DEG (default 0.01): exit 1 with one line on stderr when the error is larger;
    the shot's error is ~9e-4 deg (test_validate_cauchy_euler_json)."""
    shot = ["validate", "cauchy-euler", "--mass", 0.08, "--iyy", 1.0e-5, "--diameter", 0.05, "--density", 1.2]
    shot += ["--ca", 1.6, "--cma", -0.15, "--cmq", 0.2, "--v0", 850, "--v1", 425, "--alpha0-deg", 5]
    strict = run_cli(*shot, "--tolerance", "1e-5")
    assert strict.returncode == 1
    assert strict.stderr.strip().count("\n") == 0 and "exceeds --tolerance 1e-05 deg" in strict.stderr
    assert "EXCEEDS" in strict.stdout
    default = run_cli(*shot, "--json")
    assert default.returncode == 0 and json.loads(default.stdout)["passed"] is True
    assert json.loads(default.stdout)["tolerance_deg"] == 0.01
    bad = run_cli(*shot, "--tolerance", "-1")
    assert bad.returncode == 2 and "--tolerance" in bad.stderr and "Traceback" not in bad.stderr


def test_validate_cauchy_euler_json():
    summary = run_json(
        "validate",
        "cauchy-euler",
        "--mass",
        0.08,
        "--iyy",
        1.0e-5,
        "--diameter",
        0.05,
        "--density",
        1.2,
        "--ca",
        1.6,
        "--cma",
        -0.15,
        "--cmq",
        0.2,
        "--v0",
        850,
        "--v1",
        425,
        "--alpha0-deg",
        5,
    )
    assert {"max_abs_error_deg", "cycles"} <= set(summary)
    assert summary["max_abs_error_deg"] < 0.01
    assert summary["cycles"] == pytest.approx(4.40, abs=0.01)
    assert summary["nu"] < summary["nu_paper_eq14"]  # exact nu = sqrt(b0 - mu^2)


# --- sweeps -----------------------------------------------------------------------------------

SWEEPS = {
    "cmq-max": [0.18, 1.5, 2.5],
    "cmq-scale": [0.0, 0.25, 0.5, 1.0],
    "cmq-dmach": [0.5, 1.0],
    "cmq-dalpha": [0.0, 0.5, 1.0, 2.0, 4.0],
}


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    """All four sweeps through the CLI, 28 cases, two processes at a time (~15-30 s).
    The cap sweep also writes its CSV with --out."""
    out = tmp_path_factory.mktemp("sweeps") / "cap.csv"

    def one(item):
        parameter, values = item
        extra = ("--out", out) if parameter == "cmq-max" else ()
        return parameter, run_json("sweep", parameter, "--values", ",".join(map(str, values)), *extra)

    with ThreadPoolExecutor(max_workers=2) as pool:
        points = dict(
            pool.map(
                one,
                [
                    ("cmq-dalpha", SWEEPS["cmq-dalpha"]),
                    ("cmq-scale", SWEEPS["cmq-scale"]),
                    ("cmq-max", SWEEPS["cmq-max"]),
                    ("cmq-dmach", SWEEPS["cmq-dmach"]),
                ],
            )
        )
    table = {p: {(pt["siad"], pt["value"]): pt["mach_alpha_10"] for pt in pts} for p, pts in points.items()}
    return {"points": points, "table": table, "csv": out}


def m10(sweeps, parameter, siad, value):
    return sweeps["table"][parameter][(siad, float(value))]


def nominal_of(sweeps, siad):
    """lambda = 1 is the nominal parameterization (DampingParameterization.is_nominal)."""
    return m10(sweeps, "cmq-scale", siad, 1.0)


@pytest.mark.slow
def test_sweep_json_and_csv(sweeps, nominal):
    points = sweeps["points"]["cmq-max"]
    assert len(points) == 2 * len(SWEEPS["cmq-max"])
    assert {p["siad"] for p in points} == set(SIADS)
    for p in points:
        assert {"parameter", "value", "siad", "mach_alpha_10", "time_alpha_10_s", "mach_final"} <= set(
            p
        ) and p["parameter"] == "cmq-max"
        # both figures of merit (issue 13), present together or absent together
        assert {"mach_alpha_10_envelope", "time_alpha_10_envelope_s"} <= set(p)
        assert (p["mach_alpha_10_envelope"] is None) == (p["mach_alpha_10"] is None)
    with open(sweeps["csv"], newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(points)
    for row, p in zip(rows, points):
        assert row["siad"] == p["siad"] and float(row["value"]) == p["value"]
        assert (row["mach_alpha_10"] == "") == (p["mach_alpha_10"] is None)
        if p["mach_alpha_10"] is not None:
            assert float(row["mach_alpha_10"]) == pytest.approx(p["mach_alpha_10"], rel=1e-12)
            assert float(row["mach_alpha_10_envelope"]) == pytest.approx(
                p["mach_alpha_10_envelope"], rel=1e-12
            )
    # the sweep's nominal point is the case command's: sweep runs the batch engine, case the
    # reference, which agree to 0.005 in M_alpha=10 (tests/test_batch_engine.py)
    assert nominal_of(sweeps, "isotensoid") == pytest.approx(nominal["iso"]["mach_alpha_10"], abs=0.005)


@pytest.mark.slow
@pytest.mark.parametrize("siad", SIADS)
def test_caps_of_1_5_and_above_change_little(sweeps, siad):
    """Paper Sec. III.C: 'Little benefit is seen for values of C_mq,max greater than 1.5'.
    Measured: 0.078 (iso) and 0.014 (tc) at 1.5."""
    base = nominal_of(sweeps, siad)
    for cap in (1.5, 2.5):
        assert abs(m10(sweeps, "cmq-max", siad, cap) - base) < 0.1
        assert m10(sweeps, "cmq-max", siad, cap) <= base + 1e-4  # a cap never destabilizes


@pytest.mark.slow
def test_tension_cone_with_murmans_cap_stays_below_10_deg_above_mach_1(sweeps):
    """Paper Sec. III.C: with C_mq,max = 0.18 'the tension cone will not exceed 10 deg
    angle-of-attack until subsonic speeds'."""
    value = m10(sweeps, "cmq-max", "tension_cone", 0.18)
    assert value is None or value < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("siad", SIADS)
@pytest.mark.parametrize("shift", [0.5, 1.0])
def test_mach_shift_lowers_m10_by_about_the_shift(sweeps, siad, shift):
    """Paper Sec. III.C: M_alpha=10 'decreases ... by an amount very near Delta Mach'
    (+-0.15, the brief). Measured drops: 0.47/0.92 (iso), 0.42/0.90 (tc)."""
    drop = nominal_of(sweeps, siad) - m10(sweeps, "cmq-dmach", siad, shift)
    assert drop == pytest.approx(shift, abs=0.15)


@pytest.mark.slow
@pytest.mark.parametrize("siad", SIADS)
def test_m10_never_increases_with_the_alpha_shift(sweeps, siad):
    """Paper Sec. III.C: 'larger values of Delta alpha correspond to lower values of
    M_alpha=10'. Non-increasing to 1e-4 (50x the integrator's 2e-6 reproducibility of M,
    test_core_stepper.py); the smallest measured step is 4e-4."""
    values = [m10(sweeps, "cmq-dalpha", siad, v) for v in SWEEPS["cmq-dalpha"]]
    assert values[0] == nominal_of(sweeps, siad)
    assert all(b <= a + 1e-4 for a, b in zip(values, values[1:])), values
    assert values[-1] < values[0]


@pytest.mark.slow
@pytest.mark.parametrize("siad", SIADS)
def test_scale_behaves_like_the_cap(sweeps, siad):
    """Paper Sec. III.C / Fig. 11: scaling 'behaves much like capping'. Precisely:
    (1) M_alpha=10 is non-decreasing in lambda over 0, 0.25, 0.5, 1 (None = below the floor);
    (2) lambda = 1 is the nominal case;
    (3) lambda = 0 (neutral damping) never reaches 10 deg, as the smallest caps;
    (4) a small lambda (0.25) gives a large drop, more than 0.3 in Mach, as caps of 0.6 and
        below do (cap 0.6: 0.60 iso, 0.62 tc; lambda 0.25: 0.39 iso, 0.62 tc)."""
    values = [m10(sweeps, "cmq-scale", siad, v) for v in SWEEPS["cmq-scale"]]
    assert all(below(a, b) or a == b for a, b in zip(values, values[1:])), values
    assert values[-1] == nominal_of(sweeps, siad)
    assert values[0] is None
    assert values[1] < values[-1] - 0.3


@pytest.mark.slow
def test_tension_cone_below_isotensoid_at_every_swept_value(sweeps):
    """Paper Sec. III.C: 'the tension cone always reaches 10 deg angle-of-attack at a lower
    Mach number than the isotensoid in these parameterized results'."""
    checked = 0
    for parameter, values in SWEEPS.items():
        for value in values:
            iso = m10(sweeps, parameter, "isotensoid", value)
            tc = m10(sweeps, parameter, "tension_cone", value)
            assert below(tc, iso), (parameter, value, tc, iso)
            checked += iso is not None
    assert checked >= 12


# --- bad input ---------------------------------------------------------------------------------

BAD_INPUT = {
    "unknown-siad": (["case", "--siad", "parachute"], ["--siad", "iso", "tc", "none"]),
    "non-numeric-cap": (["case", "--cmq-max", "abc"], ["--cmq-max", "accepted", "[-1, 10]"]),
    "nan-scale": (["case", "--cmq-scale", "nan"], ["--cmq-scale", "accepted", "[0, 10]"]),
    "scale-out-of-range": (["case", "--cmq-scale", "11"], ["--cmq-scale", "accepted", "[0, 10]"]),
    "dmach-out-of-range": (["case", "--cmq-dmach", "-4"], ["--cmq-dmach", "accepted", "[-3, 3]"]),
    "dalpha-out-of-range": (["case", "--cmq-dalpha", "30"], ["--cmq-dalpha", "accepted", "[0, 20]"]),
    "empty-values": (["sweep", "cmq-max", "--values", ""], ["--values", "accepted", "list of numbers"]),
    "blank-item": (["sweep", "cmq-max", "--values", "1,,2"], ["--values", "accepted"]),
    "non-numeric-values": (
        ["sweep", "cmq-scale", "--values", "0.5,half"],
        ["--values", "'half'", "accepted"],
    ),
    "sweep-value-out-of-range": (
        ["sweep", "cmq-dalpha", "--values", "1,25"],
        ["cmq-dalpha", "25", "accepted", "[0.0, 20.0]"],
    ),
    "unknown-sweep": (["sweep", "cmq-foo", "--values", "1"], ["parameter", "cmq-max", "cmq-dalpha"]),
    "sweep-siad": (["sweep", "cmq-max", "--values", "1", "--siad", "iso,none"], ["--siad", "iso", "tc"]),
    "validate-negative-mass": (
        [
            "validate",
            "cauchy-euler",
            "--mass",
            "-1",
            "--iyy",
            "1e-5",
            "--diameter",
            "0.05",
            "--density",
            "1.2",
            "--ca",
            "1.6",
            "--cma",
            "-0.15",
            "--cmq",
            "0",
            "--v0",
            "850",
            "--v1",
            "425",
            "--alpha0-deg",
            "5",
        ],
        ["--mass", "accepted", "> 0"],
    ),
    "validate-v1-above-v0": (
        [
            "validate",
            "cauchy-euler",
            "--mass",
            "0.08",
            "--iyy",
            "1e-5",
            "--diameter",
            "0.05",
            "--density",
            "1.2",
            "--ca",
            "1.6",
            "--cma",
            "-0.15",
            "--cmq",
            "0",
            "--v0",
            "425",
            "--v1",
            "850",
            "--alpha0-deg",
            "5",
        ],
        ["v1", "accepted"],
    ),
}


@pytest.fixture(scope="module")
def bad_input_runs():
    """Every BAD_INPUT command in its own process, two at a time (each pays the ~1 s import)."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(BAD_INPUT, pool.map(lambda c: run_cli(*BAD_INPUT[c][0], timeout=120), BAD_INPUT)))


@pytest.mark.parametrize("case", sorted(BAD_INPUT))
def test_bad_input_exits_2_with_one_line(bad_input_runs, case):
    words = BAD_INPUT[case][1]
    done = bad_input_runs[case]
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""
    for word in words:
        assert word in lines[0], (word, lines[0])
