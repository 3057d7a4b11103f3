# Type stubs of the xrudder package (the docstrings in __init__.py give units and meaning).
import os
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._errors import XrudderError as XrudderError, XrudderInputError as XrudderInputError

__version__: str
MEASUREMENT_NAMES: Tuple[str, ...]
REFERENCE_NAMES: Tuple[str, ...]

PathLike = Union[str, os.PathLike[str]]
Progress = Optional[Callable[[int, int], Any]]
# A pandas DataFrame, or a dict of numpy arrays when pandas is not installed.
Table = Any

def read_csv(path: PathLike, **kwargs: Any) -> Table: ...

class PlaneModel:
    states: Tuple[str, ...]
    A: npt.NDArray[np.float64]
    B: npt.NDArray[np.float64]
    def ss(self) -> Any: ...

class Vehicle:
    @classmethod
    def from_file(cls, path: PathLike, preset: Optional[str] = ...) -> Vehicle: ...
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def preset(self) -> Optional[str]: ...
    @property
    def effectiveness_matrix(self) -> npt.NDArray[np.float64]: ...
    def trim(self) -> Dict[str, Any]: ...
    def linearise(self) -> Dict[str, PlaneModel]: ...

class Scenario:
    @classmethod
    def from_file(
        cls,
        path: PathLike,
        overrides: Optional[Mapping[str, Any]] = ...,
        preset: Optional[str] = ...,
    ) -> Scenario: ...
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def control_dt_s(self) -> float: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def seed(self) -> int: ...
    @property
    def vehicle(self) -> Vehicle: ...

class Design:
    raw: Dict[str, Any]
    trim: Dict[str, Any]
    lqr: Dict[str, Dict[str, Any]]
    l1ac: Dict[str, Dict[str, Any]]
    mrac: Dict[str, Dict[str, Any]]
    pid: Dict[str, Any]
    smc: Dict[str, Any]
    margins: Dict[str, Dict[str, Any]]
    def export(self) -> bytes: ...
    def export_info(self) -> Tuple[bytes, List[str], Dict[str, str]]: ...

def design(
    target: Union[Vehicle, Scenario], control_dt: float = ..., lqr_design: str = ...
) -> Design: ...

class Run:
    data: Table
    metrics: Dict[str, float]
    summary: Dict[str, Any]
    @property
    def failed(self) -> bool: ...

def simulate(
    scenario: Scenario,
    controller: str = ...,
    gains: Union[bytes, PathLike, None] = ...,
    progress: Progress = ...,
) -> Run: ...

class Comparison:
    runs: Dict[str, Run]
    metrics: Table
    refused: Dict[str, str]

def compare(
    scenario: Scenario,
    controllers: Iterable[str] = ...,
    allocations: Iterable[str] = ...,
    progress: Progress = ...,
) -> Comparison: ...

class MonteCarlo:
    runs: Table
    summary: Table
    wall_s: float
    runs_csv: str
    summary_csv: str

def montecarlo(
    scenario: Scenario,
    runs: int = ...,
    seed: int = ...,
    controllers: Iterable[str] = ...,
    threads: Optional[int] = ...,
    progress: Progress = ...,
) -> MonteCarlo: ...

class CampaignResult:
    runs: Table
    runs_csv: str
    wall_s: float

def campaign(
    path: PathLike, threads: Optional[int] = ..., progress: Progress = ...
) -> CampaignResult: ...

class Autopilot:
    def __init__(self, gains: Union[bytes, PathLike], controller: str = ...) -> None: ...
    @property
    def call_period_s(self) -> float: ...
    @property
    def controller(self) -> str: ...
    def reset(self) -> None: ...
    def update(
        self,
        measurement: Union[Sequence[float], npt.NDArray[Any], Mapping[str, float]],
        reference: Union[Sequence[float], npt.NDArray[Any], Mapping[str, float]],
        *,
        north_m: float = ...,
        east_m: float = ...,
        speed_mps: float = ...,
        fins_measured_rad: Optional[Sequence[float]] = ...,
    ) -> Tuple[npt.NDArray[np.float64], Dict[str, bool]]: ...
