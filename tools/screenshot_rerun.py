#!/usr/bin/env python3
"""The README's Rerun pictures, taken from the web viewer in headless Chromium.

    tools/env.sh .venv/bin/python tools/screenshot_rerun.py            # all three pictures
    tools/env.sh .venv/bin/python tools/screenshot_rerun.py nominal    # one (nominal | overlay | campaign)
    tools/env.sh .venv/bin/python tools/screenshot_rerun.py --bag BAG [--out X.png]   # a given recording
    tools/env.sh .venv/bin/python tools/screenshot_rerun.py --fixture nominal        # no ROS graph needed

The views (VIEWS) and how each is made:
    nominal   `siad-sim run` (nominal isotensoid through the ROS graph), then
              `siad-sim replay BAG --web`                                   -> docs/rerun_alpha.png
    overlay   `siad-sim run` of scenarios/graph/policy_alpha_guard.yaml and policy_mach_target.yaml
              (two deploy-logic variants), then `siad-sim replay RUN_A RUN_B --web`
                                                                            -> docs/rerun_overlay.png
    campaign  `siad-sim campaign scenarios/nominal_iso_noise.yaml --runs 200 --jobs 2 --rerun X.rrd`,
              then `rerun X.rrd --serve-web` on 127.0.0.1                   -> docs/rerun_campaign.png

It installs Debian's chromium if it is missing (apt-get; needs root), opens the viewer in
headless Chromium (software WebGL: SwiftShader) over the DevTools protocol on a pipe, waits
until every plot area of the view is drawn and two captures a few seconds apart agree, checks
the marker labels (below) and saves the picture. It exits 0 and prints what it checked; else
it prints exactly what failed and exits 1 (the last capture is kept as *.failed.png).

Checking a canvas. Rerun's web viewer draws everything, text included, into one WebGL canvas,
so the checks compare pixels:
- a plot area is drawn when its region of the screenshot has contrast and enough pixels of the
  colours its series are logged in (VIEWS[...]["areas"]);
- a label is read back from the pixels. Labels of a 2D view are drawn as text in the entity's
  colour on a light box (RGB 239,239,239). Boxes are found as connected areas of that colour;
  inside one, the text's ink is the projection of each pixel onto the box -> text colour line;
  glyphs are the runs of inked columns. Glyph templates are cut from the axis tick labels of the
  same screenshot, whose texts are known (they are in the recording), and each glyph of a label
  takes the template it correlates best with (normalized cross-correlation after a 0.6 px blur,
  >= 0.85 and 0.03 clear of the runner-up; otherwise "?"). A label passes when the numbers of
  its logged text (e.g. "2.345" of "M_alpha=10 = 2.345") are read from a box of its colour.
  Only digits that occur in the tick labels can be read; the report says which were checked.

The functions (chromium_path, HeadlessChromium, serve_replay, capture, plot_drawn, view_stats,
read_labels) are also used by tests/ros/test_browser.py and tools/bench_rerun.py.
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import os
import re
import select
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DEFAULT_OUT = DOCS / "rerun_alpha.png"
FALLBACK_OUT = DOCS / "alpha_history.png"
WINDOW = (1600, 1000)
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
    # software WebGL (SwiftShader): headless Chromium has no GPU here
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
ALPHA_RGB = (31, 119, 180)  # series.LINES["/alpha/true"]
LIMIT_RGB = (214, 39, 40)  # series.LINES["/alpha/limit"], machplot's limit lines
LABEL_BOX_RGB = (239, 239, 239)  # the viewer's label background (light theme)
# colour classes of the series (antialiased and translucent lines are blends, so a class is a
# hue test rather than one RGB): blue = true alpha and the first run, orange = sensed alpha and
# the second run, red = the limit and failed runs, green = the envelope and passed runs
COLOUR_CLASSES = {
    "blue": lambda r, g, b: (b - r > 90) & (b > 120) & (g < b),
    "orange": lambda r, g, b: (r > 150) & (r - g > 40) & (r - b > 80) & (g - b > 30) & (g > 60),
    "red": lambda r, g, b: (r - g > 110) & (r - b > 110) & (g < 110),
    "green": lambda r, g, b: (g - r > 50) & (g - b > 50),
}

# region: (left, top, right, bottom) as fractions of the window; colours: RGB -> minimum pixels;
# plot: the entity origin of the view's 2D plot (tick labels and label texts come from there)
VIEWS = {
    "nominal": {
        "out": DOCS / "rerun_alpha.png",
        "areas": {
            "alpha against Mach": ((0.0, 0.04, 0.72, 0.45), {"blue": 400, "orange": 400, "red": 1500}),
            "alpha against time": ((0.0, 0.47, 0.72, 0.73), {"blue": 300, "orange": 800, "red": 1000}),
        },
        "plot": "/alpha_mach",
        "time_plot_centre": (500, 600),
    },
    "overlay": {
        "out": DOCS / "rerun_overlay.png",
        "areas": {
            "alpha against Mach": ((0.0, 0.04, 0.70, 0.45), {"blue": 250, "orange": 450, "red": 1500}),
            "alpha against time": ((0.0, 0.47, 0.70, 0.73), {"blue": 15, "orange": 800, "red": 800}),
        },
        "plot": "/overlay/alpha_mach",
        "time_plot_centre": (500, 600),
    },
    "campaign": {
        "out": DOCS / "rerun_campaign.png",
        "areas": {
            "alpha against Mach": ((0.0, 0.04, 0.68, 0.61), {"blue": 3000, "red": 1500, "green": 150}),
            "alpha against time": ((0.0, 0.63, 0.68, 0.97), {"blue": 600, "red": 800}),
            "histograms": ((0.69, 0.37, 1.0, 0.97), {"green": 3000}),
        },
        "plot": "/campaign/alpha_mach",
        "time_plot_centre": (550, 800),
    },
}


class ScreenshotError(RuntimeError):
    """What failed, in one line."""


# --- chromium -------------------------------------------------------------------------------------


def chromium_path(install: bool = False) -> str | None:
    """Debian's chromium binary; with install=True apt-get installs it if missing (root only)."""
    found = shutil.which("chromium")
    if found or not install:
        return found
    if os.geteuid() != 0:
        raise ScreenshotError(
            "chromium is not installed and this is not root: run "
            "`apt-get update && apt-get install -y chromium` as root"
        )
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "--no-install-recommends", "chromium"]):
        done = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
            raise ScreenshotError(f"`{' '.join(cmd)}` failed with status {done.returncode}: {last}")
    found = shutil.which("chromium")
    if not found:
        raise ScreenshotError("apt-get installed chromium but there is no `chromium` on PATH")
    return found


class HeadlessChromium:
    """Headless Chromium driven over the DevTools protocol on a pipe (--remote-debugging-pipe:
    commands on the child's fd 3, replies on fd 4, NUL-separated JSON). No extra packages."""

    def __init__(self, binary: str | None = None, window=WINDOW, extra_flags=()):
        self.binary = binary or chromium_path() or "chromium"
        self.window = window
        self.extra_flags = list(extra_flags)
        self.events: list[dict] = []
        self._id = 0
        self._buf = b""
        self.process = None
        self.session = None
        self._profile = None

    def __enter__(self):
        self._profile = tempfile.mkdtemp(prefix="siad-chromium-")
        cmd_r, cmd_w = os.pipe()
        resp_r, resp_w = os.pipe()

        def child_fds():  # runs in the child: its fd 3 reads our commands, fd 4 carries replies
            a, b = os.dup(cmd_r), os.dup(resp_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self._stderr = tempfile.TemporaryFile(mode="w+")
        args = [
            self.binary,
            *CHROMIUM_FLAGS,
            *self.extra_flags,
            f"--user-data-dir={self._profile}",
            f"--window-size={self.window[0]},{self.window[1]}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        self.process = subprocess.Popen(
            args,
            preexec_fn=child_fds,
            close_fds=False,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._stderr,
        )
        os.close(cmd_r)
        os.close(resp_w)
        self._w, self._r = cmd_w, resp_r
        targets = self.send("Target.getTargets")["targetInfos"]
        page = next((t for t in targets if t["type"] == "page"), None)
        if page is None:
            page = {"targetId": self.send("Target.createTarget", {"url": "about:blank"})["targetId"]}
        self.session = self.send("Target.attachToTarget", {"targetId": page["targetId"], "flatten": True})[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log"):
            self.send(f"{domain}.enable", session=self.session)
        self.send(
            "Emulation.setDeviceMetricsOverride",
            {"width": self.window[0], "height": self.window[1], "deviceScaleFactor": 1, "mobile": False},
            session=self.session,
        )
        return self

    def __exit__(self, *exc):
        try:
            if self.process and self.process.poll() is None:
                try:
                    self.send("Browser.close", timeout=5)
                except Exception:
                    pass
                try:
                    self.process.wait(10)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait(10)
        finally:
            for fd in (getattr(self, "_w", None), getattr(self, "_r", None)):
                if fd is not None:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
            shutil.rmtree(self._profile, ignore_errors=True)
        return False

    # protocol ------------------------------------------------------------------------------------
    def send(
        self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 30.0
    ):
        self._id += 1
        message = {"id": self._id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._w, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read(deadline - time.monotonic())
            if reply is None:
                raise ScreenshotError(f"chromium did not answer {method} within {timeout:g} s")
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise ScreenshotError(f"chromium refused {method}: {reply['error'].get('message')}")
                return reply.get("result", {})
            self.events.append(reply)

    def _read(self, timeout: float):
        while b"\0" not in self._buf:
            if timeout <= 0:
                return None
            ready, _, _ = select.select([self._r], [], [], timeout)
            if not ready:
                return None
            chunk = os.read(self._r, 1 << 20)
            if not chunk:
                raise ScreenshotError(f"chromium exited (status {self.process.poll()}): {self.stderr_tail()}")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def pump(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            event = self._read(left)
            if event is not None:
                self.events.append(event)

    # page ------------------------------------------------------------------------------------------
    def navigate(self, url: str) -> None:
        self.send("Page.navigate", {"url": url}, session=self.session)

    def evaluate(self, expression: str):
        result = self.send(
            "Runtime.evaluate", {"expression": expression, "returnByValue": True}, session=self.session
        )
        return result.get("result", {}).get("value")

    def screenshot(self) -> bytes:
        return base64.b64decode(
            self.send("Page.captureScreenshot", {"format": "png"}, session=self.session)["data"]
        )

    def console(self) -> list[str]:
        """Console messages, exceptions and log entries of the page so far (debug output dropped)."""
        lines = []
        for event in self.events:
            method, params = event.get("method"), event.get("params", {})
            if method == "Runtime.consoleAPICalled" and params.get("type") not in ("debug",):
                text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
                lines.append(f"console.{params.get('type')}: {text.strip()[:300]}")
            elif method == "Runtime.exceptionThrown":
                details = params.get("exceptionDetails", {})
                lines.append(
                    f"exception: {details.get('exception', {}).get('description', details.get('text'))}"[:300]
                )
            elif method == "Log.entryAdded":
                entry = params.get("entry", {})
                lines.append(f"log.{entry.get('level')}: {entry.get('text', '')[:300]}")
        return lines

    def stderr_tail(self) -> str:
        self._stderr.seek(0)
        lines = [line for line in self._stderr.read().splitlines() if line.strip() and "dbus" not in line]
        return lines[-1] if lines else "(no output)"


# --- the image ------------------------------------------------------------------------------------


def _image(png: bytes):
    import numpy as np
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)


def _near(region, rgb, tol=40) -> int:
    import numpy as np

    return int((np.abs(region - np.array(rgb)).sum(axis=2) < tol).sum())


def plot_drawn(png: bytes) -> dict:
    """Is the alpha plot drawn? Statistics of the alpha view (top-left of the default blueprint):
    luminance spread, and pixels of the true-alpha and limit-line colours."""
    image = _image(png)
    h, w, _ = image.shape
    region = image[int(0.06 * h) : int(0.45 * h), int(0.01 * w) : int(0.74 * w)]
    luminance = region.mean(axis=2)
    stats = {
        "size": [w, h],
        "region_std": float(luminance.std()),
        "alpha_pixels": _near(region, ALPHA_RGB),
        "limit_pixels": _near(region, LIMIT_RGB),
    }
    stats["drawn"] = stats["region_std"] > 8.0 and stats["alpha_pixels"] > 500 and stats["limit_pixels"] > 100
    return stats


def colour_counts(region) -> dict:
    """Pixels of every COLOUR_CLASSES class in an image region."""
    r, g, b = (region[:, :, i].astype(int) for i in range(3))
    return {name: int(test(r, g, b).sum()) for name, test in COLOUR_CLASSES.items()}


def view_stats(png: bytes, view: str, areas_wanted=None) -> dict:
    """Every plot area of VIEWS[view] (or those named in areas_wanted): contrast and pixels of
    its colour classes; drawn if all reach their minimum (set at about a third of what a drawn
    view shows here)."""
    image = _image(png)
    h, w, _ = image.shape
    areas = {}
    for name, ((left, top, right, bottom), wanted) in VIEWS[view]["areas"].items():
        if areas_wanted is not None and name not in areas_wanted:
            continue
        region = image[int(top * h) : int(bottom * h), int(left * w) : int(right * w)]
        counts = colour_counts(region)
        std = float(region.mean(axis=2).std())
        drawn = std > 8.0 and all(counts[c] >= n for c, n in wanted.items())
        areas[name] = {"std": round(std, 1), **{c: counts[c] for c in wanted}, "drawn": drawn}
    return {"size": [w, h], "areas": areas, "drawn": all(a["drawn"] for a in areas.values())}


# --- reading labels back from the pixels (module docstring) ----------------------------------------

INK = 0.45  # a pixel is text where it is at least this far from the box towards the text colour
MATCH, MARGIN = 0.85, 0.03


def label_boxes(png: bytes, region=None) -> list[dict]:
    """The label boxes in region (fractions), merged across lines drawn through them: x, y, w, h
    (pixels), color (the text's RGB), ink (float map in [0, 1])."""
    import numpy as np
    from scipy import ndimage

    image = _image(png)
    h, w, _ = image.shape
    left, top, right, bottom = region or (0.0, 0.0, 1.0, 1.0)
    y0, x0 = int(top * h), int(left * w)
    sub = image[y0 : int(bottom * h), x0 : int(right * w)]
    box = np.array(LABEL_BOX_RGB)
    labels, _ = ndimage.label(np.all(sub == box, axis=2))
    found = []
    for index, sl in enumerate(ndimage.find_objects(labels), 1):
        bh, bw = sl[0].stop - sl[0].start, sl[1].stop - sl[1].start
        if not (12 <= bh <= 40 and bw >= 8) or (labels[sl] == index).sum() < 0.5 * bh * bw:
            continue
        found.append([x0 + sl[1].start, y0 + sl[0].start, bw, bh])
    found.sort(key=lambda b: (b[1], b[0]))
    merged: list[list[int]] = []
    for b in found:  # a grid or leader line drawn across a box splits its fill: join the parts
        last = merged[-1] if merged else None
        if (
            last
            and abs(last[1] - b[1]) <= 1
            and abs(last[3] - b[3]) <= 1
            and 0 <= b[0] - (last[0] + last[2]) <= 3
        ):
            last[2] = b[0] + b[2] - last[0]
        else:
            merged.append(list(b))
    out = []
    for x, y, bw, bh in merged:
        crop = image[y : y + bh, x : x + bw].astype(float)
        far = np.abs(crop - box).sum(axis=2) > 150
        if far.sum() < 4:
            continue
        colours, counts = np.unique(crop[far].reshape(-1, 3), axis=0, return_counts=True)
        colour = colours[np.argmax(counts)]
        d = colour - box
        ink = np.clip(((crop - box) @ d) / float(d @ d), 0.0, 1.0)
        out.append({"x": x, "y": y, "w": bw, "h": bh, "color": tuple(int(c) for c in colour), "ink": ink})
    return out


def glyphs(box: dict) -> list[dict]:
    """The glyphs of a label box: runs of inked columns, each with the line's full height."""
    import numpy as np

    mask = box["ink"] > INK
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return []
    columns = np.r_[mask.any(axis=0), False]
    out, start = [], None
    for i, inked in enumerate(columns):
        if inked and start is None:
            start = i
        elif not inked and start is not None:
            out.append(
                {
                    "x": start,
                    "w": i - start,
                    "ink": box["ink"][max(rows[0] - 1, 0) : rows[-1] + 2, max(start - 1, 0) : i + 1],
                }
            )
            start = None
    return out


def _similarity(a, b) -> float:
    """Normalized cross-correlation of two glyph ink maps at their best integer offset."""
    import numpy as np
    from scipy import ndimage

    a, b = ndimage.gaussian_filter(a, 0.6), ndimage.gaussian_filter(b, 0.6)
    height, width = max(a.shape[0], b.shape[0]) + 2, max(a.shape[1], b.shape[1]) + 2
    big = np.zeros((height, width))
    big[1 : 1 + a.shape[0], 1 : 1 + a.shape[1]] = a
    norm_a = float((big * big).sum())
    best = 0.0
    for dy in range(height - b.shape[0] + 1):
        for dx in range(width - b.shape[1] + 1):
            other = np.zeros((height, width))
            other[dy : dy + b.shape[0], dx : dx + b.shape[1]] = b
            den = (norm_a * float((other * other).sum())) ** 0.5
            if den:
                best = max(best, float((big * other).sum()) / den)
    return best


def glyph_templates(boxes: list[dict], texts: list[str]) -> dict:
    """char -> glyph ink maps, from the boxes (left to right, or top to bottom) showing texts."""
    templates: dict = {}
    for box, text in zip(boxes, texts):
        gs = glyphs(box)
        if len(gs) == len(text):
            for g, ch in zip(gs, text):
                templates.setdefault(ch, []).append(g["ink"])
    return templates


def read_box(box: dict, templates: dict) -> str:
    """A label box's text: each glyph as its best template's character, else "?"; gaps of
    more than 4 px as spaces."""
    text, previous = "", None
    for g in glyphs(box):
        if previous is not None and g["x"] - previous > 4:
            text += " "
        scores = sorted(
            ((max(_similarity(g["ink"], t) for t in ts), ch) for ch, ts in templates.items()), reverse=True
        )
        best, ch = scores[0] if scores else (0.0, "?")
        second = scores[1][0] if len(scores) > 1 else 0.0
        text += ch if best >= MATCH and best - second >= MARGIN else "?"
        previous = g["x"] + g["w"]
    return text


def _rows(boxes, key):
    """Boxes grouped by key(box) // 4 (a row by top edge, a column by centre)."""
    rows: dict = {}
    for b in boxes:
        rows.setdefault(int(key(b)) // 4, []).append(b)
    return rows.values()


def read_labels(
    png: bytes, region, x_ticks: list[str], y_ticks: list[str], wanted: list[tuple[str, tuple]]
) -> dict:
    """Read the labels `wanted` ((logged text, RGB)) in region; see the module docstring.

    Returns {"checked": [(text, number read, digits checked)], "missing": [(text, numbers)],
    "templates": chars known}."""
    boxes = label_boxes(png, region)
    # the tick rows: the row (column) of boxes whose glyph counts match the tick texts
    x_row = max(_rows(boxes, lambda b: b["y"]), key=len, default=[])
    x_row = sorted((b for b in x_row if len(glyphs(b)) in {len(t) for t in x_ticks}), key=lambda b: b["x"])
    y_col = max(_rows(boxes, lambda b: b["x"] + b["w"] / 2), key=len, default=[])
    y_col = sorted((b for b in y_col if len(glyphs(b)) in {len(t) for t in y_ticks}), key=lambda b: b["y"])
    templates = glyph_templates(x_row, x_ticks) if len(x_row) == len(x_ticks) else {}
    if len(y_col) == len(y_ticks):
        for ch, maps in glyph_templates(y_col, y_ticks).items():
            templates.setdefault(ch, []).extend(maps)
    result: dict = {"checked": [], "missing": [], "templates": "".join(sorted(templates))}
    for text, rgb in wanted:
        numbers = re.findall(r"-?\d+\.\d+|\d+", text)
        readable = [n for n in numbers if all(c in templates for c in n)]
        candidates = [b for b in boxes if sum(abs(a - c) for a, c in zip(b["color"], rgb)) < 30]
        reads = [read_box(b, templates) for b in candidates]
        hit = [n for n in readable if any(n in r for r in reads)]
        if readable and len(hit) == len(readable):
            result["checked"].append((text, hit, "".join(sorted(set("".join(hit))))))
        else:
            result["missing"].append((text, readable, reads))
    return result


def recording_labels(rrd: Path, plot: str) -> tuple[list[str], list[str], list[tuple[str, tuple]]]:
    """From a recording: the 2D plot's x tick texts (left to right), y tick texts (top to
    bottom) and the labels to read ((text, RGB) of the markers' labels, or else the limit's)."""
    from rerun.chunk import RrdReader

    def static(entity, component):
        value = None
        for chunk in RrdReader(str(rrd)).stream().filter(content=entity, is_static=True).to_chunks():
            batch = chunk.to_record_batch()
            if chunk.entity_path == entity and component in batch.schema.names:
                value = batch.column(component).to_pylist()[-1]
        return value

    def rgb(packed):
        return ((packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255)

    ticks = []
    for axis, key in (("x_ticks", 0), ("y_ticks", 1)):
        labels = static(f"{plot}/axes/{axis}", "Points2D:labels") or []
        positions = static(f"{plot}/axes/{axis}", "Points2D:positions") or []
        ticks.append([text for _, text in sorted(zip((p[key] for p in positions), labels))])
    wanted = []
    entities = {c.entity_path for c in RrdReader(str(rrd)).stream().filter(content=f"{plot}/**").to_chunks()}
    for entity in sorted(entities):
        if entity.endswith("/events/alpha_limit_exceeded/label"):
            text = static(entity, "Points2D:labels")[0]
            wanted.append((text, rgb(static(entity, "Points2D:colors")[0])))
    if not wanted:  # no marker labels (a campaign): the requirement and limit labels
        for entity in (f"{plot}/requirements/labels", f"{plot}/limit/labels"):
            texts, colours = static(entity, "Points2D:labels") or [], static(entity, "Points2D:colors") or []
            wanted += [(text, rgb(colours[min(i, len(colours) - 1)])) for i, text in enumerate(texts[:1])]
    return ticks[0], ticks[1], wanted


def capture(
    url: str,
    out: Path | None = None,
    *,
    timeout: float = 120.0,
    settle: float = 3.0,
    chromium: str | None = None,
    view: str = "nominal",
    labels=None,
) -> tuple[bytes, dict, list[str]]:
    """Open url in headless Chromium and return (png, stats, console) once every plot area of
    `view` is drawn and two captures `settle` s apart agree; labels: (x_ticks, y_ticks, wanted)
    to read back (recording_labels), reported in stats["labels"]. Raises ScreenshotError saying
    what failed (the last capture kept as OUT.failed.png)."""
    with HeadlessChromium(chromium) as browser:
        browser.navigate(url)
        deadline = time.monotonic() + timeout
        previous, png, stats = None, b"", {}
        while time.monotonic() < deadline:
            browser.pump(settle)
            png = browser.screenshot()
            stats = view_stats(png, view)
            stats["alpha_plot"] = plot_drawn(png)
            if stats["drawn"] and previous == stats["areas"]:
                if labels is not None:
                    region = VIEWS[view]["areas"]["alpha against Mach"][0]
                    stats["labels"] = read_labels(png, region, *labels)
                    if stats["labels"]["missing"]:
                        _keep_failed(out, png)
                        raise ScreenshotError(
                            f"{view}: label(s) not read back from the picture: {stats['labels']['missing']} "
                            f"(glyph templates for {stats['labels']['templates']!r})"
                        )
                if out is not None:
                    out.parent.mkdir(parents=True, exist_ok=True)
                    out.write_bytes(png)
                return png, stats, browser.console()
            previous = stats["areas"] if stats["drawn"] else None
        probe = browser.evaluate(
            "JSON.stringify({webgl2: !!document.createElement('canvas').getContext('webgl2'),"
            " webgl: !!document.createElement('canvas').getContext('webgl'), webgpu: !!navigator.gpu,"
            " canvases: document.querySelectorAll('canvas').length,"
            " text: document.body.innerText.slice(0, 200)})"
        )
        errors = [
            line for line in browser.console() if "error" in line.lower() or "exception" in line.lower()
        ]
        _keep_failed(out, png)
        raise ScreenshotError(
            f"the {view} view was not drawn within {timeout:g} s: {stats.get('areas')}; "
            f"page {probe}; console errors: {errors[-5:] or 'none'}"
        )


def _keep_failed(out: Path | None, png: bytes) -> None:
    if out is not None and png:
        failed = out.with_name(out.stem + ".failed.png")
        failed.parent.mkdir(parents=True, exist_ok=True)
        failed.write_bytes(png)


# --- serving ------------------------------------------------------------------------------------


def siad_sim() -> list[str]:
    return [sys.executable, "-m", "siad_sim_nodes.cli"]


def replay_command() -> list[str]:
    """`siad-sim replay` as a command."""
    return [*siad_sim(), "replay"]


def free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class serve_replay:
    """`siad-sim replay BAG [BAG ...] --web [--rrd RRD]` as a child process; `.url` once it
    prints the viewer's URL."""

    URL = re.compile(r"web viewer at (http://127\.0\.0\.1:\d+/\S*)")

    def __init__(
        self,
        bag,
        *,
        web_port: int | None = None,
        grpc_port: int | None = None,
        timeout: float = 120.0,
        rrd=None,
    ):
        self.bags = [Path(b) for b in (bag if isinstance(bag, (list, tuple)) else [bag])]
        self.bag = self.bags[0]
        self.rrd = rrd
        self.web_port = web_port or free_port()
        self.grpc_port = grpc_port or free_port()
        self.timeout = timeout
        self.url = None
        self.process = None
        self.output: list[str] = []

    def __enter__(self):
        cmd = [*replay_command(), *map(str, self.bags), "--web", "--web-port", str(self.web_port)]
        cmd += ["--grpc-port", str(self.grpc_port)] + (["--rrd", str(self.rrd)] if self.rrd else [])
        self.process = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT
        )
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.process.stdout], [], [], 0.5)
            if ready:
                line = self.process.stdout.readline()
                if not line:
                    break
                self.output.append(line.rstrip())
                match = self.URL.search(line)
                if match:
                    self.url = match.group(1)
                    return self
        self.__exit__()
        raise ScreenshotError(
            f"`{' '.join(cmd[2:])}` did not serve a web viewer (exit status "
            f"{self.process.poll()}): {' | '.join(self.output[-3:]) or 'no output'}"
        )

    def __exit__(self, *exc):
        import signal

        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
        if self.process is not None and self.process.stdout:
            self.output += [line.rstrip() for line in self.process.stdout.read().splitlines()]
            self.process.stdout.close()
        return False


def _run(cmd: list[str], what: str, timeout: float = 1800) -> str:
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=timeout)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or done.stdout.strip().splitlines() or ["no output"])[-1]
        raise ScreenshotError(f"`{what}` failed with status {done.returncode}: {last}")
    print(done.stdout.strip(), flush=True)
    return done.stdout


def run_bag(folder: Path, scenario: str | None = None) -> Path:
    """Fly a scenario (default: the nominal mission) through the node graph; the run folder's bag."""
    out = folder / (Path(scenario).stem if scenario else "nominal")
    _run(
        [*siad_sim(), "run", *([scenario] if scenario else []), "--out", str(out), "--no-rrd"], "siad-sim run"
    )
    if not (out / "bag" / "metadata.yaml").is_file():
        raise ScreenshotError(f"`siad-sim run` wrote no bag in {out}")
    return out / "bag"


def fixture_bag(folder: Path, siad: str = "isotensoid", name: str = "fixture") -> Path:
    sys.path.insert(0, str(ROOT / "tests"))
    from bagfactory import write_run_bag

    return write_run_bag(folder / name / "bag", siad, t_end=30.0).path


OVERLAY_SCENARIOS = ("scenarios/graph/policy_alpha_guard.yaml", "scenarios/graph/policy_mach_target.yaml")
CAMPAIGN_SCENARIO = "scenarios/nominal_iso_noise.yaml"


def take(
    view: str,
    out: Path,
    tmp: Path,
    *,
    fixture: bool = False,
    runs: int = 200,
    timeout: float = 240.0,
    bags=None,
):
    """Make the recording of `view`, serve it, capture and check the picture; returns the stats."""
    from siad_sim_nodes.visualization.replay import WebViewerServer

    browser = chromium_path(install=True)
    rrd = tmp / f"{view}.rrd"
    if view == "campaign":
        if bags:
            raise ScreenshotError("the campaign view takes no recording: it runs its own campaign")
        _run(
            [
                *siad_sim(),
                "campaign",
                CAMPAIGN_SCENARIO,
                "--runs",
                str(runs),
                "--jobs",
                "2",
                "--out",
                str(tmp / "campaign"),
            ]
            + ["--rerun", str(rrd), "--no-progress"],
            "siad-sim campaign",
        )
        labels = recording_labels(rrd, VIEWS[view]["plot"])
        with WebViewerServer(web_port=free_port(), grpc_port=free_port(), files=[rrd]) as server:
            print(f"serving {rrd} at {server.url}", flush=True)
            _png, stats, _ = capture(
                server.url, out, timeout=timeout, chromium=browser, view=view, labels=labels
            )
        return stats
    if bags is None:
        if view == "nominal":
            bags = [fixture_bag(tmp) if fixture else run_bag(tmp)]
        elif fixture:
            bags = [
                fixture_bag(tmp, "isotensoid", "isotensoid"),
                fixture_bag(tmp, "tension_cone", "tension_cone"),
            ]
        else:
            bags = [run_bag(tmp, s) for s in OVERLAY_SCENARIOS]
    with serve_replay(bags, rrd=rrd) as served:
        print(f"serving {', '.join(map(str, bags))} at {served.url}", flush=True)
        labels = recording_labels(rrd, VIEWS[view]["plot"])
        _png, stats, _ = capture(served.url, out, timeout=timeout, chromium=browser, view=view, labels=labels)
    return stats


def render_fallback(bag: Path, out: Path) -> Path:
    """alpha history of the bag with matplotlib (same data as the Rerun recording)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from siad_sim_nodes.visualization import series as S
    from siad_sim_nodes.visualization.replay import open_recording, read_bag

    logger = S.RunLogger()
    read_bag(open_recording(bag), logger)
    trace = logger.trace()
    fig, ax = plt.subplots(figsize=(12, 4.5), dpi=120)
    ax.plot(trace.mach, trace.alpha_deg, color=[c / 255 for c in ALPHA_RGB], lw=1.0, label="alpha (true)")
    ax.plot(trace.mach, trace.envelope_deg, color="tab:green", lw=1.2, label="envelope")
    ax.plot(trace.mach, -trace.envelope_deg, color="tab:green", lw=1.2)
    for y in (10, -10):
        ax.axhline(y, color=[c / 255 for c in LIMIT_RGB], lw=1.2)
    ax.invert_xaxis()
    ax.set_xlabel("Mach number")
    ax.set_ylabel("alpha (deg)")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "views", nargs="*", metavar="VIEW", help=f"views to take: {', '.join(VIEWS)} (default: all)"
    )
    parser.add_argument(
        "--bag", action="append", type=Path, help="recording(s) to show instead of flying the runs"
    )
    parser.add_argument(
        "--fixture", action="store_true", help="fixture bags from the physics core, no ROS graph"
    )
    parser.add_argument("--out", type=Path, help="PNG to write (one view only; default: VIEWS[view]['out'])")
    parser.add_argument("--runs", type=int, default=200, help="campaign runs (default 200)")
    parser.add_argument("--timeout", type=float, default=240.0, help="seconds to wait for each view")
    parser.add_argument(
        "--fallback",
        action="store_true",
        help=f"if the browser cannot render, write {FALLBACK_OUT} with matplotlib",
    )
    args = parser.parse_args(argv)
    unknown = [v for v in args.views if v not in VIEWS]
    if unknown:
        parser.error(f"unknown view(s) {', '.join(unknown)}; accepted are {', '.join(VIEWS)}")
    views = args.views or (
        ["overlay"] if args.bag and len(args.bag) > 1 else ["nominal"] if args.bag else list(VIEWS)
    )
    if args.out is not None and len(views) != 1:
        parser.error("--out goes with one view")
    status = 0
    with tempfile.TemporaryDirectory(prefix="siad-shot-") as tmp:
        for view in views:
            out = args.out or VIEWS[view]["out"]
            try:
                stats = take(
                    view,
                    out,
                    Path(tmp),
                    fixture=args.fixture,
                    runs=args.runs,
                    timeout=args.timeout,
                    bags=args.bag,
                )
                checked = [
                    f"{text!r}: read {numbers}"
                    for text, numbers, _ in stats.get("labels", {}).get("checked", [])
                ]
                areas = {name: a["drawn"] for name, a in stats["areas"].items()}
                print(
                    f"wrote {out}: plot areas drawn {areas}; labels {'; '.join(checked) or 'none'}",
                    flush=True,
                )
            except ScreenshotError as exc:
                print(f"screenshot of {view} failed: {exc}", file=sys.stderr)
                status = 1
                if args.fallback and args.bag:
                    print(f"wrote {render_fallback(args.bag[0], FALLBACK_OUT)} (matplotlib, same recording)")
    return status


if __name__ == "__main__":
    sys.exit(main())
