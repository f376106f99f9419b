"""Files at the bottom of the package: writes that never leave a file half-written (a temporary
name, then a rename), and the table formats every layer above writes: numeric CSV
(:func:`write_csv`), OpenSim storage (:func:`write_sto`) and result tables of named columns
(:func:`write_table_csv`, :func:`read_table_csv`).

One rule for every CSV the package writes: the file is a plain table, a header line of column
names and one line per row, nothing else, so that ``pandas.read_csv``, a spreadsheet or
``numpy.loadtxt(..., skiprows=1)`` read it with their default options. Its metadata (units, how
it was made) goes into a JSON file beside it with the same name, ``.json`` for ``.csv``
(:func:`sidecar_path`: ``muscles.csv`` -> ``muscles.json``); the readers take it from there when
it exists, and a CSV without one still loads. Numbers are written in the shortest form that reads
back exactly (Python's ``repr``: ``0.003``, not ``0.0030000000000000001``). Column names and text
cells follow :func:`myotendon.checks.name` (no commas, quotes, tabs, newlines or other control
characters, no leading or trailing spaces).

>>> import os, tempfile
>>> target = os.path.join(tempfile.mkdtemp(), "note.txt")
>>> atomic_write(target, "done")
>>> open(target).read(), os.listdir(os.path.dirname(target))
('done', ['note.txt'])
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from myotendon.checks import NAME_RULE, name_problem
from myotendon.errors import ParameterError

__all__ = ["TEMP_PATTERN", "atomic_path", "atomic_write", "clean_stale_temps", "read_lines", "read_sidecar", "read_table_csv",
           "sidecar_path", "write_csv", "write_sto", "write_table_csv"]


TEMP_PATTERN = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[A-Za-z0-9_]+\.tmp(?:\.[^.]*)?$")
"""The name of a temporary file of :func:`atomic_path`: ``.<name>.<pid>.<random>.tmp<suffix>``
(hidden; the writer's process id, so that a later writer can tell a dead writer's leftover
from a live one's file in progress; the target's suffix last, for writers that pick the format
from it)."""

_CLEANED: set[Path] = set()


def clean_stale_temps(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files (:data:`TEMP_PATTERN`) that writers which no longer run left
    in ``folder`` (a process killed while writing); a live process's are kept. Returns the paths
    deleted. :func:`atomic_path` calls it once per folder and process.

    >>> import os, tempfile
    >>> folder = tempfile.mkdtemp()
    >>> dead = os.path.join(folder, ".x.csv.999999999.abc.tmp.csv")
    >>> open(dead, "w").close()
    >>> [p.name for p in clean_stale_temps(folder)], os.listdir(folder)
    (['.x.csv.999999999.abc.tmp.csv'], [])
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = TEMP_PATTERN.match(entry.name)
        if m is None or _alive(int(m["pid"])):
            continue
        try:
            os.unlink(entry.path)
            removed.append(Path(entry.path))
        except OSError:
            pass
    return removed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return pid < 2**22  # someone else's process, or no such pid number at all
    return True


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it to ``path``, else delete it.

    For writers that want a file name (``savefig``, image writers) rather than text. The
    temporary name follows :data:`TEMP_PATTERN`; the first write into a folder deletes what
    killed writers left there (:func:`clean_stale_temps`).

    >>> import os, tempfile
    >>> target = os.path.join(tempfile.mkdtemp(), "x.bin")
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_bytes(b"ok")
    >>> open(target, "rb").read(), sorted(os.listdir(os.path.dirname(target)))
    (b'ok', ['x.bin'])
    """
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    key = folder.resolve()
    if key not in _CLEANED:
        clean_stale_temps(folder)
        _CLEANED.add(key)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{p.name}.{os.getpid()}.",
                               suffix=f".tmp{p.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 text through :func:`atomic_path` (a temporary name, then a rename)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8", newline="")


# --- numeric tables: CSV with a JSON sidecar, OpenSim storage ---------------------------------


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON file that holds a CSV's metadata: the same name with ``.json`` for its suffix.

    >>> sidecar_path("results/muscles.csv").as_posix()
    'results/muscles.json'
    """
    p = Path(path)
    if p.suffix.lower() == ".json":
        raise ParameterError(f"{p}: a table's file name must not end in .json (its metadata is "
                             "written to the .json file of the same name)")
    return p.with_suffix(".json")


def read_sidecar(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The metadata of the CSV ``path`` from its sidecar (:func:`sidecar_path`), or ``None`` when
    there is none; a sidecar that is not a JSON object raises naming it and the line."""
    s = sidecar_path(path)
    if not s.is_file():
        return None
    text = "\n".join(read_lines(s))
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as e:
        raise ParameterError(f"{s}: line {e.lineno}: metadata is not valid JSON: {e.msg}") from None
    if not isinstance(meta, dict):
        raise ParameterError(f"{s}: line 1: metadata must be a JSON object, got {type(meta).__name__}")
    meta.pop(SIDECAR_MARK, None)
    return meta


SIDECAR_MARK = "written_by"
"""The key that marks a sidecar as the package's: ``"written_by": "myotendon"``."""


def _write_sidecar(path: str | os.PathLike[str], meta: Mapping[str, Any]) -> Path:
    """Write the sidecar of ``path``; a JSON file of that name that is not one of ours (no
    :data:`SIDECAR_MARK`) is the user's and is never replaced: ParameterError naming it."""
    s = sidecar_path(path)
    if s.exists() and not _is_ours(s):
        raise ParameterError(f"{s} exists and was not written by myotendon; it would be replaced "
                             f"by the metadata of {Path(path).name}: move it, or write the table "
                             "under another name")
    atomic_write(s, json.dumps({SIDECAR_MARK: "myotendon", **dict(meta)}, indent=2, default=str) + "\n")
    return s


def _is_ours(sidecar: Path) -> bool:
    try:
        meta = json.loads(sidecar.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(meta, dict) and meta.get(SIDECAR_MARK) == "myotendon"


def _check_labels(path: str | os.PathLike[str], labels: Sequence[str]) -> None:
    for j, label in enumerate(labels, start=1):
        problem = name_problem(label)
        if problem:
            raise ParameterError(f"{path}: the name of column {j} must be {NAME_RULE}, "
                                 f"got {label!r} ({problem})")


def _rows(table: NDArray[np.float64], sep: str) -> str:
    """One line per row, each number in the shortest form that reads back exactly."""
    return "".join(sep.join(map(repr, row)) + "\n"
                   for row in np.asarray(table, dtype=np.float64).tolist())


_ROWS_PER_WRITE = 4096
"""Rows formatted at a time: the text of a large table is never held whole in memory."""


def _write_numbers(path: str | os.PathLike[str], head: str, table: NDArray[np.float64], sep: str) -> None:
    """``head``, then the rows of ``table``, through :func:`atomic_path`, a block at a time."""
    table = np.asarray(table, dtype=np.float64)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(head)
        for r0 in range(0, table.shape[0], _ROWS_PER_WRITE):
            f.write(_rows(table[r0:r0 + _ROWS_PER_WRITE], sep))


def write_csv(path: str | os.PathLike[str], labels: Sequence[str], table: NDArray[np.float64], *,
              meta: Mapping[str, Any] | None = None) -> list[Path]:
    """Write a numeric table as CSV: the header ``labels``, then one row per line, each number
    in the shortest form that reads back exactly (``repr``); ``meta``, if given, goes to the
    sidecar :func:`sidecar_path`. Both through :func:`atomic_path`; returns the paths written.

    >>> import os, tempfile, numpy as np
    >>> path = os.path.join(tempfile.mkdtemp(), "t.csv")
    >>> _ = write_csv(path, ["time", "x"], np.array([[0.0, 0.1], [0.001, 0.003]]), meta={"dt": 1})
    >>> print(open(path).read(), end="")
    time,x
    0.0,0.1
    0.001,0.003
    >>> read_sidecar(path)
    {'dt': 1}
    """
    _check_labels(path, labels)
    written = [] if meta is None else [_write_sidecar(path, meta)]
    _write_numbers(path, ",".join(labels) + "\n", table, ",")
    return [Path(path), *written]


def write_sto(path: str | os.PathLike[str], labels: Sequence[str], table: NDArray[np.float64], *,
              name: str) -> None:
    """Write an OpenSim storage file (``.sto``): the header (``name``, ``version=1``, ``nRows``,
    ``nColumns``, ``inDegrees=no``, ``endheader``), then the tab-separated ``labels`` and one row
    per line (shortest exact form, as :func:`write_csv`), through :func:`atomic_path`. Values as
    given (SI: rad, not degrees).

    >>> import os, tempfile, numpy as np
    >>> path = os.path.join(tempfile.mkdtemp(), "t.sto")
    >>> write_sto(path, ["time", "q"], np.array([[0.0, 1.5]]), name="demo")
    >>> open(path).read().splitlines()
    ['demo', 'version=1', 'nRows=1', 'nColumns=2', 'inDegrees=no', 'endheader', 'time\\tq', '0.0\\t1.5']
    """
    _check_labels(path, labels)
    table = np.asarray(table, dtype=np.float64)
    head = (f"{name}\nversion=1\nnRows={table.shape[0]}\nnColumns={table.shape[1]}\n"
            "inDegrees=no\nendheader\n")
    _write_numbers(path, head + "\t".join(labels) + "\n", table, "\t")


# --- result tables: named 1-D columns, numbers or text ----------------------------------------


def write_table_csv(path: str | os.PathLike[str], columns: Mapping[str, NDArray[Any]],
                    units: Mapping[str, str] | None = None, *, title: str = "") -> list[Path]:
    """Write equal-length 1-D columns as CSV: a header and one row per point; numbers in the
    shortest form that reads back exactly, text columns as is. The title and the unit of each
    column go to the sidecar (:func:`sidecar_path`). Returns the paths written.

    >>> import os, tempfile, numpy as np
    >>> path = os.path.join(tempfile.mkdtemp(), "t.csv")
    >>> _ = write_table_csv(path, {"muscle": np.array(["VAS"]), "force": np.array([6000.0])}, {"force": "N"})
    >>> print(open(path).read(), end="")
    muscle,force
    VAS,6000.0
    >>> cols, meta = read_table_csv(path)
    >>> cols["muscle"].tolist(), cols["force"].tolist(), meta["units"]["force"]
    (['VAS'], [6000.0], 'N')
    """
    names = list(columns)
    _check_labels(path, names)
    n_rows = {len(columns[c]) for c in names}
    if len(n_rows) > 1:
        raise ParameterError(f"columns must have one length, got {sorted(n_rows)}")
    text_cols = []
    for c in names:
        arr = np.asarray(columns[c])
        if arr.dtype.kind in "US":
            cells = arr.astype(str).tolist()
            for cell in cells:
                problem = name_problem(cell) if cell else ""
                if problem:
                    raise ParameterError(f"column {c!r} must not hold commas, quotes, tabs, "
                                         f"newlines or other control characters, got {cell!r} "
                                         f"({problem})")
            text_cols.append(cells)
        else:
            text_cols.append(list(map(repr, arr.astype(np.float64).tolist())))
    meta = {"title": title, "units": {c: (units or {}).get(c, "") for c in names}}
    written = _write_sidecar(path, meta)
    body = "".join(",".join(row) + "\n" for row in zip(*text_cols))
    atomic_write(path, ",".join(names) + "\n" + body)
    return [Path(path), written]


def read_table_csv(path: str | os.PathLike[str]) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Read a table written by :func:`write_table_csv`: ``(columns, meta)``; columns that
    parse as numbers become float arrays, the others stay text. ``meta`` comes from the
    sidecar (``{}`` without one); blank lines and lines starting with ``#`` are skipped."""
    p = Path(path)
    lines = read_lines(p)
    meta = read_sidecar(p) or {}
    rows: list[list[str]] = []
    header: list[str] | None = None
    for ln, line in enumerate(lines, start=1):
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.split(",")
        if header is None:
            header = fields
        elif len(fields) != len(header):
            raise ParameterError(f"{p}: line {ln}: expected {len(header)} values, got {len(fields)}")
        else:
            rows.append(fields)
    if header is None:
        raise ParameterError(f"{p}: line 1: no header line")
    cols: dict[str, NDArray[Any]] = {}
    for j, name in enumerate(header):
        values = [r[j] for r in rows]
        try:
            cols[name] = np.array([float(v) for v in values], dtype=np.float64)
        except ValueError:
            cols[name] = np.array(values, dtype=str)
    return cols, meta


def read_lines(path: str | os.PathLike[str]) -> list[str]:
    """The lines of a UTF-8 text file; a missing, unreadable or binary file raises
    :class:`~myotendon.errors.ParameterError` naming it."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise ParameterError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise ParameterError(f"{p}: is a directory, not a CSV file") from None
    except UnicodeDecodeError as e:
        raise ParameterError(f"{p}: not a text (UTF-8) file: {e.reason}") from None
    except OSError as e:
        raise ParameterError(f"{p}: cannot read: {e.strerror}") from None
