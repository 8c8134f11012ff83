# Type stubs of the pystarsim package (the C++ API is in _core.pyi).
import os
from typing import Any, Dict, Optional, Tuple

from ._core import (
    Centroid as Centroid, Centroider as Centroider, CorrectionSet as CorrectionSet, Detector as Detector,
    InputError as InputError, Model as Model, OutputError as OutputError, ParamError as ParamError, Psf as Psf,
    Scenario as Scenario, Scene as Scene, Series as Series, StarsimWarning as StarsimWarning,
    __version__ as __version__, analyse as analyse, compensation_methods as compensation_methods,
    extract as extract, fit_fourier2d as fit_fourier2d,
    fit_position_model as fit_position_model, fit_step_model as fit_step_model,
    integrate_step_model as integrate_step_model, s_curve_amplitude as s_curve_amplitude, sensors as sensors,
    square_window as square_window, subpixel as subpixel, uncorrected_metrics as uncorrected_metrics,
)

COMMANDS: Tuple[str, ...]

class Result:
    command: str
    summary: str
    out: Optional[str]
    tables: Dict[str, Any]              # DataFrame per table with pandas, else {column: ndarray}
    arrays: Dict[str, Dict[str, Any]]   # {table: {column: ndarray}}
    units: Dict[str, Dict[str, str]]    # {table: {column: unit}} of the tables from memory
    models: Dict[str, Any]              # {name: Model | CorrectionSet}
    texts: Dict[str, str]
    images: Dict[str, Any]              # {name: float32 ndarray}
    def __init__(self, raw: Dict[str, Any], tables: str) -> None: ...
    @property
    def report(self) -> Optional[str]: ...

def run(command: str, scenario: Optional[Scenario] = None, *, out: Optional[os.PathLike[str] | str] = None,
        force: bool = False, threads: Optional[int] = None, progress: Optional[bool] = None,
        tables: str = "auto", images: bool = True, **options: Any) -> Result: ...
