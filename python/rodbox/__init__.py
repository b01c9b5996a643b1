"""rodbox from Python: run scenarios, studies and diagnoses of the 2D DEM lab of rod soils.

The simulations run in the compiled extension ``rodbox._native`` (the same Rust library as the
``rodbox`` command line, with the GIL released while they run); this module turns their JSON
results into Python objects and numpy arrays.

>>> import rodbox
>>> r = rodbox.run("studies/direct-shear.json")     # or a dict with the same fields
>>> r.phi_origin_deg                                 # headline numbers are attributes
>>> r.curves["shear_stress_kpa"]                     # curves are numpy arrays, units in the names
>>> r.to_dataframe()                                 # the same table as curves.csv (needs pandas)

Ctrl-C during a run stops it and returns the partial result (``r.partial is True``, with a
warning); a second Ctrl-C raises ``KeyboardInterrupt`` at once.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _native
from ._errors import InputError, RodboxError, SimulationError

__all__ = [
    "run",
    "study",
    "diagnose",
    "diagnose_defaults",
    "check",
    "Result",
    "StudyRows",
    "RodboxError",
    "InputError",
    "SimulationError",
    "PartialResultWarning",
    "__version__",
]

__version__: str = _native.__version__

#: A scenario: a dict with the fields of a scenario file, or the path of one.
Spec = Union[Mapping[str, Any], str, "os.PathLike[str]"]
#: A progress callback ``f(fraction, phase)``, or True for a tqdm bar (when tqdm is installed).
Progress = Union[None, bool, Callable[[float, str], Any]]

#: Built-in studies (embedded in the library, like the CLI's ``rodbox study NAME``).
BUILTIN_STUDIES = ("friction", "stiffness", "diameter", "packing")


class PartialResultWarning(UserWarning):
    """Warned when a run was interrupted (Ctrl-C) and its result is partial."""


def _spec_text(spec: Spec) -> tuple[str, str, str]:
    """(JSON text, base folder of relative paths, name for messages) of a scenario."""
    if isinstance(spec, Mapping):
        try:
            text = json.dumps(spec, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise InputError(f"the scenario dict cannot be written as JSON: {e}") from None
        return text, os.getcwd(), "the scenario dict"
    if isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise OSError(f"reading scenario {path}: {e.strerror or e}") from e
        return text, str(path.resolve().parent), f"scenario {path}"
    raise TypeError(f"spec must be a dict or a path to a scenario file, not {type(spec).__name__}")


def _progress_callback(progress: Progress, label: str):
    """The callable handed to the native module, and a function that closes a tqdm bar."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            warnings.warn("progress=True needs tqdm (pip install tqdm); running without a bar", stacklevel=3)
            return None, lambda: None
        bar = tqdm(total=1000, desc=label, unit="‰")

        def cb(fraction: float, phase: str) -> None:
            bar.n = int(round(1000 * fraction))
            bar.set_postfix_str(phase, refresh=False)
            bar.refresh()

        return cb, bar.close
    if callable(progress):
        return progress, lambda: None
    raise TypeError(f"progress must be None, True or a callable f(fraction, phase), not {type(progress).__name__}")


def _table(columns: List[str], rows: Sequence[Sequence[float]]) -> Dict[str, np.ndarray]:
    a = np.asarray(rows, dtype=float).reshape(len(rows), len(columns))
    return {c: a[:, k].copy() for k, c in enumerate(columns)}


class Result:
    """The result of :func:`run`: the same numbers as the CLI's ``result.json``.

    Headline numbers are attributes (``phi_origin_deg``, ``mohr_coulomb`` of a direct shear;
    ``k0``, ``ka``, ``kp_peak`` of a wall test; ``phi_peak_deg`` of a biaxial test; any top-level
    field of ``result.json``). :attr:`curves` holds the table of ``curves.csv`` as numpy arrays by
    column name (units in the names); :meth:`to_dataframe` gives it as a pandas DataFrame.
    """

    def __init__(self, data: Dict[str, Any]):
        #: The whole result, as in ``result.json``.
        self.data: Dict[str, Any] = data

    @property
    def scenario(self) -> str:
        """``direct_shear``, ``retaining_wall`` or ``biaxial``."""
        return self.data["scenario"]

    @property
    def partial(self) -> bool:
        """True when the run was interrupted before its end."""
        return bool(self.data.get("partial", False))

    @property
    def wall_s(self) -> float:
        """Wall-clock seconds of the run."""
        return float(self.data.get("wall_s", float("nan")))

    def __getattr__(self, name: str) -> Any:
        data = self.__dict__.get("data")
        if data is not None and name in data:
            return data[name]
        raise AttributeError(f"{type(self).__name__} of a {data and data.get('scenario')} run has no field {name!r}")

    def __dir__(self) -> List[str]:
        return sorted(set(super().__dir__()) | set(self.data))

    def __repr__(self) -> str:
        keys = {
            "direct_shear": ["phi_origin_deg", "n_particles"],
            "retaining_wall": ["k0", "ka", "kp_peak", "kp_residual"],
            "biaxial": ["phi_peak_deg", "phi_residual_deg"],
        }.get(self.scenario, [])
        fields = ", ".join(f"{k}={self.data.get(k)!r}" for k in keys)
        return f"<rodbox.Result {self.scenario}{' (partial)' if self.partial else ''}: {fields}, wall_s={self.wall_s:.2f}>"

    @property
    def columns(self) -> List[str]:
        """Column names of :attr:`curves`, in the order of ``curves.csv``."""
        return list(self._curve_parts()[0])

    def _curve_parts(self):
        d = self.data
        if self.scenario == "direct_shear":
            tests = d.get("tests", [])
            cols = ["normal_stress_kpa"] + (tests[0]["curve"]["columns"] if tests else [])
            rows = [[t["normal_stress_kpa"], *row] for t in tests for row in t["curve"]["rows"]]
            return cols, rows, None
        if self.scenario == "retaining_wall":
            branches = d.get("branches", [])
            cols = ["branch"] + (branches[0]["curve"]["columns"] if branches else [])
            rows = [row for b in branches for row in b["curve"]["rows"]]
            labels = [b["direction"] for b in branches for _ in b["curve"]["rows"]]
            return cols, rows, labels
        curve = d["curve"]
        return list(curve["columns"]), curve["rows"], None

    @property
    def curves(self) -> Dict[str, np.ndarray]:
        """The table of ``curves.csv`` as ``{column: numpy array}`` (a wall test's ``branch``
        column is an array of strings)."""
        cols, rows, labels = self._curve_parts()
        if labels is None:
            return _table(cols, rows)
        out = {"branch": np.asarray(labels, dtype=str)}
        out.update(_table(cols[1:], rows))
        return out

    def to_dataframe(self):
        """The table of ``curves.csv`` as a pandas DataFrame (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError("Result.to_dataframe needs pandas (pip install pandas); .curves has numpy arrays") from e
        return pd.DataFrame(self.curves, columns=self.columns)

    def to_json(self) -> str:
        """The result as the CLI's ``result.json`` text."""
        return json.dumps(self.data, indent=2)


def _warn_partial(what: str) -> None:
    warnings.warn(f"{what} was interrupted: the result is partial", PartialResultWarning, stacklevel=3)


def run(spec: Spec, *, out: Union[None, str, "os.PathLike[str]"] = None, progress: Progress = None) -> Result:
    """Runs a scenario (a dict with the fields of a scenario file, or the path of one).

    ``out``: a folder that receives the CLI's files (result.json, curves.csv, report.md, plots).
    ``progress``: ``f(fraction, phase)`` called about every 50 ms while it runs, or True for a
    tqdm bar. Raises :class:`InputError` (a ``ValueError``) for a bad field. Ctrl-C returns the
    partial result with a :class:`PartialResultWarning`.
    """
    text, base, origin = _spec_text(spec)
    cb, close = _progress_callback(progress, "run")
    try:
        js, interrupted = _native.run_scenario(
            text, base_dir=base, origin=origin, out=None if out is None else os.fspath(out), progress=cb
        )
    finally:
        close()
    r = Result(json.loads(js))
    if interrupted or r.partial:
        _warn_partial("the run")
    return r


def check(spec: Spec) -> Dict[str, Any]:
    """Validates a scenario without running it; returns it with every default filled in."""
    text, base, origin = _spec_text(spec)
    return json.loads(_native.check_scenario(text, base_dir=base, origin=origin))


class StudyRows(list):
    """The rows of a study (a list of dicts, one per run and per mean over seeds), with the whole
    ``study.json`` as :attr:`study` (conclusions, planned and finished counts)."""

    #: The whole study.json.
    study: Dict[str, Any]
    #: True when the study was interrupted before every run finished.
    partial: bool


def study(
    name_or_spec: Union[str, "os.PathLike[str]", Mapping[str, Any]],
    out: Union[None, str, "os.PathLike[str]"] = None,
    threads: Optional[int] = None,
    quick: bool = False,
    *,
    progress: Progress = None,
):
    """Runs or resumes a parameter study (a built-in name, a study file, or a dict).

    Each finished run is kept in ``out/runs/<key>/result.json``; calling again with the same
    ``out`` skips them, so an interrupted study resumes. ``out`` defaults to
    ``results/<study name>`` as in the CLI; ``threads`` sets the parallel runs (default: all
    cores); ``quick`` runs small sizes for a smoke test. Returns the rows of ``study.json`` as a
    pandas DataFrame when pandas is installed (the full study.json in ``df.attrs["study"]``),
    else as :class:`StudyRows`.
    """
    if isinstance(name_or_spec, Mapping):
        target, is_json = json.dumps(name_or_spec, allow_nan=False), True
        name = str(name_or_spec.get("name", "study"))
    else:
        target, is_json = os.fspath(name_or_spec), False
        if target in BUILTIN_STUDIES:
            name = target
        else:
            try:
                name = str(json.loads(Path(target).read_text(encoding="utf-8")).get("name", Path(target).stem))
            except (OSError, ValueError):
                name = Path(target).stem  # the native loader reports the real problem
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise InputError(f"`threads` = {threads!r} is out of range: allowed an integer >= 1")
    if quick:
        name = f"{name}-quick"
    out_dir = Path(out) if out is not None else Path("results") / name
    cb, close = _progress_callback(progress, name)
    try:
        js, interrupted = _native.run_study(
            target, is_json, os.fspath(out_dir), threads=threads, quick=quick, progress=cb
        )
    finally:
        close()
    output = json.loads(js)
    partial = interrupted or output.get("finished", 0) < output.get("planned", 0)
    if interrupted:
        _warn_partial("the study")
    try:
        import pandas as pd
    except ImportError:
        rows = StudyRows(output["rows"])
        rows.study = output
        rows.partial = partial
        return rows
    df = pd.DataFrame(output["rows"])
    df.attrs["study"] = output
    df.attrs["partial"] = partial
    return df


def _paths(x: Union[str, "os.PathLike[str]", Iterable[Union[str, "os.PathLike[str]"]], None]) -> List[str]:
    if x is None:
        return []
    if isinstance(x, (str, os.PathLike)):
        return [os.fspath(x)]
    return [os.fspath(p) for p in x]


def diagnose(
    scenario: Spec,
    recordings: Union[str, "os.PathLike[str]", Iterable[Union[str, "os.PathLike[str]"]]],
    *,
    packings: Union[None, str, "os.PathLike[str]", Iterable[Union[str, "os.PathLike[str]"]]] = None,
    normal_stress_kpa: Optional[float] = None,
    columns: Union[None, Mapping[str, str], Iterable[str]] = None,
    fit_stiffness: bool = False,
    config: Optional[Mapping[str, Any]] = None,
    out: Union[None, str, "os.PathLike[str]"] = None,
    progress: Progress = None,
) -> Dict[str, Any]:
    """Diagnoses recordings against a scenario, as ``rodbox diagnose``; returns diagnosis.json.

    ``scenario``: a direct_shear or retaining_wall scenario (dict or path). ``recordings``: CSV
    files (direct shear: one per normal stress, ``sigma_<Pa>.csv`` names give the stress).
    ``packings``: one packing CSV per recording (e.g. the settled positions). ``columns``:
    ``{quantity: header}`` mappings. ``fit_stiffness``: calibrate kn and ks with μ. ``config``:
    overrides of the diagnosis settings (see :func:`diagnose_defaults`), e.g.
    ``{"candidates": [], "rate_check": False}`` for the base calibration alone. ``out``: keep
    diagnosis.json, diagnosis.md and the overlays there (default: not kept).
    """
    text, base, origin = _spec_text(scenario)
    if isinstance(columns, Mapping):
        cols = [f"{k}={v}" for k, v in columns.items()]
    else:
        cols = list(columns or [])
    tmp = None
    if out is None:
        tmp = tempfile.mkdtemp(prefix="rodbox-diagnose-")
    out_dir = os.fspath(out) if out is not None else tmp
    cb, close = _progress_callback(progress, "diagnose")
    try:
        js, interrupted = _native.diagnose(
            text,
            base,
            origin,
            _paths(recordings),
            out_dir,
            packings=_paths(packings),
            normal_stress_kpa=normal_stress_kpa,
            columns=cols,
            fit_stiffness=fit_stiffness,
            config_json=None if config is None else json.dumps(config, allow_nan=False),
            progress=cb,
        )
    finally:
        close()
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    if interrupted:
        _warn_partial("the diagnosis")
    return json.loads(js)


def diagnose_defaults(scenario: str = "direct_shear") -> Dict[str, Any]:
    """The default diagnosis settings (``direct_shear`` or ``retaining_wall``), as a dict: the
    fields ``config`` of :func:`diagnose` may override."""
    return json.loads(_native.diagnose_defaults(scenario))
