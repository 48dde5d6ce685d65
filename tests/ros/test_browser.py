"""Opt-in: a real browser shows the views. `siad-sim replay --web` on 127.0.0.1 (one run, and two
runs overlaid) and a campaign recording served by `rerun --serve-web`, each opened in headless
Chromium (Debian's package, software WebGL), must draw every plot area of its view, and the
M_alpha=10 marker's value (the campaign: the parachute-window label) must be read back from the
canvas pixels (tools/screenshot_rerun.py explains how: glyph templates cut from the tick labels
of the same screenshot).

Run with SIAD_SIM_BROWSER_TESTS=1 (needs `chromium` on PATH: apt-get install chromium, or run
tools/screenshot_rerun.py once, which installs it).
"""

from __future__ import annotations

import importlib.util
import io
import os
from pathlib import Path

import pytest
from bagfactory import write_run_bag

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        os.environ.get("SIAD_SIM_BROWSER_TESTS") != "1",
        reason="opt-in browser test (issue: 'an opt-in test repeats that check'): "
        "set SIAD_SIM_BROWSER_TESTS=1 to run it",
    ),
]


def _screenshot_tool():
    spec = importlib.util.spec_from_file_location("screenshot_rerun", ROOT / "tools" / "screenshot_rerun.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tool():
    module = _screenshot_tool()
    if module.chromium_path() is None:
        pytest.fail(
            "SIAD_SIM_BROWSER_TESTS=1 but there is no `chromium` on PATH "
            "(apt-get install -y chromium, or run tools/screenshot_rerun.py)"
        )
    return module


def _blank(tool) -> bytes:
    from PIL import Image

    blank = io.BytesIO()
    Image.new("RGB", tuple(tool.WINDOW), (255, 255, 255)).save(blank, format="PNG")
    return blank.getvalue()


def test_web_viewer_draws_the_alpha_plot(tool, tmp_path):
    run = write_run_bag(tmp_path / "bag", t_end=40.0)  # |alpha| reaches 10 deg at ~22.4 s
    out, rrd = tmp_path / "viewer.png", tmp_path / "run.rrd"
    with tool.serve_replay(run.path, rrd=rrd) as served:
        assert served.url.startswith("http://127.0.0.1:")
        labels = tool.recording_labels(rrd, tool.VIEWS["nominal"]["plot"])
        png, stats, console = tool.capture(
            served.url, out, timeout=240.0, chromium=tool.chromium_path(), labels=labels
        )
    assert out.read_bytes() == png
    # the canvas is not blank: the alpha view has contrast and the alpha and limit colours
    alpha_plot = stats["alpha_plot"]
    assert alpha_plot["size"] == list(tool.WINDOW)
    assert alpha_plot["region_std"] > 8.0, alpha_plot
    assert alpha_plot["alpha_pixels"] > 500 and alpha_plot["limit_pixels"] > 100, alpha_plot
    assert stats["drawn"] and all(area["drawn"] for area in stats["areas"].values()), stats["areas"]
    # the marker's value, as the event recorded it, is read back from the pixels
    (text, _rgb), *_ = labels[2]
    assert text.startswith("M_alpha=10 = 2.")
    checked = {t: numbers for t, numbers, _ in stats["labels"]["checked"]}
    assert text[len("M_alpha=10 = ") :][:5] in checked[text], stats["labels"]
    assert served.process.returncode == 0, served.output
    assert any(f"{run.counts['/attitude/pitch']} alpha samples" in line for line in served.output)

    # and the checks tell a blank page from a drawn one, and a wrong value from the right one
    assert not tool.plot_drawn(_blank(tool))["drawn"]
    assert not tool.view_stats(_blank(tool), "nominal")["drawn"]
    wrong = [(text.replace("2.", "3.", 1), _rgb)]
    assert tool.read_labels(
        png, tool.VIEWS["nominal"]["areas"]["alpha against Mach"][0], labels[0], labels[1], wrong
    )["missing"]


def test_overlay_of_two_runs_draws_both_and_their_values(tool, tmp_path):
    runs = [
        write_run_bag(tmp_path / name / "bag", siad, seed=i, t_end=30.0).path
        for i, (name, siad) in enumerate((("iso", "isotensoid"), ("tc", "tension_cone")))
    ]
    rrd = tmp_path / "overlay.rrd"
    with tool.serve_replay(runs, rrd=rrd) as served:
        labels = tool.recording_labels(rrd, tool.VIEWS["overlay"]["plot"])
        _png, stats, _ = tool.capture(
            served.url,
            tmp_path / "overlay.png",
            timeout=240.0,
            chromium=tool.chromium_path(),
            view="overlay",
            labels=labels,
        )
    assert all(area["drawn"] for area in stats["areas"].values()), stats["areas"]
    wanted = [text for text, _ in labels[2]]
    assert [w.split(":", 1)[0] for w in wanted] == ["iso", "tc"]  # one M_alpha=10 label per run
    assert [text for text, _, _ in stats["labels"]["checked"]] == wanted


def test_campaign_view_draws_runs_and_histograms(tool, tmp_path):
    from helpers import run_cli

    rrd = tmp_path / "campaign.rrd"
    done = run_cli(
        "campaign",
        "scenarios/nominal_iso_noise.yaml",
        "--runs",
        "20",
        "--jobs",
        "2",
        "--out",
        tmp_path / "report",
        "--rerun",
        rrd,
        "--no-progress",
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    from siad_sim_nodes.visualization.replay import WebViewerServer

    labels = tool.recording_labels(rrd, tool.VIEWS["campaign"]["plot"])
    with WebViewerServer(web_port=tool.free_port(), grpc_port=tool.free_port(), files=[rrd]) as server:
        _png, stats, _ = tool.capture(
            server.url,
            tmp_path / "campaign.png",
            timeout=300.0,
            chromium=tool.chromium_path(),
            view="campaign",
            labels=labels,
        )
    assert all(area["drawn"] for area in stats["areas"].values()), stats["areas"]
    assert stats["labels"]["checked"] and not stats["labels"]["missing"], stats["labels"]
