"""Rerun visualization of siad-sim runs: bag replay (`siad-sim replay`), the default blueprint
and the live bridge used by `siad-sim run --rerun`.

Importing this package does not import rerun; the functions below do when called.
"""

from __future__ import annotations

__all__ = ["BagError", "ReplayResult", "default_blueprint", "open_bag", "replay_bag"]


def __getattr__(name):  # lazy: `import siad_sim_nodes.visualization` stays cheap
    if name in ("replay_bag", "ReplayResult"):
        from . import replay

        return getattr(replay, name)
    if name in ("BagError", "open_bag"):
        from .. import recording

        return getattr(recording, name)
    if name == "default_blueprint":
        from .blueprint import default_blueprint

        return default_blueprint
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
