"""Bag → Rerun: turn a siad-sim recording into a Rerun recording on the `sim_time` timeline.

    from siad_sim_nodes.visualization import replay_bag
    result = replay_bag("runs/x/bag", rrd_path="runs/x/run.rrd")        # headless .rrd
    replay_bag("runs/x/bag", spawn=True)                                 # native viewer
    replay_bag("runs/x/bag", connect="127.0.0.1:9876")                   # a running viewer
    replay_bag("runs/x/bag", web=True, web_port=9090)                    # web viewer, blocks

The file is reproducible: its recording id is derived from the bag's bytes, there is no
wall-clock `log_time` timeline and no wall-clock recording properties, so replaying the same
bag twice gives recordings that `rerun rrd compare` finds equal. What is logged where is in
series.py; the layout in blueprint.py.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

from ..errors import BagError, ConfigurationError, SiadSimError
from ..interface import topics as T
from ..recording import BagReader, TypestoreDecoderFactory, open_bag
from . import series as S
from .blueprint import RunLayout, default_blueprint
from .sinks import RecordingSinks
from .trace import alpha_range_deg

DEFAULT_WEB_PORT = 9090
DEFAULT_GRPC_PORT = 9876
LOCALHOST = "127.0.0.1"
STOP_GRACE_S = 3.0
"""How long WebViewerServer.stop() waits after SIGTERM before SIGKILL."""
PR_SET_PDEATHSIG = 1


@dataclass
class ReplayResult:
    bag: Path
    rrd: Path | None  # the .rrd written (None if only streamed)
    recording_id: str
    counts: dict = field(default_factory=dict)  # topic -> messages logged (of every recording)
    url: str | None = None  # web viewer URL (web=True)
    bags: list = field(default_factory=list)  # every recording replayed, in order

    @property
    def alpha_samples(self) -> int:
        from ..interface import topics as T

        return self.counts.get(T.PITCH, 0)


def grpc_url(address: str) -> str:
    """A viewer address as a Rerun gRPC URL: PORT, HOST:PORT or rerun[+http[s]]://HOST:PORT/proxy."""
    text = str(address).strip()
    if text.startswith(("rerun://", "rerun+http://", "rerun+https://")):
        if not text.rstrip("/").endswith("/proxy"):
            raise ConfigurationError(
                f"{address!r}: a Rerun URL must end in /proxy, e.g. rerun+http://127.0.0.1:9876/proxy"
            )
        return text
    host, _, port = text.rpartition(":")
    host = host or LOCALHOST
    if not port.isdigit() or not 0 < int(port) < 65536 or (host and any(c in host for c in "/ ")):
        raise ConfigurationError(
            f"{address!r} is not a viewer address; accepted is PORT, HOST:PORT or "
            "rerun+http://HOST:PORT/proxy"
        )
    return f"rerun+http://{host}:{int(port)}/proxy"


def web_viewer_url(web_port: int, grpc_port: int, host: str = LOCALHOST) -> str:
    proxy = f"rerun+http://{host}:{grpc_port}/proxy"
    return f"http://{host}:{web_port}/?url={quote(proxy, safe='')}"


def _alpha_limit(bag: BagReader, alpha_limit_deg) -> float:
    value = alpha_limit_deg if alpha_limit_deg is not None else bag.custom_data.get("alpha_limit_deg")
    if value is None:
        return S.DEFAULT_ALPHA_LIMIT_DEG
    try:
        value = float(value)
    except (TypeError, ValueError):
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value < 90.0):
        raise ConfigurationError(f"alpha limit {value!r}: accepted is a number of degrees in (0, 90)")
    return value


def open_recording(path) -> BagReader:
    """Open a recording: a rosbag2 folder, an .mcap file, or a run folder holding `bag/`."""
    path = Path(path)
    if path.is_dir() and not (path / "metadata.yaml").exists() and (path / "bag" / "metadata.yaml").is_file():
        path = path / "bag"
    return open_bag(
        path,
        verify=True,
        required={T.PITCH: T.TYPES[T.PITCH]},
        decoder_factories=[TypestoreDecoderFactory()],
    )


def read_bag(bag: BagReader, logger: S.RunLogger) -> dict:
    """Feed every message of `bag` that `logger` plots to it, in log-time order (the one place
    that reads a recording's messages); returns topic -> messages read."""
    for message, msg in bag.decoded_messages(logger.topics):
        topic = message.topic
        try:
            logger.add(topic, msg)
        except (AttributeError, TypeError, ValueError) as exc:
            raise BagError(
                f"{bag.path}: a {topic} message does not have the fields siad-sim expects "
                f"({exc}); a recording of another version?"
            ) from None
    return {topic: n for topic, n in logger.counts.items() if topic in logger.topics}


def run_layout(loggers) -> RunLayout:
    """The views' ranges from recorded runs: +-alpha up to each parachute command, last sim time."""
    traces = [logger.trace() for logger in loggers]
    limit = max(logger.alpha_limit_deg for logger in loggers)
    end = max((tr.last_time_s or 0.0 for tr in traces), default=0.0)
    return RunLayout(alpha_half_deg=alpha_range_deg(traces, limit), end_time_s=end)


def send_run(rec, logger: S.RunLogger) -> None:
    """Send a logger's whole run: styles, alpha against Mach and the summary (static), then the
    columns. The static part is flushed first: rec.log() goes through the time-driven batcher,
    send_columns() does not, so this keeps the file's chunk order independent of timing."""
    logger.log_styles(rec)
    logger.draw_mach_plot(rec)
    rec.flush(timeout_sec=60.0)
    logger.flush(rec, final=True)


def log_bag(bag: BagReader, rec, *, alpha_limit_deg: float = S.DEFAULT_ALPHA_LIMIT_DEG) -> dict:
    """Log every message of `bag` that this project plots to the recording stream `rec`."""
    import rerun as rr

    logger = S.RunLogger(alpha_limit_deg)
    counts = read_bag(bag, logger)
    rr.send_recording_name(bag.name, recording=rec)
    send_run(rec, logger)
    return counts


def new_recording(recording_id: str, application_id: str = S.APPLICATION_ID):
    """A recording stream with a fixed id and no wall-clock data (reproducible files)."""
    import rerun as rr

    rec = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    return rec


def replay_bag(
    bag_path,
    rrd_path=None,
    spawn: bool = False,
    connect: str | None = None,
    web: bool = False,
    *,
    web_port: int = DEFAULT_WEB_PORT,
    grpc_port: int = DEFAULT_GRPC_PORT,
    alpha_limit_deg: float | None = None,
    on_serving=None,
    blueprint=None,
) -> ReplayResult:
    """Turn the recording at `bag_path` into a Rerun recording.

    rrd_path: write it to this .rrd file (with the default blueprint, its ranges from the data).
    spawn: also send it to a newly spawned native viewer; connect: to the viewer at this address
    (PORT, HOST:PORT or a rerun+http URL); web: serve it to the web viewer on 127.0.0.1
    (web_port for the page, grpc_port for the data; see WebViewerServer) and block until Ctrl-C
    or SIGTERM (either ends serving and returns normally). on_serving(url) is called once the
    whole recording is in the server, i.e. when a browser opening url sees all of it.
    At most one of spawn, connect and web. Raises BagError for bad recordings.
    """
    return replay_bags(
        [bag_path],
        rrd_path,
        spawn,
        connect,
        web,
        web_port=web_port,
        grpc_port=grpc_port,
        alpha_limit_deg=alpha_limit_deg,
        on_serving=on_serving,
        blueprint=blueprint,
    )


def replay_bags(
    bag_paths,
    rrd_path=None,
    spawn: bool = False,
    connect: str | None = None,
    web: bool = False,
    *,
    web_port: int = DEFAULT_WEB_PORT,
    grpc_port: int = DEFAULT_GRPC_PORT,
    alpha_limit_deg: float | None = None,
    on_serving=None,
    blueprint=None,
    notes: list[str] | None = None,
) -> ReplayResult:
    """replay_bag of one recording, or of several overlaid in one recording (overlay.py; notes:
    extra lines for its differences panel, e.g. `siad-sim compare`'s findings)."""
    import rerun as rr

    paths = list(bag_paths)
    if not paths:
        raise ConfigurationError("no recording given; accepted is one or more bag or run folders")
    if sum(bool(x) for x in (spawn, connect, web)) > 1:
        raise ConfigurationError("choose at most one of spawn, connect and web")
    connect_url = grpc_url(connect) if connect else None
    bags = [open_recording(p) for p in paths]
    limit = _alpha_limit(bags[0], alpha_limit_deg)
    rrd = Path(rrd_path) if rrd_path is not None else None
    if rrd is not None:
        _check_writable(rrd)
    if web:
        _check_port_free(web_port, "--web-port")
        _check_port_free(grpc_port, "--grpc-port")
    if spawn:
        check_display()
    if len(bags) == 1:
        logger = S.RunLogger(limit)
        counts = read_bag(bags[0], logger)
        blueprint = blueprint if blueprint is not None else default_blueprint(layout=run_layout([logger]))
        recording_id, name = bags[0].recording_id(), bags[0].name

        def send(rec):
            rr.send_recording_name(name, recording=rec)
            send_run(rec, logger)

    else:
        from .overlay import Overlay

        overlay = Overlay(bags, limit, notes=notes)
        counts = overlay.read()
        blueprint = blueprint if blueprint is not None else overlay.blueprint()
        recording_id, name = overlay.recording_id(), overlay.name
        send = overlay.send
    server = None
    try:
        rec = new_recording(recording_id)
        sinks = []
        if spawn:
            sinks.append(rr.GrpcSink(spawn_viewer(rec)))
        if connect:
            sinks.append(rr.GrpcSink(connect_url))
        if web:
            server = WebViewerServer(web_port=web_port, grpc_port=grpc_port).start()
            sinks.append(rr.GrpcSink(server.grpc_url))
        outputs = RecordingSinks(rec, rrd, sinks, default_blueprint=blueprint)
        try:
            send(rec)
            outputs.finish(timeout_sec=60.0)
        finally:
            rec.disconnect()
        result = ReplayResult(bag=bags[0].path, rrd=rrd, recording_id=recording_id, counts=counts)
        result.bags = [b.path for b in bags]
        if server is not None:
            result.url = server.url
            with _sigterm_as_interrupt():
                try:
                    if on_serving is not None:
                        on_serving(server.url)
                    status = server.wait()
                except KeyboardInterrupt:
                    status = None
            if status is not None:
                raise SiadSimError(
                    f"the rerun web viewer server stopped (exit status {status}): {server.tail()}"
                )
        return result
    finally:
        if server is not None:
            server.stop()


def check_display() -> None:
    """The native viewer needs a display: say so in one line instead of a viewer crash."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigurationError(
            "--spawn: no display (DISPLAY and WAYLAND_DISPLAY are unset), so the native "
            "Rerun viewer cannot open here; accepted here are --web (browser) or "
            "--connect ADDR"
        )


def spawn_viewer(rec) -> str:
    """Start a native viewer on a free local port (needs a display); returns its gRPC URL."""
    import rerun as rr

    port = _free_port()
    rr.spawn(
        port=port, connect=False, recording=rec, hide_welcome_screen=True, executable_path=rerun_executable()
    )
    return f"rerun+http://{LOCALHOST}:{port}/proxy"


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """While serving, SIGTERM ends the wait like Ctrl-C does (so the server is always stopped)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# --- web viewer ----------------------------------------------------------------------------------


def rerun_executable() -> str:
    """The `rerun` CLI binary of the installed rerun-sdk (same version as the SDK)."""
    try:
        import rerun_cli

        binary = Path(rerun_cli.__file__).with_name("rerun")
        if binary.is_file() and os.access(binary, os.X_OK):
            return str(binary)
    except ImportError:
        pass
    found = shutil.which("rerun")
    if found is None:
        raise SiadSimError("the rerun CLI is not installed (rerun-sdk provides it)")
    return found


class WebViewerServer:
    """The Rerun web viewer on 127.0.0.1: `rerun --serve-web --bind 127.0.0.1` as a child process,
    serving the viewer page on web_port and a gRPC proxy on grpc_port that buffers what SDKs log
    to it (`grpc_url`) for every browser that connects, also late ones.

    Why the CLI and not the SDK's `serve_grpc`/`serve_web_viewer`: in rerun-sdk 0.41 those bind
    0.0.0.0 (all interfaces) and take no bind address; the CLI's `--bind` does. And the proxy
    mode, not `rerun FILE.rrd --serve-web`: with a file argument the 0.41 server keeps one core
    busy at 100 % for as long as it serves (measured here), the proxy idles at 0 %.
    """

    def __init__(
        self,
        *,
        web_port: int = DEFAULT_WEB_PORT,
        grpc_port: int = DEFAULT_GRPC_PORT,
        startup_timeout: float = 60.0,
        server_memory_limit: str = "2GiB",
        files=(),
    ):
        self.web_port, self.grpc_port = int(web_port), int(grpc_port)
        self.url = web_viewer_url(self.web_port, self.grpc_port)
        self.grpc_url = f"rerun+http://{LOCALHOST}:{self.grpc_port}/proxy"
        self.startup_timeout = startup_timeout
        self.server_memory_limit = server_memory_limit
        self.files = [str(f) for f in files]  # .rrd files the server loads itself (file mode)
        self.process: subprocess.Popen | None = None
        self._log = None

    def start(self) -> WebViewerServer:
        _check_port_free(self.web_port, "--web-port")
        _check_port_free(self.grpc_port, "--grpc-port")
        self._log = tempfile.TemporaryFile(mode="w+")
        cmd = [
            rerun_executable(),
            *self.files,
            "--serve-web",
            "--bind",
            LOCALHOST,
            "--web-viewer-port",
            str(self.web_port),
            "--port",
            str(self.grpc_port),
            "--server-memory-limit",
            self.server_memory_limit,
            "--hide-welcome-screen",
        ]
        self.process = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # Ctrl-C in a terminal reaches us, and we stop the server
            preexec_fn=_die_with_parent(os.getpid()),
        )
        deadline = time.monotonic() + self.startup_timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise SiadSimError(
                    f"the rerun web viewer server exited with status {self.process.returncode}: {self.tail()}"
                )
            if _port_open(self.web_port) and _port_open(self.grpc_port):
                return self
            time.sleep(0.1)
        self.stop()
        raise SiadSimError(
            f"the rerun web viewer server did not listen on {LOCALHOST}:{self.web_port} and "
            f":{self.grpc_port} within {self.startup_timeout:g} s"
        )

    def tail(self) -> str:
        """The server's last line of output (for error messages)."""
        if self._log is None:
            return ""
        self._log.seek(0)
        lines = [line.strip() for line in self._log.read().splitlines() if line.strip()]
        return lines[-1] if lines else "(no output)"

    def wait(self) -> int:
        assert self.process is not None
        return self.process.wait()

    def stop(self, grace_s: float = STOP_GRACE_S) -> None:
        """SIGTERM, then SIGKILL after grace_s: the server only relays data we still have, so
        nothing is lost by not waiting for a graceful shutdown (it can take long under load)."""
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(grace_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        return False


def _die_with_parent(parent_pid: int):
    """A preexec_fn: the child gets SIGKILL when this process dies, even by SIGKILL (Linux
    PR_SET_PDEATHSIG; it fires when the forking thread ends, so start servers from the main
    thread), and exits at once if the parent is already gone."""

    def preexec():
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)

    return preexec


def _port_open(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.settimeout(0.5)
        return sock.connect_ex((LOCALHOST, port)) == 0


def _check_port_free(port: int, option: str) -> None:
    if not 0 < int(port) < 65536:
        raise ConfigurationError(f"{option} {port}: accepted is a port number in 1..65535")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((LOCALHOST, int(port)))
        except OSError:
            raise ConfigurationError(
                f"{option} {port}: {LOCALHOST}:{port} is in use; accepted is a free port"
            ) from None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((LOCALHOST, 0))
        return sock.getsockname()[1]


def check_rrd_output(path, option: str = "--rerun") -> None:
    """An .rrd output path given on the command line: a writable file ending in .rrd (checked
    before the work starts; a file that did not exist is not left behind)."""
    out = Path(path)
    if out.is_dir() or out.suffix != ".rrd":
        raise ConfigurationError(f"{option} {path}: accepted is a file path ending in .rrd, e.g. out.rrd")
    existed = out.exists()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with open(out, "ab"):
            pass
    except OSError as exc:
        raise ConfigurationError(
            f"{option} {path}: cannot write ({exc.strerror}); accepted is a writable .rrd path"
        ) from None
    if not existed:
        out.unlink()


def _check_writable(path: Path) -> None:
    if path.is_dir():
        raise ConfigurationError(f"--rrd {path}: is a folder; accepted is a file path such as run.rrd")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "ab"):
            pass
    except OSError as exc:
        raise ConfigurationError(
            f"--rrd {path}: cannot write ({exc.strerror}); accepted is a writable file path"
        ) from None
