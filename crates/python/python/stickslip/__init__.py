"""stickslip: drill-string stick-slip studies from Python.

The engine is the command line's, compiled into this package: a study run here is the
study ``stickslip run`` runs, bit for bit, and its tables are the Parquet files the
command line writes, read back as polars DataFrames (pyarrow Tables where polars is
missing).

    >>> import stickslip
    >>> result = stickslip.run("studies/table-speed-map.json", set={"bit.friction": 0.45})
    >>> result.summary            # a polars DataFrame
    >>> stickslip.simulate(set={"table.speed_rpm": 40}).metrics["stick_slip"]
    >>> stickslip.validate("studies/table-speed-map.json")["samples"]

A study is a path to a study file (or a run's study.json) or a dict in the study-file
format (its relative paths taken from the working directory). ``set`` is a dict of
overrides, field path to value, as ``--set PATH=VALUE`` on the command line:
``{"bit.friction": 0.4, "grid.table.speed_rpm": [40, 60, 80]}``.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Union

from . import _stickslip

__version__ = _stickslip.__version__
build = _stickslip.build

__all__ = ["run", "simulate", "validate", "open", "Result", "Sample", "StudyError", "__version__"]

Study = Union[str, os.PathLike, Mapping[str, Any], None]


class StudyError(Exception):
    """A study that cannot be read, expanded, run or written.

    ``message`` is what the command line prints after ``error:``; ``field`` the dotted
    path of the offending field for invalid input (``random.parameters.bit.friction.std``),
    else None; ``invalid`` whether it is invalid input (the command line's exit status
    2) rather than a failure to run (1).
    """

    def __init__(self, message: str, field: Optional[str] = None, invalid: bool = True):
        super().__init__(message)
        self.message = message
        self.field = field
        self.invalid = invalid


def _study(study: Study):
    """The (path, text) pair the engine reads a study from."""
    if study is None:
        return None, None
    if isinstance(study, (str, os.PathLike)):
        return os.fspath(study), None
    if isinstance(study, Mapping):
        try:
            return None, json.dumps(study, allow_nan=False)
        except ValueError:
            raise ValueError("study: NaN and infinity are not numbers a study file can hold") from None
    raise TypeError(f"study must be a path, a dict in the study-file format or None, not {type(study).__name__}")


def _overrides(set: Optional[Mapping[str, Any]]) -> List[tuple]:
    """``set`` as (field path, value as JSON) pairs, in the dict's order."""
    if set is None:
        return []
    if not isinstance(set, Mapping):
        raise TypeError(f"set must be a dict of field path to value, not {type(set).__name__}")
    pairs = []
    for path, value in set.items():
        if not isinstance(path, str) or not path:
            raise TypeError(f"set: a field path is a non-empty string such as 'bit.friction', not {path!r}")
        try:
            pairs.append((path, json.dumps(value, allow_nan=False)))
        except ValueError:
            raise ValueError(f"set[{path!r}]: NaN and infinity are not numbers a study file can hold") from None
        except TypeError as e:
            raise TypeError(f"set[{path!r}]: {e}") from None
    return pairs


def _whole(name: str, value, least: int, most: int) -> int:
    """`value` as a whole number in [least, most], or ValueError naming `name`."""
    if isinstance(value, bool) or not isinstance(value, int) or not least <= value <= most:
        raise ValueError(f"{name} must be a whole number from {least} to {most}, got {value!r}")
    return value


def _read_table(path: str):
    try:
        import polars
    except ImportError:
        polars = None
    if polars is not None:
        return polars.read_parquet(path)
    try:
        import pyarrow.parquet
    except ImportError:
        raise ImportError("reading a stickslip table needs polars (pip install polars) or pyarrow") from None
    return pyarrow.parquet.read_table(path)


class Result:
    """A results directory and its tables, each read when first asked for.

    ``runs`` and ``summary`` are always there; ``sensitivity``, ``boundary``,
    ``posterior`` (and the other tables, in ``tables``) where the study has them, else
    None. ``dir`` is the directory; ``notes`` the run's warnings and notes.
    """

    def __init__(self, dir: Union[str, os.PathLike], notes: Optional[List[str]] = None):
        self.dir = Path(dir)
        self.notes = list(notes or [])
        self._files: Dict[str, str] = dict(_stickslip.tables(os.fspath(self.dir)))
        self._read: Dict[str, Any] = {}

    @property
    def tables(self) -> List[str]:
        """The names of the tables the directory holds (``runs``, ``summary``, ...)."""
        return list(self._files)

    def table(self, name: str):
        """The table ``name`` (a DataFrame), or None where the study has none."""
        if name not in self._files:
            return None
        if name not in self._read:
            self._read[name] = _read_table(self._files[name])
        return self._read[name]

    def __getattr__(self, name: str):
        # A table the engine writes reads as the table or None; any other name is an error.
        if name.startswith("_") or name not in _stickslip.TABLES:
            raise AttributeError(f"a Result has no attribute {name!r} (its tables: {', '.join(_stickslip.TABLES)})")
        return self.table(name)

    def timeseries(self):
        """Every time series the study kept, one table with a ``sample`` column."""
        files = sorted((self.dir / "timeseries").glob("*.parquet"))
        if not files:
            return None
        tables = [_read_table(os.fspath(f)) for f in files]
        try:
            import polars
            return polars.concat(tables)
        except ImportError:
            import pyarrow
            return pyarrow.concat_tables(tables)

    def __repr__(self) -> str:
        return f"stickslip.Result({os.fspath(self.dir)!r}, tables={self.tables})"


def open(dir: Union[str, os.PathLike]) -> Result:
    """The results directory ``dir`` (written by ``run`` here or on the command line)."""
    return Result(dir)


def _command(name: str, study: Study, set, **flags) -> List[str]:
    """What provenance records: the call, written as the command line would be."""
    path, _ = _study(study)
    words = [f"stickslip.{name}", path if path is not None else "<dict>"]
    for field_path, value in _overrides(set):
        words += ["--set", f"{field_path}={value}"]
    for flag, value in flags.items():
        if value is True:
            words.append(f"--{flag}")
        elif value not in (None, False):
            words += [f"--{flag}", str(value)]
    return words


def run(
    study: Study,
    out: Optional[Union[str, os.PathLike]] = None,
    threads: Optional[int] = None,
    set: Optional[Mapping[str, Any]] = None,
    *,
    resume: bool = False,
    force: bool = False,
    figures: bool = True,
) -> Result:
    """Runs a study as ``stickslip run`` does and returns its results.

    ``out`` is the results directory (default: the study's ``output.dir``, else
    ``results/<name>/``); ``threads`` the pool's size (default: one per core);
    ``resume`` and ``force`` as the command line's flags; ``figures=False`` draws
    neither the figures nor report.html (``--no-plot``). The GIL is released while it
    runs. Ctrl-C stops it as SIGINT stops the command: no sample starts after it, what
    ran is journaled, and ``KeyboardInterrupt`` says how many samples are safe;
    ``resume=True`` continues.
    """
    if threads is not None:
        _whole("threads", threads, 1, 4096)
    if resume and force:
        raise ValueError("resume=True continues the run in the directory and force=True starts it over: give one")
    path, text = _study(study)
    command = _command("run", study, set, out=out, threads=threads, resume=resume, force=force)
    dir, notes = _stickslip.run(
        path, text, _overrides(set), None if out is None else os.fspath(out), threads or 0,
        resume, force, figures, command,
    )
    return Result(dir, notes)


@dataclass
class Sample:
    """One sample, as ``stickslip simulate`` prints it, and its time series."""

    sample: int
    grid_point: int
    replicate: int
    parameters: Dict[str, float]
    status: str
    metrics: Optional[Dict[str, Any]]
    error: Optional[str]
    series: Any = field(default=None, repr=False)

    def as_dict(self) -> Dict[str, Any]:
        """The report as ``stickslip simulate`` prints it (without the series)."""
        report = {k: getattr(self, k) for k in ("sample", "grid_point", "replicate", "parameters", "status")}
        if self.metrics is not None:
            report["metrics"] = self.metrics
        if self.error is not None:
            report["error"] = self.error
        return report


def simulate(study: Study = None, sample: int = 0, set: Optional[Mapping[str, Any]] = None, *, series: bool = True) -> Sample:
    """Runs one sample of a study (with no study, the default model) as ``stickslip
    simulate`` does: its metrics as a dict and its time series as a DataFrame
    (``series=False``: none). A sample that fails has ``status == "failed"`` and the
    reason in ``error``."""
    _whole("sample", sample, 0, 2**63 - 1)
    path, text = _study(study)
    with tempfile.TemporaryDirectory(prefix="stickslip-") as tmp:
        file = os.path.join(tmp, "series.parquet") if series else None
        report = json.loads(_stickslip.simulate(path, text, _overrides(set), sample, file))
        table = _read_table(file) if file is not None and os.path.exists(file) else None
    return Sample(
        sample=report["sample"],
        grid_point=report["grid_point"],
        replicate=report["replicate"],
        parameters=report["parameters"],
        status=report["status"],
        metrics=report.get("metrics"),
        error=report.get("error"),
        series=table,
    )


def validate(study: Study, set: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """Checks a study as ``stickslip validate --json`` does: its kind, sample count,
    steps and estimated run time as a dict, or ``StudyError`` with the command line's
    message and the field's path."""
    path, text = _study(study)
    return json.loads(_stickslip.validate(path, text, _overrides(set)))
