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

persistent=True: one helper process per worker thread serves every call of that thread
(`python -m siad_sim_nodes.campaign.isolated --serve FD`, calls and outcomes pickled over a
pipe), so what the runner keeps between calls -- the graph runner's parked graph -- is kept
on a cluster too. A helper that dies is replaced at the next call; it ends when its worker
process does (the pipe closes).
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

_SERVERS: dict = {}  # (pid, thread id): (Popen, Connection, stderr file) of the thread's helper


class MainThread:
    """runner(spec) on a main thread (see the module docstring)."""

    def __init__(self, runner, ros: bool = False, persistent: bool = False):
        self.runner = runner
        self.ros = ros
        self.persistent = persistent

    def __call__(self, spec):
        if threading.current_thread() is threading.main_thread():
            return self.runner(spec)
        if self.persistent:
            return self.in_server(spec)
        return self.in_subprocess(spec)

    def environment(self, spec) -> dict:
        env = os.environ.copy()
        if self.ros:
            from ..graph.rosenv import ros_environment

            try:
                env = ros_environment(env)
            except RuntimeError as exc:  # this worker has no built ROS messages
                raise ConfigurationError(f"run {spec.index} on {socket.gethostname()}: {exc}") from None
        return env

    def in_server(self, spec):
        from multiprocessing.connection import Connection

        key = (os.getpid(), threading.get_ident())
        server = _SERVERS.get(key)
        if server is not None and server[0].poll() is not None:  # it died between calls
            _SERVERS.pop(key)
            server[1].close()
            server[2].close()
            server = None
        if server is None:
            ours, theirs = socket.socketpair()
            log = tempfile.TemporaryFile()  # a file, not a pipe: a long-lived helper never blocks on it
            process = subprocess.Popen(
                [sys.executable, "-m", __name__, "--serve", str(theirs.fileno())],
                env=self.environment(spec),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=log,
                pass_fds=(theirs.fileno(),),
            )
            theirs.close()
            server = _SERVERS[key] = (process, Connection(ours.detach()), log)
        process, connection, log = server
        try:
            connection.send((self.runner, spec))
            status, value = connection.recv()
        except (EOFError, OSError):
            _SERVERS.pop(key, None)
            process.wait()
            connection.close()
            log.seek(0)
            tail = log.read().decode(errors="replace").strip()
            log.close()
            last = tail.splitlines()[-1:] or ["no output"]
            raise SiadSimError(
                f"run {spec.index}: its process exited with status {process.returncode} ({last[0]})"
            ) from None
        return _outcome(spec, status, value)

    def in_subprocess(self, spec):
        env = self.environment(spec)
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
        return _outcome(spec, status, value)


def close_servers() -> None:
    """End this process's helper processes (each finishes its call, sees the pipe close, exits)."""
    for key in [k for k in _SERVERS if k[0] == os.getpid()]:
        process, connection, log = _SERVERS.pop(key)
        connection.close()
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        log.close()


def _outcome(spec, status, value):
    if status == "ok":
        return value
    kind, message = value
    if kind == "configuration":
        raise ConfigurationError(message)
    raise SiadSimError(f"run {spec.index}: {message}")


def _run(runner, spec) -> tuple:
    try:
        return ("ok", runner(spec))
    except ConfigurationError as exc:
        return ("error", ("configuration", str(exc)))
    except BaseException as exc:  # reported to the caller, which decides
        return ("error", ("run", f"{type(exc).__name__}: {exc}"))


def serve(fd: int) -> int:
    """The persistent helper: run every (runner, spec) that arrives on FD, on this main thread."""
    from multiprocessing.connection import Connection

    connection = Connection(fd)
    while True:
        try:
            runner, spec = connection.recv()
        except (EOFError, OSError):  # the worker is gone
            return 0
        outcome = _run(runner, spec)
        try:
            connection.send(outcome)
        except OSError:  # the worker went away during the run
            return 0


def main(argv: list[str]) -> int:
    if argv[:1] == ["--serve"]:
        return serve(int(argv[1]))
    call, result = argv
    runner, spec = pickle.loads(Path(call).read_bytes())
    outcome = _run(runner, spec)
    tmp = Path(result).with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(outcome))
    os.replace(tmp, result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
