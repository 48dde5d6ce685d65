"""Writing a run's products so that a reader never sees half a file.

`write_atomic` writes to a temporary file in the same folder and renames it over the target,
so the target is either the old file or the whole new one -- also when the disk fills up or
the process is killed halfway. An OSError (a full disk, a read-only folder) is raised as a
RecordingError naming the file, which the command line reports in one line (exit status 1).
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import RecordingError


def write_atomic(path: str | os.PathLike, text: str | bytes) -> Path:
    """Write TEXT (str, or bytes written as they are) to PATH atomically (see the module docstring)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb" if isinstance(text, bytes) else "w") as handle:
            handle.write(text)
            handle.flush()
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise RecordingError(f"{path}: cannot write ({exc.strerror or type(exc).__name__})") from None
    return path
