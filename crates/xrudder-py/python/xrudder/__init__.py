"""xrudder from Python: X-rudder AUV vehicles, autopilot designs and simulations.

The work is done by the xrudder Rust library (the same code as the ``xrudder`` command
line tool), through the native module ``xrudder._xrudder``; this module turns its results
into numpy arrays, pandas DataFrames (or dicts of numpy arrays when pandas is not
installed) and dicts.

Units are SI with angles in radians unless a name says otherwise (``_deg``, ``_dps``): the
simulation log's columns keep the CSV's names and units (``heading_deg``, ``depth_m``, ...).

Long runs (:func:`simulate`, :func:`compare`, :func:`montecarlo`) release the GIL, call
``progress(done, total)`` from the calling thread about every 50 ms, and stop cleanly on
Ctrl-C with ``KeyboardInterrupt`` (nothing is returned and no file is written: this module
writes no files at all).
"""

from __future__ import annotations

import io
import json
import math
import os
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._errors import XrudderError, XrudderInputError
from . import _xrudder

try:  # pandas is optional: without it the tables are dicts of numpy arrays
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

__all__ = [
    "Vehicle",
    "PlaneModel",
    "Scenario",
    "Design",
    "design",
    "Run",
    "simulate",
    "Comparison",
    "compare",
    "MonteCarlo",
    "montecarlo",
    "CampaignResult",
    "campaign",
    "Autopilot",
    "MEASUREMENT_NAMES",
    "REFERENCE_NAMES",
    "XrudderError",
    "XrudderInputError",
    "read_csv",
]

__version__ = "0.1.0"

#: The autopilot's measurement, in order: vertical plane [w m/s, q rad/s, θ rad, depth m],
#: horizontal plane [v m/s, r rad/s, ψ rad], roll [p rad/s, φ rad].
MEASUREMENT_NAMES = (
    "w_mps",
    "q_radps",
    "theta_rad",
    "depth_m",
    "v_mps",
    "r_radps",
    "psi_rad",
    "p_radps",
    "phi_rad",
)

#: The autopilot's reference, in order: depth m (down positive), heading rad.
REFERENCE_NAMES = ("depth_m", "heading_rad")

Progress = Optional[Callable[[int, int], Any]]
PathLike = Union[str, "os.PathLike[str]"]


def _table(names: Sequence[str], cols: Sequence[bytes]):
    """Columns (little-endian float64 bytes) as a DataFrame, or a dict without pandas."""
    data = {n: np.frombuffer(c, dtype="<f8").astype(np.float64) for n, c in zip(names, cols)}
    if _pd is None:
        return data
    return _pd.DataFrame(data, columns=list(names))


def _read_csv_exact(source: Any, **kwargs: Any):
    """pandas.read_csv with round-trip float parsing (pandas 3 deprecates the argument, its
    default parser being exact; older ones need it)."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*float_precision.*")
        return _pd.read_csv(source, float_precision="round_trip", **kwargs)


def read_csv(path: PathLike, **kwargs: Any):
    """A CSV the CLI wrote (``xrudder simulate``'s, ``montecarlo.csv``, ...) as a DataFrame
    with every float exactly as written (``float_precision="round_trip"``); keyword
    arguments go to ``pandas.read_csv``. Pass ``dtype="float64"`` for a simulation log:
    a column of ``0`` and ``-0`` would otherwise be read as integers, losing the sign of
    zero that the CSV keeps."""
    if _pd is None:
        with open(os.fspath(path)) as f:
            return _csv_table(f.read())
    return _read_csv_exact(os.fspath(path), **kwargs)


def _csv_table(text: str):
    """CSV text as a DataFrame (exact floats), or a dict of numpy arrays without pandas."""
    if _pd is not None:
        return _read_csv_exact(io.StringIO(text))
    import csv

    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    out: Dict[str, Any] = {}
    for j, name in enumerate(header):
        values = [r[j] for r in body]
        # Whole-number columns (seeds, counts) keep every digit: uint64 (a seed may be up to
        # 2**64 - 1, which a float64 cannot hold).
        if values and all(v.isdigit() for v in values):
            ints = [int(v) for v in values]
            if max(ints) < 2**64:
                out[name] = np.array(ints, dtype=np.uint64)
                continue
        try:
            out[name] = np.array([float(v) if v != "" else math.nan for v in values])
        except ValueError:
            out[name] = np.array(values, dtype=object)
    return out


# ---------------------------------------------------------------------------------------
# Vehicle


class PlaneModel:
    """A linear single-input plane model ẋ = A x + B δ about the trim point.

    Attributes:
        states: the state names (``w, q, theta, depth``; ``v, r, psi``; ``p, phi``).
        A: the n×n state matrix (SI, rad).
        B: the n×1 input matrix (per rad of the plane's virtual deflection).
    """

    def __init__(self, d: Mapping[str, Any]) -> None:
        self.states: Tuple[str, ...] = tuple(d["states"])
        self.A = np.array(d["A"], dtype=np.float64)
        self.B = np.array(d["B"], dtype=np.float64)

    def ss(self):
        """The model as a python-control state space with the full state as output."""
        import control

        n = self.A.shape[0]
        return control.ss(self.A, self.B, np.eye(n), np.zeros((n, 1)))

    def __repr__(self) -> str:
        return f"PlaneModel(states={self.states})"


class Vehicle:
    """A built vehicle (calibrated and trimmed) from a vehicle file (TOML)."""

    def __init__(self, native: "_xrudder.Vehicle") -> None:
        self._v = native

    @classmethod
    def from_file(cls, path: PathLike, preset: Optional[str] = None) -> "Vehicle":
        """Read, check and build the vehicle file ``path``; ``preset`` overrides its
        linear-model preset (``paper-literal``, ``paper-corrected`` for the paper's vehicle).

        Raises:
            XrudderInputError: the file cannot be read or a key is bad (``.file``, ``.key``,
                ``.reason``).
        """
        return cls(_xrudder.Vehicle.from_file(os.fspath(path), preset))

    @property
    def name(self) -> str:
        """The vehicle's name."""
        return self._v.name

    @property
    def source(self) -> str:
        """The vehicle file."""
        return self._v.source

    @property
    def preset(self) -> Optional[str]:
        """The linear-model preset applied (``paper-corrected``, ...), or None."""
        return self._v.preset

    @property
    def effectiveness_matrix(self) -> np.ndarray:
        """T (3×4): the virtual deflections [δr, δs, δp] the four fin angles make (rad per
        rad); the autopilot allocates with its pseudo-inverse."""
        return np.array(self._v.effectiveness_matrix, dtype=np.float64)

    def trim(self) -> Dict[str, Any]:
        """The level-flight trim: ``eta`` [x, y, z, φ, θ, ψ] (m, rad), ``nu`` [u, v, w, p, q,
        r] (m/s, rad/s), ``fins`` (rad), ``virtual_deflection`` [δr, δs, δp] (rad),
        ``thrust_n``, ``shaft_rps``, ``residual`` (N, N·m) and the rest as numbers."""
        t = json.loads(self._v.trim_json())
        for k, v in list(t.items()):
            if isinstance(v, list):
                t[k] = np.array(v, dtype=np.float64)
        return t

    def linearise(self) -> Dict[str, PlaneModel]:
        """The plane models at trim (central differences of the 6-DOF model):
        ``{"vertical": ..., "horizontal": ..., "roll": ...}``, each a :class:`PlaneModel`
        whose ``A``, ``B`` python-control accepts (``control.ss(A, B, C, D)``)."""
        d = json.loads(self._v.linearise_json())
        return {k: PlaneModel(v) for k, v in d.items()}

    def __repr__(self) -> str:
        return f"Vehicle({self.name!r}, {self.source!r})"


# ---------------------------------------------------------------------------------------
# Scenario


class Scenario:
    """A built scenario (its vehicle loaded and trimmed)."""

    def __init__(self, native: "_xrudder.Scenario") -> None:
        self._s = native

    @classmethod
    def from_file(
        cls,
        path: PathLike,
        overrides: Optional[Mapping[str, Any]] = None,
        preset: Optional[str] = None,
    ) -> "Scenario":
        """Read, check and build the scenario file ``path``.

        ``overrides`` maps dotted keys of the scenario file to values, e.g.
        ``{"environment.current_speed_mps": 0.3, "seed": 7}``: the file's TOML is edited
        in memory and checked as the file would be (relative paths stay relative to the
        file; an unknown key or a bad value raises :class:`XrudderInputError` naming it).
        ``preset`` overrides the linear-model preset.
        """
        if overrides is not None and not isinstance(overrides, Mapping):
            raise XrudderInputError("overrides must be a dict", None, "overrides", "not a dict")
        d = dict(overrides) if overrides else None
        return cls(_xrudder.Scenario.from_file(os.fspath(path), preset, d))

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._s.name

    @property
    def source(self) -> str:
        """The scenario file."""
        return self._s.source

    @property
    def control_dt_s(self) -> float:
        """The controller period T, s."""
        return self._s.control_dt_s

    @property
    def duration_s(self) -> float:
        """The simulated duration, s."""
        return self._s.duration_s

    @property
    def seed(self) -> int:
        """The seed of the run's random streams."""
        return self._s.seed

    @property
    def vehicle(self) -> Vehicle:
        """The scenario's vehicle."""
        return Vehicle(self._s.vehicle)

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, {self.source!r})"


# ---------------------------------------------------------------------------------------
# Design

_MATRIX_KEYS = {
    "A", "B", "C", "D", "Q", "K", "S", "Ad", "Bd", "A_m", "B_m", "B_um", "exp_Am_Ts",
    "Phi_Ts", "adaptation_gain", "P", "PB", "reference_model_Ad", "reference_model_Bd",
    "x_trim",
}


def _arrays(v: Any, key: str = "") -> Any:
    """The design JSON with its matrices as numpy arrays and eigenvalues as complex."""
    if isinstance(v, dict):
        return {k: _arrays(x, k) for k, x in v.items()}
    if key == "closed_loop_eigenvalues":
        return np.array([complex(re, im) for re, im in v], dtype=np.complex128)
    if key in _MATRIX_KEYS and isinstance(v, list):
        return np.array(v, dtype=np.float64)
    return v


class Design:
    """Every controller design of a vehicle or a scenario.

    Attributes:
        lqr: per plane (``vertical``, ``horizontal``, ``roll``) a dict like
            ``control.lqr``'s results: ``K`` (1×n), ``S`` (n×n), ``closed_loop_eigenvalues``
            (E, complex, of the continuous A − B K), ``Q``, ``R``, the model ``A``, ``B``,
            ``lqr_design`` (``sampled`` or ``continuous``), ``period_s`` and ``margins``.
        l1ac, mrac: per plane (``vertical``, ``horizontal``) the L1 and MRAC design
            matrices, with ``margins``.
        pid, smc: per plane, or ``{"error": reason}`` when the design was refused.
        trim: the trim point the designs are made at.
        margins: ``{controller: {plane: margins}}`` (gain margin dB, phase margin deg,
            delay margin s, disk margin; the sampled loop as it runs, broken at the plane
            input).
    """

    def __init__(self, native: "_xrudder.Design") -> None:
        self._d = native
        raw = json.loads(native.json())
        self.raw: Dict[str, Any] = raw
        d = _arrays(raw)
        self.trim: Dict[str, Any] = d["trim"]
        self.lqr: Dict[str, Any] = d["lqr"]
        self.l1ac: Dict[str, Any] = d["l1ac"]
        self.mrac: Dict[str, Any] = d["mrac"]
        self.pid: Dict[str, Any] = d["pid"]
        self.smc: Dict[str, Any] = d["smc"]
        self.margins: Dict[str, Dict[str, Any]] = {
            c: {p: v.get("margins") for p, v in d[c].items() if isinstance(v, dict)}
            for c in ("lqr", "l1ac", "mrac", "pid", "smc")
        }

    def export(self) -> bytes:
        """The gains file every controller flies from (``xrudder design --export``'s
        checksummed binary, loaded by ``xrudder-core`` and by :class:`Autopilot`).

        Raises:
            XrudderError: the LQR (which every controller builds on) was refused.
        """
        data, _names, _refused = self._d.export()
        return bytes(data)

    def export_info(self) -> Tuple[bytes, List[str], Dict[str, str]]:
        """:meth:`export` with the controllers in the file and the refused ones' reasons."""
        data, names, refused = self._d.export()
        return bytes(data), list(names), dict(refused)


def design(
    target: Union[Vehicle, Scenario],
    control_dt: float = 0.1,
    lqr_design: str = "sampled",
) -> Design:
    """Design LQR, L1AC, MRAC, PID and SMC.

    For a :class:`Vehicle`: at controller period ``control_dt`` s with the LQR of
    ``lqr_design`` (``"sampled"``: a discrete LQR on the ZOH plane at ``control_dt``;
    ``"continuous"``: the paper's), as ``xrudder design VEHICLE --control-dt T`` does; its
    :meth:`Design.export` designs for the vehicle's default scenario at that period, as
    ``design VEHICLE --export`` does.

    For a :class:`Scenario`: with the scenario's period, tuning and LQR mode
    (``control_dt`` and ``lqr_design`` are ignored), as ``design --scenario`` does.
    """
    if isinstance(target, Scenario):
        return Design(_xrudder.design_scenario(target._s))
    if isinstance(target, Vehicle):
        return Design(_xrudder.design_vehicle(target._v, float(control_dt), lqr_design))
    raise XrudderInputError(
        "design() takes a Vehicle or a Scenario", None, "target", f"got {type(target).__name__}"
    )


# ---------------------------------------------------------------------------------------
# Runs


class Run:
    """One simulated run.

    Attributes:
        data: the log, one row per control step, with the CSV's columns (``xrudder
            simulate``'s CONTROLLER.csv, same names, same float64 values): a pandas
            DataFrame, or a dict of numpy arrays without pandas.
        metrics: the run's metrics (``docs/metrics.md``), name → value (NaN when undefined).
        summary: the run's summary (status, final errors, envelope events, wall time, ...).
    """

    def __init__(self, out: Tuple[List[str], List[bytes], str, List[Tuple[str, float]]]) -> None:
        names, cols, summary, metrics = out
        self.data = _table(names, cols)
        self.metrics: Dict[str, float] = dict(metrics)
        self.summary: Dict[str, Any] = json.loads(summary)

    @property
    def failed(self) -> bool:
        """The run diverged (its log ends at the last finite row)."""
        status = self.summary.get("status")
        return not (isinstance(status, dict) and status.get("status") == "completed")

    def __repr__(self) -> str:
        return f"Run({len(self.data[next(iter(self.data.keys()))]) if len(self.data) else 0} rows, status={self.summary.get('status')!r})"


def _gains_bytes(gains: Any) -> bytes:
    if isinstance(gains, (bytes, bytearray, memoryview)):
        return bytes(gains)
    if isinstance(gains, (str, os.PathLike)):
        path = os.fspath(gains)
        try:
            with open(path, "rb") as f:
                return f.read((1 << 20) + 1)
        except OSError as e:
            raise XrudderInputError(f"{path}: cannot read the file: {e}", path, None, str(e)) from None
    raise XrudderInputError(
        "gains must be bytes (Design.export()) or the path of a gains file",
        None,
        "gains",
        f"got {type(gains).__name__}",
    )


def _check_scenario(scenario: Any) -> "_xrudder.Scenario":
    if not isinstance(scenario, Scenario):
        raise XrudderInputError(
            "expected a Scenario (Scenario.from_file(path))",
            None,
            "scenario",
            f"got {type(scenario).__name__}",
        )
    return scenario._s


def simulate(
    scenario: Scenario,
    controller: str = "lqr",
    gains: Union[bytes, PathLike, None] = None,
    progress: Progress = None,
) -> Run:
    """Run ``scenario`` with ``controller`` (``lqr``, ``l1ac``, ``mrac``, ``pid``, ``smc``),
    designed for it, or flying exported ``gains`` (bytes or a file), as ``xrudder
    simulate`` does; the GIL is released while it runs. ``progress(rows_done, rows_total)``
    is called about every 50 ms.

    Returns:
        a :class:`Run` (``.data``, ``.metrics``, ``.summary``).

    Raises:
        XrudderInputError: a bad controller name or gains; XrudderError: the design was
        refused or the run cannot start; KeyboardInterrupt: Ctrl-C.
    """
    s = _check_scenario(scenario)
    g = None if gains is None else _gains_bytes(gains)
    return Run(_xrudder.simulate(s, controller, g, progress))


class Comparison:
    """Several controllers (and allocators) on one scenario and seed.

    Attributes:
        runs: name (``lqr``, ``l1ac``, ``lqr+failure-aware``, ...) → :class:`Run`.
        metrics: one row per run (index: name), one column per metric (a DataFrame, or a
            dict name → metrics dict without pandas).
        refused: name → reason, for controllers whose design was refused.
    """

    def __init__(self, runs: List[Tuple[str, Any]], refused: List[Tuple[str, str]]) -> None:
        self.runs: Dict[str, Run] = {name: Run(out) for name, out in runs}
        self.refused: Dict[str, str] = dict(refused)
        rows = {name: r.metrics for name, r in self.runs.items()}
        if _pd is not None:
            self.metrics = _pd.DataFrame.from_dict(rows, orient="index")
            self.metrics.index.name = "run"
        else:
            self.metrics = rows


def compare(
    scenario: Scenario,
    controllers: Iterable[str] = ("lqr", "l1ac", "mrac"),
    allocations: Iterable[str] = (),
    progress: Progress = None,
) -> Comparison:
    """Run each controller (× each allocation method: ``pseudo-inverse``, ``weighted``,
    ``redistributed``, ``failure-aware``; default the scenario's) on ``scenario``, as
    ``xrudder compare`` does (without its files); the GIL is released while it runs."""
    s = _check_scenario(scenario)
    runs, refused = _xrudder.compare(s, list(controllers), list(allocations), progress)
    return Comparison(runs, refused)


class MonteCarlo:
    """A Monte Carlo campaign's results.

    Attributes:
        runs: one row per (seed, controller), the columns of ``xrudder montecarlo``'s
            montecarlo.csv (seed, controller, status, the metrics, ...).
        summary: per controller and metric n, mean and quantiles (montecarlo-summary.csv).
        wall_s: wall-clock time of the runs, s.
    """

    def __init__(self, runs_csv: str, summary_csv: str, wall_s: float) -> None:
        self.runs = _csv_table(runs_csv)
        self.summary = _csv_table(summary_csv)
        self.wall_s = wall_s
        self.runs_csv = runs_csv
        self.summary_csv = summary_csv


def montecarlo(
    scenario: Scenario,
    runs: int = 100,
    seed: int = 1,
    controllers: Iterable[str] = ("lqr", "l1ac", "mrac"),
    threads: Optional[int] = None,
    progress: Progress = None,
) -> MonteCarlo:
    """Run ``runs`` seeds ``seed, seed + 1, ...`` of ``scenario`` for each controller on
    ``threads`` threads (default: all cores), as ``xrudder montecarlo`` does; bit-identical
    whatever the thread count. The GIL is released while it runs; ``progress(cases_done,
    cases_total)`` is called about every 50 ms; Ctrl-C stops it (KeyboardInterrupt)."""
    s = _check_scenario(scenario)
    for name, v in (("runs", runs), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise XrudderInputError(f"{name} must be an integer", None, name, f"got {v!r}")
    if seed < 0:
        raise XrudderInputError("seed must be non-negative", None, "seed", f"got {seed}")
    if runs < 1:
        raise XrudderInputError("runs must be at least 1", None, "runs", f"got {runs}")
    a, b, w = _xrudder.montecarlo(s, list(controllers), int(runs), int(seed), threads, progress)
    return MonteCarlo(a, b, w)


class CampaignResult:
    """A robustness campaign flown in memory.

    Attributes:
        runs: one row per run, the columns of ``xrudder campaign``'s runs.csv (index,
            scenario, sample, seed, controller, allocator, the factor columns, the metrics,
            lost_control, ..., success, failed, reason).
        runs_csv: the same as the text of runs.csv.
        wall_s: wall-clock time of the runs, s.
    """

    def __init__(self, runs_csv: str, wall_s: float) -> None:
        self.runs_csv = runs_csv
        self.runs = _csv_table(runs_csv)
        self.wall_s = wall_s


def campaign(
    path: PathLike,
    threads: Optional[int] = None,
    progress: Progress = None,
) -> CampaignResult:
    """Fly the robustness campaign file ``path`` (docs/campaigns.md) on ``threads`` threads
    (default: all cores), as ``xrudder campaign FILE`` does but in memory (no shards, no
    resume, no files). The GIL is released while it runs; ``progress(runs_done,
    runs_total)`` is called about every 50 ms; Ctrl-C stops it (KeyboardInterrupt)."""
    text, wall = _xrudder.campaign(os.fspath(path), threads, progress)
    return CampaignResult(text, wall)


# ---------------------------------------------------------------------------------------
# Autopilot


def _vector(value: Any, names: Sequence[str], what: str) -> List[float]:
    """A dict with exactly ``names`` or a 1-D real array of their length, as floats."""
    if isinstance(value, Mapping):
        keys = set(value.keys())
        missing = [n for n in names if n not in keys]
        extra = sorted(str(k) for k in keys - set(names))
        if missing or extra:
            raise XrudderInputError(
                f"{what}: the keys must be {list(names)}"
                + (f"; missing {missing}" if missing else "")
                + (f"; unknown {extra}" if extra else ""),
                None,
                what,
                "wrong keys",
            )
        value = [value[n] for n in names]
    try:
        a = np.asarray(value)
    except Exception as e:  # noqa: BLE001 - any failure to make an array is a bad input
        raise XrudderInputError(f"{what}: not an array: {e}", None, what, str(e)) from None
    if a.dtype == np.bool_ or a.dtype.kind not in "fiu":
        raise XrudderInputError(
            f"{what}: needs real numbers (float or int), got dtype {a.dtype}",
            None,
            what,
            f"dtype {a.dtype}",
        )
    if a.shape != (len(names),):
        raise XrudderInputError(
            f"{what}: needs shape ({len(names)},) in the order {list(names)}, got shape {a.shape}",
            None,
            what,
            f"shape {a.shape}",
        )
    return [float(x) for x in a.astype(np.float64)]


class Autopilot:
    """One of xrudder's five controllers flown from an exported gains file
    (``xrudder_core::flight::FlightController``: the same autopilot the simulator flies),
    for a simulator of your own.

    Call :meth:`update` every :attr:`call_period_s` seconds.

    Args:
        gains: the bytes of a gains file (:meth:`Design.export`) or its path
            (``xrudder design ... --export FILE``).
        controller: ``lqr``, ``l1ac``, ``mrac``, ``pid`` or ``smc`` (it must be in the file).

    Raises:
        XrudderInputError: the gains are not a valid gains file (``.key`` says where), or
            the controller is not in it.
    """

    def __init__(self, gains: Union[bytes, PathLike], controller: str = "lqr") -> None:
        self._a = _xrudder.Autopilot(_gains_bytes(gains), controller)

    @property
    def call_period_s(self) -> float:
        """How often :meth:`update` must be called, s (the control period, or its 1/hold
        for the L1AC, which adapts faster)."""
        return self._a.call_period_s

    @property
    def controller(self) -> str:
        """The controller's name."""
        return self._a.controller

    def reset(self) -> None:
        """Back to the state just after construction."""
        self._a.reset()

    def update(
        self,
        measurement: Union[Sequence[float], np.ndarray, Mapping[str, float]],
        reference: Union[Sequence[float], np.ndarray, Mapping[str, float]],
        *,
        north_m: float = 0.0,
        east_m: float = 0.0,
        speed_mps: float = math.nan,
        fins_measured_rad: Optional[Sequence[float]] = None,
    ) -> Tuple[np.ndarray, Dict[str, bool]]:
        """One call of the autopilot.

        Args:
            measurement: [w m/s, q rad/s, θ rad, depth m, v m/s, r rad/s, ψ rad, p rad/s,
                φ rad] (:data:`MEASUREMENT_NAMES`), as an array of shape (9,) or a dict of
                those names. A non-finite or implausible value is not an error: the
                autopilot holds its last command and says ``measurement_rejected``.
            reference: [depth m, heading rad] (:data:`REFERENCE_NAMES`), shape (2,) or a
                dict.
            north_m, east_m: position (used only by a mission's line of sight).
            speed_mps: speed through the water for the envelope's low-speed check (NaN:
                not checked).
            fins_measured_rad: the four measured fin angles for the fault detector.

        Returns:
            ``(fins, status)``: the four fin commands, rad (numpy float64, shape (4,)), and
            the status flags ``measurement_rejected``, ``allocation_saturated``,
            ``reference_limited``, ``envelope_violated``, ``mission_complete``.

        Raises:
            XrudderInputError: a wrong shape, dtype or set of keys.
        """
        m = _vector(measurement, MEASUREMENT_NAMES, "measurement")
        r = _vector(reference, REFERENCE_NAMES, "reference")
        f = None
        if fins_measured_rad is not None:
            f = _vector(fins_measured_rad, ("fin1", "fin2", "fin3", "fin4"), "fins_measured_rad")
        for name, v in (("north_m", north_m), ("east_m", east_m), ("speed_mps", speed_mps)):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise XrudderInputError(f"{name} must be a number", None, name, f"got {v!r}")
        fins, status = self._a.update(m, r, float(north_m), float(east_m), float(speed_mps), f)
        return np.array(fins, dtype=np.float64), dict(status)
