"""The campaign journal: every finished run's row on disk as soon as it is judged, so that a
killed campaign resumes with only its missing runs.

`DIR/.runs.jsonl` (DIR: the campaign's --out) is append-only JSON lines:

    {"journal": "siad-sim campaign", "version": 1, "fingerprint": "<sha256>", "parts": {...}}
    {"run": 12, "row": {...}}          # one line per finished run, in completion order
    ...

The first line is the campaign's fingerprint (provenance.campaign_fingerprint: the resolved
scenario, seed, runs, engine, software under test, data tables, siad-sim version and a hash of
its Python source, so a journal written by an edited engine is not resumed). Each row
line is written with one write() and then fsync'ed, so after a kill (SIGKILL included) the file
holds every row whose line was completed, and at most one line cut short at its end, which is
dropped (the file is cut back to its last complete line before anything is appended).
Rows go through JSON exactly: floats as their shortest repr, ints, booleans, null; so a
resumed campaign's rows, and its runs.csv, are byte-identical to an uninterrupted one's.

With `--rerun`, the in-process engine's per-run histories go to DIR/.histories/run-NNNNN.npz
(written atomically before the run's row), so a resumed campaign still draws every run.

While a campaign runs it holds a lock on DIR/.lock (flock): a second campaign into the same DIR
is refused (UsageError, exit 2) rather than interleaving its runs with the first's.

A journal whose fingerprint differs (another scenario, other runs or seeds, another engine or
software) is refused (UsageError, exit 2) unless the campaign starts over (`--fresh`), which
removes the journal, the histories and the failed-run files.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import UsageError

NAME = ".runs.jsonl"
LOCK = ".lock"
HISTORIES = ".histories"
MAGIC = "siad-sim campaign"
VERSION = 1


class CampaignJournal:
    """The journal of the campaign in folder OUT (see the module docstring)."""

    def __init__(self, out, fingerprint: dict, runs: int, option: str = "--out"):
        self.out = Path(out)
        self.path = self.out / NAME
        self.histories = self.out / HISTORIES
        self.fingerprint = fingerprint
        self.runs = runs
        self.option = option
        self.rows: dict[int, dict] = {}  # run index -> row, read back or appended
        self.appended = 0
        self._handle = None
        self._lock_handle = None

    # --- opening -----------------------------------------------------------------------------

    def _refuse(self, why: str) -> UsageError:
        return UsageError(
            f"{self.option} {self.out}: {why}; accepted is the same campaign (same scenario, --runs, "
            "seeds, engine and software) to resume it, --fresh to start over, or another folder"
        )

    def open(self, fresh: bool = False) -> CampaignJournal:
        """Read back the finished rows (unless FRESH) and open the journal for appending."""
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            self._lock()
            if fresh:
                self.clear()
            data = self.path.read_bytes() if self.path.exists() else b""
            end = data.rfind(b"\n") + 1  # a line cut short by a kill: dropped
            lines = data[:end].split(b"\n")[:-1]
            header = self._header(lines[0]) if lines else None
            if header is None:
                end = 0  # nothing usable: start the file over
            else:
                self._check(header)
                end = self._read_rows(lines[1:], len(lines[0]) + 1)
            with open(self.path, "ab") as handle:
                handle.truncate(end)
            self._handle = open(self.path, "ab")
            if end == 0:
                self._write_line({"journal": MAGIC, "version": VERSION, **self._fingerprint_fields()})
                _fsync_dir(self.out)
        except OSError as exc:
            self.close()
            raise UsageError(
                f"{self.option} {self.out}: cannot write ({exc.strerror or exc}); "
                "accepted is a writable folder"
            ) from None
        except BaseException:  # refused (another campaign's journal): the lock goes too
            self.close()
            raise
        return self

    def _lock(self) -> None:
        """Hold DIR/.lock (flock, released by the kernel however this process ends) while the
        journal is open: two campaigns appending to one journal would interleave their runs."""
        import fcntl

        self._lock_handle = open(self.out / LOCK, "ab")
        try:
            fcntl.flock(self._lock_handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock_handle.close()
            self._lock_handle = None
            raise UsageError(
                f"{self.option} {self.out}: another campaign is writing there now; accepted is a "
                "folder no running campaign uses (wait for it, or choose another --out)"
            ) from None

    def _fingerprint_fields(self) -> dict:
        return {"fingerprint": self.fingerprint["sha256"], "parts": self.fingerprint["parts"]}

    @staticmethod
    def _header(line: bytes) -> dict | None:
        try:
            header = json.loads(line)
        except ValueError:
            return None
        return header if isinstance(header, dict) and header.get("journal") == MAGIC else None

    def _check(self, header: dict) -> None:
        if header.get("version") != VERSION:
            raise self._refuse(f"holds a campaign journal of version {header.get('version')!r}")
        if header.get("fingerprint") == self.fingerprint["sha256"]:
            return
        theirs = header.get("parts") or {}
        differ = [k for k, v in self.fingerprint["parts"].items() if theirs.get(k) != v]
        detail = ", ".join(
            f"{k} {theirs.get(k)!r} there, {self.fingerprint['parts'][k]!r} now" for k in differ
        )
        raise self._refuse(f"holds runs of another campaign ({detail or 'fingerprint differs'})")

    def _read_rows(self, lines: list[bytes], offset: int) -> int:
        """Rows of LINES (from byte OFFSET on) into self.rows; returns where the usable part of
        the file ends."""
        for number, line in enumerate(lines, 2):
            try:
                entry = json.loads(line)
                index, row = entry["run"], entry["row"]
                ok = isinstance(index, int) and 0 <= index < self.runs and row.get("run") == index
            except (ValueError, KeyError, TypeError, AttributeError):
                ok = False
            if not ok:
                if number == len(lines) + 1:  # a damaged last line: dropped like a torn one
                    return offset
                raise self._refuse(f"{NAME} line {number} is not a run of this campaign")
            self.rows[index] = row
            offset += len(line) + 1
        return offset

    # --- writing -----------------------------------------------------------------------------

    def _write_line(self, entry: dict) -> None:
        assert self._handle is not None
        self._handle.write((json.dumps(entry, separators=(",", ":")) + "\n").encode())
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def append(self, index: int, row: dict, history: dict | None = None) -> None:
        """Persist a finished run (its history first, if any); durable when this returns."""
        try:
            if history is not None:
                self.save_history(index, history)
            self._write_line({"run": index, "row": row})
        except OSError as exc:
            raise UsageError(
                f"{self.option} {self.out}: cannot write {NAME} ({exc.strerror or exc}); the runs "
                "journaled so far stay on disk, re-run to compute the rest"
            ) from None
        self.rows[index] = row
        self.appended += 1

    def _history_path(self, index: int) -> Path:
        return self.histories / f"run-{index:05d}.npz"

    def save_history(self, index: int, history: dict) -> None:
        self.histories.mkdir(exist_ok=True)
        path = self._history_path(index)
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
        with open(tmp, "wb") as handle:
            np.savez(handle, **history)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)

    def load_history(self, index: int) -> dict | None:
        """A journaled run's history, if it was kept (None otherwise)."""
        try:
            with np.load(self._history_path(index)) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError):
            return None

    def clear(self) -> None:
        """Start over: remove the journal, the histories and the failed-run files."""
        from .report import FAILED_DIR

        for path in (self.path,):
            if path.exists():
                path.unlink()
        for folder in (self.histories, self.out / FAILED_DIR):
            if folder.is_dir():
                shutil.rmtree(folder)

    def close(self) -> None:
        try:
            if self._handle is not None:
                self._handle.close()
        finally:
            self._handle = None
            if self._lock_handle is not None:
                self._lock_handle.close()  # releases the flock
                self._lock_handle = None


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
