#!/usr/bin/env python3
"""Benchmark of the campaign recording (`siad-sim campaign ... --rerun OUT.rrd`): .rrd size and
write time, with and without decimation and send_columns, and (--browser) how the web viewer
copes with it. It measures; it asserts nothing.

    tools/env.sh .venv/bin/python tools/bench_rerun.py [--runs 200] [--jobs 2] [--browser]

Variants, all from one in-process campaign of scenarios/nominal_iso_noise.yaml with histories:
    rec.log per sample   alpha against time logged row by row (rr.set_time + rr.Scalars), every
                         sample; alpha against Mach as one LineStrips2D per run, every sample
    send_columns         every sample, alpha against time as one send_columns call per series
                         (band, median, failed runs)
    send_columns+decim.  what `campaign --rerun` writes: per 0.05 s bin the first sample and
                         alpha's minimum and maximum; alpha against time as the passed runs'
                         min / max band and median plus each failed run
    2D only              decimated, without the alpha-against-time view
--browser serves each file to headless Chromium (tools/screenshot_rerun.py) and reports the time
until both plots are drawn, and the time a mouse-wheel zoom on the time plot takes to show.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))


def campaign(runs: int, jobs: int):
    from siad_sim_nodes.campaign import load_scenario, run_campaign
    from siad_sim_nodes.campaign.engine import simulate_with_history

    scenario = load_scenario(ROOT / "scenarios" / "nominal_iso_noise.yaml")
    started = time.perf_counter()
    result = run_campaign(scenario, runs, jobs, runner=simulate_with_history)
    return result, time.perf_counter() - started


def write_per_row(result, path: Path) -> float:
    """The straightforward recording: every sample logged row by row."""
    import rerun as rr

    from siad_sim_nodes.visualization import campaign_view as C
    from siad_sim_nodes.visualization.machplot import alpha_mach_plot
    from siad_sim_nodes.visualization.replay import new_recording

    started = time.perf_counter()
    limit = C.alpha_limit_of(result.scenario)
    traces = C.campaign_traces(result, limit)
    rec = new_recording("per-row")
    rec.set_sinks(rr.FileSink(str(path)), default_blueprint=C.campaign_blueprint(traces, limit, result.rows))
    plot = alpha_mach_plot(list(traces.values()), limit, origin=C.ALPHA_MACH, include_run_end=False)
    plot.log_frame(rec)
    strips: dict = {"passed": [], "failed": []}
    for row in result.rows:
        trace = traces[row["run"]]
        strips["passed" if row["passed"] else "failed"] += plot.strips(trace.mach, trace.alpha_deg)
    for verdict, group in strips.items():
        if group:
            rec.log(plot.path(verdict), rr.LineStrips2D(group), static=True)
    for row in result.rows:
        trace = traces[row["run"]]
        entity = f"{C.ALPHA_TIME}/{C.run_entity(row)}"
        for t, a in zip(trace.time_s.tolist(), trace.alpha_deg.tolist()):
            rec.set_time(C.TIMELINE, duration=t)
            rec.log(entity, rr.Scalars(a))
    rec.flush(timeout_sec=600.0)
    rec.disconnect()
    return time.perf_counter() - started


def browser_check(path: Path, areas=None, timeout: float = 240.0) -> dict:
    """Seconds until both plots of the campaign view are drawn, until a wheel zoom shows, and
    how many screenshots the page failed to answer within 30 s (a busy viewer)."""
    import screenshot_rerun as shot

    from siad_sim_nodes.visualization.replay import WebViewerServer

    unanswered = 0

    def screenshot(browser):
        nonlocal unanswered
        try:
            return browser.screenshot()
        except shot.ScreenshotError:
            unanswered += 1
            return None

    with WebViewerServer(web_port=shot.free_port(), grpc_port=shot.free_port(), files=[path]) as server:
        with shot.HeadlessChromium(shot.chromium_path()) as browser:
            started = time.monotonic()
            browser.navigate(server.url)
            drawn = None
            while time.monotonic() - started < timeout:
                browser.pump(1.0)
                png = screenshot(browser)
                if png is not None and shot.view_stats(png, "campaign", areas)["drawn"]:
                    drawn = time.monotonic() - started
                    break
            result = {"drawn_s": drawn, "wheel_zoom_shown_s": None, "unanswered_screenshots": unanswered}
            if drawn is None:
                return result
            before = screenshot(browser)
            x, y = shot.VIEWS["campaign"]["time_plot_centre"]
            wheel = time.monotonic()
            browser.send(
                "Input.dispatchMouseEvent",
                {"type": "mouseWheel", "x": x, "y": y, "deltaX": 0, "deltaY": -600},
                session=browser.session,
            )
            while time.monotonic() - wheel < 60.0:
                browser.pump(0.2)
                png = screenshot(browser)
                if png is not None and png != before:
                    result["wheel_zoom_shown_s"] = time.monotonic() - wheel
                    break
            result["unanswered_screenshots"] = unanswered
            return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--browser", action="store_true", help="also open each file in headless Chromium")
    parser.add_argument("--json", action="store_true")
    parser.add_argument(
        "--no-per-row", action="store_true", help="skip the per-row variant (slow to write and to open)"
    )
    parser.add_argument("--keep", type=Path, default=None, help="keep the .rrd files in this folder")
    args = parser.parse_args(argv)
    from siad_sim_nodes.visualization.campaign_view import write_campaign_recording

    result, campaign_s = campaign(args.runs, args.jobs)
    samples = sum(len(h["time_s"]) for h in result.histories.values())
    out = {"runs": args.runs, "campaign_s": campaign_s, "history_samples": samples, "load": os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix="siad-bench-rrd-") as tmp:
        if args.keep is not None:
            args.keep.mkdir(parents=True, exist_ok=True)
            tmp = str(args.keep)
        files = {}
        if not args.no_per_row:
            path = Path(tmp) / "per_row.rrd"
            files["rec.log per sample"] = (path, write_per_row(result, path))
        for name, kwargs in (
            ("send_columns", {"decimate_bin_s": None}),
            ("send_columns+decimation", {}),
            ("2D only, decimated", {"time_series": False}),
        ):
            path = Path(tmp) / (name.replace(" ", "_").replace("+", "_").replace(",", "") + ".rrd")
            written = write_campaign_recording(result, path, **kwargs)
            files[name] = (path, written.write_time_s)
        out["variants"] = {}
        for name, (path, seconds) in files.items():
            entry = {"write_s": seconds, "size_bytes": path.stat().st_size}
            if args.browser:
                areas = ["alpha against Mach", "histograms"] if name.startswith("2D only") else None
                entry.update(browser_check(path, areas))
            out["variants"][name] = entry
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"bench rerun: {args.runs}-run campaign ({samples} history samples) in {campaign_s:.1f} s; "
        f"load average {out['load'][0]:.2f} {out['load'][1]:.2f} {out['load'][2]:.2f}"
    )
    for name, entry in out["variants"].items():
        line = f"  {name:26s} {entry['size_bytes'] / 1e6:8.2f} MB  written in {entry['write_s']:7.2f} s"
        if "drawn_s" in entry:
            drawn, zoom = entry.get("drawn_s"), entry.get("wheel_zoom_shown_s")
            line += f"  drawn after {'never' if drawn is None else f'{drawn:.1f} s'}"
            line += f", wheel zoom shown after {'never' if zoom is None else f'{zoom:.1f} s'}"
            line += f", {entry['unanswered_screenshots']} screenshot(s) unanswered for 30 s"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
