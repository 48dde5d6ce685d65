#!/usr/bin/env python3
"""Screenshot of the Rerun web viewer showing a run's alpha history, taken in headless Chromium.

    tools/env.sh .venv/bin/python tools/screenshot_rerun.py [BAG | --fixture] [--out docs/rerun_alpha.png]

It installs Debian's chromium if it is missing (apt-get; needs root), starts
`siad-sim replay BAG --web` on 127.0.0.1 (without BAG it first flies the nominal mission with
`siad-sim run --no-rrd` into a temporary folder and shows that run's bag; --fixture shows a
bag written by tests/bagfactory.py from the physics core instead), opens the viewer in headless
Chromium (software WebGL: SwiftShader) over the DevTools protocol on a pipe, waits until the
alpha plot is drawn and stable, and saves the screenshot. It exits 0 and prints the path on
success; otherwise it prints exactly what failed and exits 1. With --fallback it then renders
docs/alpha_history.png from the same bag with matplotlib instead.

The functions (chromium_path, HeadlessChromium, serve_replay, plot_drawn) are also used by
tests/test_browser.py.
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
DEFAULT_OUT = ROOT / "docs" / "rerun_alpha.png"
FALLBACK_OUT = ROOT / "docs" / "alpha_history.png"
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
LIMIT_RGB = (214, 39, 40)  # series.LINES["/alpha/limit/upper"]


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


def plot_drawn(png: bytes) -> dict:
    """Is the alpha plot drawn? Statistics of the alpha view (top-left of the default blueprint):
    luminance spread, and pixels of the true-alpha and limit-line colours."""
    import numpy as np
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)
    h, w, _ = image.shape
    region = image[int(0.06 * h) : int(0.45 * h), int(0.01 * w) : int(0.74 * w)]

    def near(rgb, tol=40):
        return int((np.abs(region - np.array(rgb)).sum(axis=2) < tol).sum())

    luminance = region.mean(axis=2)
    stats = {
        "size": [w, h],
        "region_std": float(luminance.std()),
        "alpha_pixels": near(ALPHA_RGB),
        "limit_pixels": near(LIMIT_RGB),
    }
    stats["drawn"] = stats["region_std"] > 8.0 and stats["alpha_pixels"] > 500 and stats["limit_pixels"] > 100
    return stats


def capture(
    url: str,
    out: Path | None = None,
    *,
    timeout: float = 120.0,
    settle: float = 3.0,
    chromium: str | None = None,
) -> tuple[bytes, dict, list[str]]:
    """Open url in headless Chromium and return (png, plot_drawn stats, console) once the plot is
    drawn and two captures `settle` s apart agree; raise ScreenshotError saying what failed."""
    with HeadlessChromium(chromium) as browser:
        browser.navigate(url)
        deadline = time.monotonic() + timeout
        previous, png, stats = None, b"", {}
        while time.monotonic() < deadline:
            browser.pump(settle)
            png = browser.screenshot()
            stats = plot_drawn(png)
            if stats["drawn"] and previous is not None and previous["alpha_pixels"] == stats["alpha_pixels"]:
                if out is not None:
                    out.parent.mkdir(parents=True, exist_ok=True)
                    out.write_bytes(png)
                return png, stats, browser.console()
            previous = stats if stats["drawn"] else None
        probe = browser.evaluate(
            "JSON.stringify({webgl2: !!document.createElement('canvas').getContext('webgl2'),"
            " webgl: !!document.createElement('canvas').getContext('webgl'), webgpu: !!navigator.gpu,"
            " canvases: document.querySelectorAll('canvas').length,"
            " text: document.body.innerText.slice(0, 200)})"
        )
        errors = [
            line for line in browser.console() if "error" in line.lower() or "exception" in line.lower()
        ]
        if out is not None:  # keep what it showed, for the record
            failed = out.with_name(out.stem + ".failed.png")
            failed.parent.mkdir(parents=True, exist_ok=True)
            failed.write_bytes(png)
        raise ScreenshotError(
            f"the alpha plot was not drawn within {timeout:g} s: plot region {stats}; "
            f"page {probe}; console errors: {errors[-5:] or 'none'}"
        )


# --- siad-sim replay --web ------------------------------------------------------------------------


def replay_command() -> list[str]:
    """`siad-sim replay` as a command."""
    return [sys.executable, "-m", "siad_sim_nodes.cli", "replay"]


def free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class serve_replay:
    """`siad-sim replay BAG --web` as a child process; `.url` once it prints the viewer's URL."""

    URL = re.compile(r"web viewer at (http://127\.0\.0\.1:\d+/\S*)")

    def __init__(
        self, bag, *, web_port: int | None = None, grpc_port: int | None = None, timeout: float = 120.0
    ):
        self.bag = Path(bag)
        self.web_port = web_port or free_port()
        self.grpc_port = grpc_port or free_port()
        self.timeout = timeout
        self.url = None
        self.process = None
        self.output: list[str] = []

    def __enter__(self):
        cmd = [
            *replay_command(),
            str(self.bag),
            "--web",
            "--web-port",
            str(self.web_port),
            "--grpc-port",
            str(self.grpc_port),
        ]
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


def run_bag(folder: Path) -> Path:
    """Fly the nominal mission through the node graph; the bag of that run."""
    out = folder / "run"
    cmd = [sys.executable, "-m", "siad_sim_nodes.cli", "run", "--out", str(out), "--no-rrd"]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=1800)
    if done.returncode != 0 or not (out / "bag" / "metadata.yaml").is_file():
        last = (done.stderr.strip().splitlines() or done.stdout.strip().splitlines() or ["no output"])[-1]
        raise ScreenshotError(f"`siad-sim run` failed with status {done.returncode}: {last}")
    print(done.stdout.strip(), flush=True)
    return out / "bag"


def fixture_bag(folder: Path) -> Path:
    sys.path.insert(0, str(ROOT / "tests"))
    from bagfactory import write_run_bag

    return write_run_bag(folder / "bag").path


def render_fallback(bag: Path, out: Path) -> Path:
    """alpha history of the bag with matplotlib (same data as the Rerun recording)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from siad_sim_nodes.interface import topics as T
    from siad_sim_nodes.recording import open_bag
    from siad_sim_nodes.visualization.series import stamp_ns

    bag_ = open_bag(bag, verify=True, required={T.PITCH: T.TYPES[T.PITCH]})
    t, a, e = [], [], []
    for _message, msg in bag_.decoded_messages([T.PITCH]):
        t.append(stamp_ns(msg) / 1e9)
        a.append(msg.alpha_deg)
        e.append(msg.alpha_envelope_deg)
    t, a, e = map(np.asarray, (t, a, e))
    fig, ax = plt.subplots(figsize=(12, 4.5), dpi=120)
    ax.plot(t, a, color=np.array(ALPHA_RGB) / 255, lw=1.0, label="alpha (true)")
    ax.plot(t, e, color="tab:green", lw=1.2, label="envelope")
    ax.plot(t, -e, color="tab:green", lw=1.2)
    for y in (10, -10):
        ax.axhline(y, color=np.array(LIMIT_RGB) / 255, lw=1.2)
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("alpha (deg)")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", nargs="?", help="recording to show (default: fly a nominal `siad-sim run`)")
    parser.add_argument(
        "--fixture",
        action="store_true",
        help="show a fixture bag written from the physics core (tests/bagfactory.py)",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"PNG to write (default {DEFAULT_OUT})")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for the plot")
    parser.add_argument(
        "--fallback",
        action="store_true",
        help=f"if the browser cannot render, write {FALLBACK_OUT} with matplotlib instead",
    )
    args = parser.parse_args(argv)
    bag = None
    with tempfile.TemporaryDirectory(prefix="siad-shot-") as tmp:
        try:
            if args.bag:
                bag = Path(args.bag)
            else:
                bag = fixture_bag(Path(tmp)) if args.fixture else run_bag(Path(tmp))
            browser = chromium_path(install=True)
            with serve_replay(bag) as served:
                print(f"serving {bag} at {served.url}", flush=True)
                _png, stats, _console = capture(served.url, args.out, timeout=args.timeout, chromium=browser)
            print(f"wrote {args.out} ({stats})")
            return 0
        except ScreenshotError as exc:
            print(f"screenshot failed: {exc}", file=sys.stderr)
            if args.fallback and bag is not None:
                print(f"wrote {render_fallback(bag, FALLBACK_OUT)} (matplotlib, same recording)")
            return 1


if __name__ == "__main__":
    sys.exit(main())
