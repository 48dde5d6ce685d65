"""Where a Rerun recording goes: viewers (gRPC sinks) and an .rrd file written by Python.

Rerun's own FileSink hangs in `flush` when the disk fills up (measured with a 64 KiB tmpfs:
`replay --rrd` never returned; `compare --rerun` ended with "Flush timed out" and left a
partial .rrd). When the file is the only sink, the recording is therefore kept in Rerun's
in-memory binary stream and written at the end with fileio.write_atomic: a full disk is a
RecordingError naming the file, and no partial file is left. (A few MB: a 200-run campaign's
.rrd is 1.7 MB.) With a viewer as well, Rerun's FileSink writes the file beside the gRPC sinks
(Rerun takes one kind of sink list or the other).
"""

from __future__ import annotations

from pathlib import Path


class RecordingSinks:
    """set_sinks for REC: the gRPC SINKS and an optional .rrd at RRD_PATH; finish() writes it."""

    def __init__(self, rec, rrd_path, sinks=(), default_blueprint=None):
        import rerun as rr

        self.rec = rec
        self.path = Path(rrd_path) if rrd_path is not None else None
        self.stream = None
        sinks = list(sinks)
        if self.path is not None and not sinks:
            self.stream = rec.binary_stream()
            if default_blueprint is not None:
                rr.send_blueprint(default_blueprint, make_active=False, make_default=True, recording=rec)
            return
        if self.path is not None:
            sinks.append(rr.FileSink(str(self.path)))
        rec.set_sinks(*sinks, default_blueprint=default_blueprint)

    def finish(self, timeout_sec: float = 120.0) -> None:
        """Flush; write the in-memory stream to the .rrd (RecordingError on a full disk)."""
        from ..fileio import write_atomic

        if self.stream is None:
            self.rec.flush(timeout_sec=timeout_sec)
            return
        data = self.stream.read(flush=True, flush_timeout_sec=timeout_sec)
        write_atomic(self.path, data or b"")
