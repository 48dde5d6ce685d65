"""Opt-in: a real browser shows the plot. `siad-sim replay --web` on 127.0.0.1, opened in headless
Chromium (Debian's package, software WebGL), must draw the alpha history: the canvas is not blank.

Run with SIAD_SIM_BROWSER_TESTS=1 (needs `chromium` on PATH: apt-get install chromium, or run
tools/screenshot_rerun.py once, which installs it).
"""

from __future__ import annotations

import importlib.util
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


def test_web_viewer_draws_the_alpha_plot(tmp_path):
    tool = _screenshot_tool()
    chromium = tool.chromium_path()
    if chromium is None:
        pytest.fail(
            "SIAD_SIM_BROWSER_TESTS=1 but there is no `chromium` on PATH "
            "(apt-get install -y chromium, or run tools/screenshot_rerun.py)"
        )
    run = write_run_bag(tmp_path / "bag", t_end=40.0)
    out = tmp_path / "viewer.png"
    with tool.serve_replay(run.path) as served:
        assert served.url.startswith("http://127.0.0.1:")
        png, stats, console = tool.capture(served.url, out, timeout=180.0, chromium=chromium)
    assert out.read_bytes() == png
    # the canvas is not blank: the alpha view has contrast and the alpha and limit colours
    assert stats["size"] == list(tool.WINDOW)
    assert stats["region_std"] > 8.0, stats
    assert stats["alpha_pixels"] > 500 and stats["limit_pixels"] > 100, stats
    assert served.process.returncode == 0, served.output
    assert any(f"{run.counts['/attitude/pitch']} alpha samples" in line for line in served.output)

    # and the check itself tells a blank page from a drawn one
    import io

    from PIL import Image

    blank = io.BytesIO()
    Image.new("RGB", tuple(tool.WINDOW), (13, 16, 17)).save(blank, format="PNG")
    assert not tool.plot_drawn(blank.getvalue())["drawn"]
