"""`siad-sim paper`: siad_sim_nodes.paper.figures.regenerate writes the paper's figures and the results
table (paper Figs. 5-7, 9-13; the numbers of its Secs. III.B-C)."""

from __future__ import annotations

import csv

import pytest

from siad_sim_nodes import cli
from siad_sim_nodes.paper import figures as paper

FIGURES = [
    "fig05_composite_cmq.png",
    "fig06_cauchy_euler.png",
    "fig07_aeroshell_alpha.png",
    "fig09_nominal_alpha.png",
    "fig10_cmq_cap.png",
    "fig11_cmq_scale.png",
    "fig12_cmq_dmach.png",
    "fig13_cmq_dalpha.png",
]
# A reduced sweep (each value runs both SIADs): 14 sweep cases instead of the figures' 74,
# still enough for every statement of the results table.
REDUCED = {"cmq-max": [0.18, 1.5], "cmq-scale": [0.0, 0.5], "cmq-dmach": [1.0], "cmq-dalpha": [0.0, 2.0]}


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    calls = []
    written = paper.regenerate(out, progress=lambda done, total: calls.append((done, total)), values=REDUCED)
    return out, written, calls


@pytest.mark.slow
@pytest.mark.integration
def test_every_figure_and_table_is_written(regenerated):
    out, written, _ = regenerated
    assert [p.name for p in written] == FIGURES + ["results.md", "results.csv"]
    import matplotlib.image as mpimg

    for name in FIGURES:
        path = out / name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        height, width = mpimg.imread(path).shape[:2]
        assert width >= 1000 and height >= 400  # 150 dpi, readable


@pytest.mark.slow
@pytest.mark.integration
def test_progress_reports_every_case(regenerated):
    _, _, calls = regenerated
    total = 3 + 2 * sum(len(v) for v in REDUCED.values()) + 3  # cases, sweeps, validations
    assert calls[-1] == (total, total)
    assert [c[0] for c in calls] == list(range(1, total + 1))


@pytest.mark.slow
@pytest.mark.integration
def test_results_table_puts_the_paper_beside_ours(regenerated):
    out, _, _ = regenerated
    text = (out / "results.md").read_text()
    assert "reconstructed and calibrated" in text and "NOT the paper's source data" in text
    with open(out / "results.csv", newline="") as handle:
        lines = [row for row in csv.reader(handle)]
    assert "reconstructed and calibrated" in lines[0][0]
    header, rows = lines[1], lines[2:]
    assert header == ["quantity", "paper", "siad_sim", "agrees", "note"]
    by_name = {row[0]: row for row in rows}
    iso = by_name["nominal M_alpha=10, isotensoid"]
    tc = by_name["nominal M_alpha=10, tension cone"]
    assert iso[1] == "2.37" and tc[1] == "2.15"
    assert abs(float(iso[2]) - 2.37) <= 0.05 and abs(float(tc[2]) - 2.15) <= 0.05
    assert "no number" in by_name["aeroshell only: damped above Mach 2.8, unstable below"][1]
    # every statement the reduced sweep can check is there and holds
    for quantity in (
        "cap C_mq,max >= 1.5",
        "tension cone, C_mq,max = 0.18 (Murman)",
        "Delta Mach = 1",
        "larger Delta alpha",
        "scale lambda from 0 to 1",
        "tension cone reaches 10 deg at a lower Mach than the isotensoid",
    ):
        assert by_name[quantity][3] == "yes", by_name[quantity]
    assert all(row[3] == "yes" for row in rows), [r for r in rows if r[3] != "yes"]
    # markdown: one table row per CSV row, pipes in cells escaped
    table = [line for line in text.splitlines() if line.startswith("| ")]
    assert len(table) == 1 + len(rows)
    assert all(line.count(" | ") == 4 for line in table)


def test_unknown_sweep_in_values_is_rejected_before_running(tmp_path):
    with pytest.raises(ValueError, match="unknown sweep 'cmq-foo'"):
        paper.regenerate(tmp_path, values={"cmq-foo": [1.0]})


def test_cli_paper_calls_regenerate_and_prints_the_paths(monkeypatch, tmp_path, capsys):
    seen = {}

    def fake(out_dir, progress=None):
        seen["out"] = out_dir
        return [tmp_path / "a.png", tmp_path / "results.md"]

    monkeypatch.setattr(paper, "regenerate", fake)
    assert cli.main(["paper", "--out", str(tmp_path / "figs")]) == 0
    assert seen["out"] == str(tmp_path / "figs")
    assert capsys.readouterr().out.split() == [str(tmp_path / "a.png"), str(tmp_path / "results.md")]
