"""Live Rerun logging during a run (no ROS imports here; the rclpy node is nodes/rerun_bridge.py).

`LiveRerunLogger` takes decoded messages as they arrive and sends them to a viewer in small
column batches: the same entities, styles and default blueprint as `siad-sim replay`, on the
same `sim_time` timeline (message stamps), so the live view and the run's run.rrd look alike.
While the run goes on, the time axes follow the newest data and the alpha axes span 1.5 x the
limit; when it ends (close()) the blueprint with the ranges of the finished run replaces it.

Viewer targets (the `viewer` argument):
    "spawn"          start a native viewer (`rerun`) on a free local port and stream to it
                     (needs a display; without one the run goes on with no viewer)
    "none" or ""     no viewer (only the optional rrd file)
    PORT, HOST:PORT, rerun+http://HOST:PORT/proxy   stream to a running viewer / gRPC server
"""

from __future__ import annotations

import time
import uuid

from ..errors import ConfigurationError
from . import series as S
from .blueprint import default_blueprint
from .replay import check_display, grpc_url, new_recording, spawn_viewer

NO_VIEWER = ("", "none")


def viewer_sinks(rec, viewer: str, rrd: str | None = None) -> tuple[list, str]:
    """The Rerun sinks of `rec` for a viewer target (and an optional .rrd file), and a description.

    "spawn" without a display (DISPLAY/WAYLAND_DISPLAY unset) spawns nothing: a live view must
    never stop a run; the description says so.
    """
    import rerun as rr

    sinks, what = [], []
    viewer = (viewer or "").strip()
    if viewer.lower() == "spawn":
        try:
            check_display()
            url = spawn_viewer(rec)
            sinks.append(rr.GrpcSink(url))
            what.append(f"spawned viewer at {url}")
        except ConfigurationError:
            what.append("no viewer (spawn: no display here; pass a viewer address instead)")
    elif viewer.lower() not in NO_VIEWER:
        url = grpc_url(viewer)
        sinks.append(rr.GrpcSink(url))
        what.append(f"viewer at {url}")
    if rrd:
        sinks.append(rr.FileSink(str(rrd)))
        what.append(f"file {rrd}")
    return sinks, ", ".join(what) or "nowhere"


class LiveRerunLogger:
    """Buffers messages and streams them to Rerun every `flush_period` seconds (wall clock)."""

    def __init__(
        self,
        viewer: str = "spawn",
        *,
        rrd: str | None = None,
        alpha_limit_deg: float = S.DEFAULT_ALPHA_LIMIT_DEG,
        recording_id: str | None = None,
        recording_name: str | None = None,
        flush_period: float = 0.2,
        blueprint=None,
    ):
        import rerun as rr

        self.recording_id = recording_id or str(uuid.uuid4())
        self.rec = new_recording(self.recording_id)
        sinks, self.destination = viewer_sinks(self.rec, viewer, rrd)
        self.rec.set_sinks(
            *sinks, default_blueprint=blueprint if blueprint is not None else default_blueprint()
        )
        if recording_name:
            rr.send_recording_name(recording_name, recording=self.rec)
        self.logger = S.RunLogger(alpha_limit_deg)
        self.logger.log_styles(self.rec)
        self._own_blueprint = blueprint is not None
        self.flush_period = float(flush_period)
        self._last_flush = time.monotonic()
        self.rows_sent = 0
        self.closed = False

    topics = S.RunLogger.topics

    def add(self, topic: str, msg) -> None:
        """Take one message; flushes when the flush period has passed or the run has ended."""
        self.logger.add(topic, msg)
        if topic == "/vehicle/events" and int(getattr(msg, "event", 0)) == 4:  # RUN_END: show it now
            self.flush()
        elif time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush(self, *, final: bool = False) -> int:
        if self.closed:
            return 0
        sent = self.logger.flush(self.rec, final=final)
        self.rows_sent += sent
        self._last_flush = time.monotonic()
        return sent

    def close(self, timeout_sec: float = 3.0) -> None:
        """Send the rest (markers placed at the last alpha known), then the blueprint with the
        ranges of the finished run (as `siad-sim replay` would make it), and disconnect."""
        if self.closed:
            return
        self.flush(final=True)
        self.closed = True
        if not self._own_blueprint and self.logger.counts.get("/attitude/pitch"):
            from .replay import run_layout

            self.rec.send_blueprint(default_blueprint(layout=run_layout([self.logger])))
        try:
            self.rec.flush(timeout_sec=timeout_sec)
        finally:
            self.rec.disconnect()
