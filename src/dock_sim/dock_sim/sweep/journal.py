"""The sweep journal: one JSON line per finished case, fsynced, so a killed sweep resumes."""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import IO, Any

from dock_sim.errors import JournalError

JOURNAL_NAME = 'journal.jsonl'
MAGIC = 'dock_sim.sweep.journal'
FORMAT = 1

Row = dict[str, Any]


class Journal:
    """An append-only file of finished rows, headed by the spec hash it belongs to.

    The first line is a header ({"journal": ..., "spec_hash": ..., "cases": N}); every other
    line is one row with its "case" index. A row counts once its line is complete: a line cut
    short by a kill is dropped on open. The file is locked while open, so two sweeps cannot
    write the same directory.
    """

    def __init__(self, path: Path, handle: IO[str], rows: dict[int, Row]) -> None:
        self.path = path
        self._handle = handle
        self.rows = rows

    @classmethod
    def open(cls, directory: Path, *, spec_hash: str, cases: int, name: str) -> Journal:
        """Open (or start) the journal in `directory` for the sweep with this hash.

        Raises:
            JournalError: the journal was written for another spec, is corrupt, or another
                sweep holds it.
        """
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / JOURNAL_NAME
        handle = open(path, 'a+', encoding='utf-8', newline='\n')
        try:
            try:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise JournalError(f'{path}: another sweep is writing this directory') from None
            rows = _read(path, handle, spec_hash=spec_hash, cases=cases)
            if rows is None:
                header = {'journal': MAGIC, 'format': FORMAT, 'sweep': name,
                          'spec_hash': spec_hash, 'cases': cases}
                _append(handle, header)
                _fsync_dir(directory)
                rows = {}
        except BaseException:
            handle.close()
            raise
        return cls(path, handle, rows)

    def append(self, row: Row) -> None:
        """Write one finished row and make it durable before returning."""
        _append(self._handle, row)
        self.rows[int(row['case'])] = row

    def close(self) -> None:
        self._handle.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _read(path: Path, handle: IO[str], *, spec_hash: str, cases: int) -> dict[int, Row] | None:
    """The rows of an existing journal, or None when the file is empty (a new sweep)."""
    handle.seek(0)
    text = handle.read()
    if not text:
        return None
    complete, _, partial = text.rpartition('\n')
    if partial:
        # A kill mid-write leaves an unterminated last line: drop it, so the next append
        # starts on a line of its own.
        handle.truncate(len(complete.encode('utf-8')) + 1 if complete else 0)
        handle.flush()
        os.fsync(handle.fileno())
        if not complete:
            return None
    lines = complete.split('\n')
    try:
        header = json.loads(lines[0])
    except json.JSONDecodeError:
        header = None
    if not isinstance(header, dict) or header.get('journal') != MAGIC:
        raise JournalError(f'{path}: not a dock_sim sweep journal; use another --out directory')
    if header.get('format') != FORMAT:
        raise JournalError(f'{path}: journal format {header.get("format")!r}, this dock_sim '
                           f'reads {FORMAT}; use another --out directory')
    if header.get('spec_hash') != spec_hash:
        raise JournalError(
            f'{path}: written for another spec (hash {str(header.get("spec_hash"))[:12]}, '
            f'this spec {spec_hash[:12]}); refusing to mix them: use another --out directory '
            f'or delete the journal')
    rows: dict[int, Row] = {}
    for number, line in enumerate(lines[1:], start=2):
        try:
            row = json.loads(line)
            index = row['case']
        except (json.JSONDecodeError, TypeError, KeyError):
            raise JournalError(f'{path}: line {number} is not a sweep row') from None
        if not isinstance(index, int) or not 0 <= index < cases:
            raise JournalError(f'{path}: line {number}: case {index!r} is not a case of '
                               f'this sweep (0..{cases - 1})')
        rows.setdefault(index, row)
    return rows


def _append(handle: IO[str], doc: Row) -> None:
    handle.write(json.dumps(doc, separators=(',', ':'), allow_nan=False) + '\n')
    handle.flush()
    os.fsync(handle.fileno())


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
