"""A campaign runner that always runs on a main thread: in this process when it is called on
its main thread, else in a fresh Python process.

The graph engine (graph.runner.run_campaign_case -> graph.orchestrator.Run) installs SIGINT and
SIGTERM handlers for its run, which Python allows only on the main thread. A dask worker runs
its tasks on a thread pool, so `campaign --graph --scheduler ADDRESS` wraps the graph runner:

    runner = MainThread(functools.partial(run_campaign_case, settings=settings), ros=True)

Off the main thread, each call pickles (runner, spec) into a temporary folder, runs
`python -m siad_sim_nodes.campaign.isolated CALL RESULT` (with the ROS environment of
graph.rosenv when ros=True, so the worker itself need not have been started in it) and reads
back the pickled RunObservation, or the run's error: a ConfigurationError stays one (exit 2),
anything else becomes a SiadSimError naming the run. MainThread is picklable if its runner is.
"""

from __future__ import annotations

import os
import pickle
import socket
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from ..errors import ConfigurationError, SiadSimError


class MainThread:
    """runner(spec) on a main thread (see the module docstring)."""

    def __init__(self, runner, ros: bool = False):
        self.runner = runner
        self.ros = ros

    def __call__(self, spec):
        if threading.current_thread() is threading.main_thread():
            return self.runner(spec)
        return self.in_subprocess(spec)

    def in_subprocess(self, spec):
        env = os.environ.copy()
        if self.ros:
            from ..graph.rosenv import ros_environment

            try:
                env = ros_environment(env)
            except RuntimeError as exc:  # this worker has no built ROS messages
                raise ConfigurationError(f"run {spec.index} on {socket.gethostname()}: {exc}") from None
        with tempfile.TemporaryDirectory(prefix="siad-campaign-run-") as tmp:
            call, result = Path(tmp) / "call.pkl", Path(tmp) / "result.pkl"
            call.write_bytes(pickle.dumps((self.runner, spec)))
            done = subprocess.run(
                [sys.executable, "-m", __name__, str(call), str(result)],
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
                check=False,
            )
            if not result.exists():
                tail = (done.stderr or "").strip().splitlines()[-1:] or ["no output"]
                raise SiadSimError(
                    f"run {spec.index}: its process exited with status {done.returncode} ({tail[0]})"
                )
            status, value = pickle.loads(result.read_bytes())
        if status == "ok":
            return value
        kind, message = value
        if kind == "configuration":
            raise ConfigurationError(message)
        raise SiadSimError(f"run {spec.index}: {message}")


def main(argv: list[str]) -> int:
    call, result = argv
    runner, spec = pickle.loads(Path(call).read_bytes())
    try:
        outcome: tuple = ("ok", runner(spec))
    except ConfigurationError as exc:
        outcome = ("error", ("configuration", str(exc)))
    except BaseException as exc:  # reported to the caller, which decides
        outcome = ("error", ("run", f"{type(exc).__name__}: {exc}"))
    tmp = Path(result).with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(outcome))
    os.replace(tmp, result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
