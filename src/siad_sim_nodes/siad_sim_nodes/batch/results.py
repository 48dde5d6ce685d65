"""Result files of batch runs: rows streamed to disk as cases finish, resumable.

Every row carries `case_key`, a digest of everything that defines the case and
of the engine that computed it (`case_key`). A run writes each finished row at
once (appended and flushed), so an interrupted run leaves every finished case on
disk; re-run with the same output, it reads them back and computes only the
missing ones. When every case is done the file is rewritten in the canonical
case order (atomically: a temporary file, then a rename), so a resumed run and
an uninterrupted one end with identical files.

- CSV (any name not ending in .parquet): the rows stream into the file itself,
  in completion order, until the final rewrite. A line cut short by a kill is
  dropped on resume.
- Parquet (*.parquet): a Parquet file is only readable once complete, so the
  rows stream into a journal next to it, `<out>.partial.csv`, which the final
  write removes.

Floats go through CSV as Python's shortest round-trip repr, so a value read back
is bitwise the value written.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from dataclasses import asdict

from ..errors import UsageError


def case_key(config, engine: str, extra: dict | None = None) -> str:
    """A stable 16-hex-digit digest of a CaseConfig, the engine and any extra labels."""
    payload = {"case": asdict(config), "engine": engine, "extra": extra or {}}
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class ResultFile:
    """Rows of one batch run on disk; see the module docstring.

    columns: the column names, in order; `kinds` maps each to "str", "float" or
    "float?" (nullable). `key` is the name of the case-key column.
    """

    def __init__(self, path: str, columns, kinds: dict, key: str = "case_key", option: str = "--out"):
        self.path = str(path)
        self.columns = list(columns)
        self.kinds = dict(kinds)
        self.key = key
        self.option = option
        self.parquet = self.path.lower().endswith(".parquet")
        self.journal = self.path + ".partial.csv" if self.parquet else self.path
        self._handle = None
        self.created = False  # this run created the journal
        self.appended = 0  # rows this run wrote

    # --- reading back -----------------------------------------------------------------------

    def load(self) -> dict:
        """Rows already on disk, by case key (journal and, for Parquet, a finished file)."""
        rows: dict = {}
        if self.parquet and os.path.isfile(self.path):
            rows.update(self._read_parquet())
        if os.path.exists(self.journal):
            rows.update(self._read_csv(self.journal))
        return rows

    def _fail(self, what: str):
        raise UsageError(f"{self.option} {self.path}: {what}; remove it or choose another path")

    def _read_csv(self, path) -> dict:
        try:
            with open(path, newline="") as handle:
                text = handle.read()
        except IsADirectoryError:
            raise UsageError(
                f"{self.option} {self.path}: is a directory; accepted is a file path (.csv or .parquet)"
            ) from None
        except (OSError, UnicodeDecodeError) as exc:
            self._fail(f"cannot be read back to resume ({getattr(exc, 'strerror', None) or exc})")
        if not text:
            return {}
        if not text.endswith("\n"):  # a line cut short by an interrupted write
            text = text[: text.rfind("\n") + 1]
        reader = csv.reader(io.StringIO(text))
        header = next(reader, None)
        if header is None:
            return {}
        if header != self.columns:
            self._fail(
                f"exists and is not a result file of this command (columns "
                f"{','.join(header[:8])}{'...' if len(header) > 8 else ''}; expected "
                f"{','.join(self.columns)})"
            )
        rows = {}
        for cells in reader:
            if len(cells) != len(self.columns):
                continue  # incomplete line
            try:
                row = {name: self._parse(name, cell) for name, cell in zip(self.columns, cells)}
            except ValueError:
                self._fail("holds a row that cannot be parsed")
            rows[row[self.key]] = row
        return rows

    def _parse(self, name, cell):
        kind = self.kinds[name]
        if kind == "str":
            return cell
        if cell == "" and kind == "float?":
            return None
        return float(cell)

    def _read_parquet(self) -> dict:
        import pyarrow.parquet as pq

        try:
            table = pq.read_table(self.path)
        except Exception as exc:  # any unreadable file is the user's to resolve
            self._fail(f"exists and cannot be read as Parquet ({exc})")
        if table.column_names != self.columns:
            self._fail(
                f"exists and is not a result file of this command (columns "
                f"{','.join(table.column_names[:8])})"
            )
        rows = {}
        for row in table.to_pylist():
            rows[row[self.key]] = row
        return rows

    # --- writing --------------------------------------------------------------------------------

    def open(self) -> None:
        """Open the journal for appending (created with its header if new); a torn last
        line is dropped."""
        try:
            directory = os.path.dirname(os.path.abspath(self.path))
            os.makedirs(directory, exist_ok=True)
            if os.path.isdir(self.path):
                raise IsADirectoryError(21, "Is a directory")
            fresh = not os.path.exists(self.journal) or os.path.getsize(self.journal) == 0
            if not fresh:
                # a kill may have cut the last line short: cut the journal back to its last
                # complete line (never rewrite it, so no finished row can be lost)
                with open(self.journal, "rb+") as handle:
                    data = handle.read()
                    end = data.rfind(b"\n") + 1
                    if end < len(data):
                        handle.truncate(end)
            self.created = not os.path.exists(self.journal)
            self._handle = open(self.journal, "a", newline="")
            if fresh or os.path.getsize(self.journal) == 0:
                self._handle.write(",".join(self.columns) + "\n")
                self._handle.flush()
            if self.parquet:
                self._check_writable(directory)
        except OSError as exc:
            try:
                self.close()
            except UsageError:
                pass  # the error below says it already
            try:  # a journal this call created and could not even give a header: remove it
                if os.path.isfile(self.journal) and os.path.getsize(self.journal) == 0:
                    os.remove(self.journal)
            except OSError:
                pass
            raise UsageError(
                f"{self.option} {self.path}: cannot write ({exc.strerror or exc}); "
                "accepted is a writable file path"
            ) from None

    @staticmethod
    def _check_writable(directory):
        if not os.access(directory, os.W_OK):
            raise PermissionError(13, "Permission denied")

    def append(self, rows) -> None:
        """Write finished rows now (flushed, so they survive a kill of this process)."""
        try:
            writer = csv.writer(self._handle, lineterminator="\n")
            for row in rows:
                writer.writerow([self._cell(row[c]) for c in self.columns])
                self.appended += 1
            self._handle.flush()
        except OSError as exc:
            raise UsageError(
                f"{self.option} {self.path}: cannot write ({exc.strerror or exc}); "
                "the rows written so far stay on disk"
            ) from None

    @staticmethod
    def _cell(value):
        if value is None:
            return ""
        if isinstance(value, float):
            return repr(value) if math.isfinite(value) else str(value)
        return value

    def finalize(self, rows) -> None:
        """All rows, in canonical order: the final file (atomically), journal removed."""
        self.close()
        tmp = f"{self.path}.tmp-{os.getpid()}"
        try:
            if self.parquet:
                self._write_parquet(tmp, rows)
            else:
                self._write_csv(tmp, rows)
            os.replace(tmp, self.path)
            if self.parquet and os.path.exists(self.journal):
                os.remove(self.journal)
        except OSError as exc:
            if os.path.exists(tmp):
                os.remove(tmp)
            raise UsageError(
                f"{self.option} {self.path}: cannot write ({exc.strerror or exc}); "
                f"the finished rows stay in {self.journal}"
            ) from None

    def _write_csv(self, path, rows) -> None:
        with open(path, "w", newline="") as handle:
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(self.columns)
            for row in rows:
                writer.writerow([self._cell(row[c]) for c in self.columns])

    def _write_parquet(self, path, rows) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        types = {"str": pa.string(), "float": pa.float64(), "float?": pa.float64()}
        schema = pa.schema(
            [pa.field(c, types[self.kinds[c]], nullable=self.kinds[c] != "float") for c in self.columns]
        )
        data = {c: [row[c] for row in rows] for c in self.columns}
        pq.write_table(pa.table(data, schema=schema), path)

    def discard_if_unused(self) -> None:
        """Remove the journal if this run created it and wrote no row into it."""
        self.close()
        if self.created and not self.appended and os.path.exists(self.journal):
            try:
                os.remove(self.journal)
            except OSError:
                pass

    def close(self) -> None:
        """Close the journal; a failed final flush (a full disk) is one error naming the file."""
        if self._handle is not None:
            try:
                self._handle.close()
            except OSError as exc:
                raise UsageError(
                    f"{self.option} {self.path}: cannot write ({exc.strerror or exc}); "
                    f"the rows flushed so far stay in {self.journal}"
                ) from None
            finally:
                self._handle = None
