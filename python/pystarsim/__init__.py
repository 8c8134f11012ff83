"""pystarsim: starsim's star image simulator from Python.

The C++ core on numpy arrays: scenarios (TOML text, files or dicts, validated
as the command line validates them), rendering (Scene), PSFs (Psf), the
detector chain (Detector), centroiders (Centroider), micro-step analysis
(analyse) and compensation models (fit_step_model, fit_position_model, ...),
and every experiment of the command line (run) with its result tables as
numpy arrays or pandas DataFrames.

The import name is pystarsim: "starsim" on the Python package index is an
unrelated package. Work runs in C++ with the GIL released, on TBB threads;
with multiprocessing use the "spawn" or "forkserver" start method, never
"fork" after pystarsim has run anything (a forked child inherits TBB's pool
in an undefined state). See README.md, section "Python".
"""
from __future__ import annotations

import importlib.util
import os
from typing import Any, Dict, Optional

from ._core import (  # noqa: F401  (the public API)
    Centroid,
    Centroider,
    CorrectionSet,
    Detector,
    InputError,
    Model,
    OutputError,
    ParamError,
    Psf,
    Scenario,
    Scene,
    Series,
    StarsimWarning,
    __version__,
    analyse,
    compensation_methods,
    sensors,
    extract,
    fit_fourier2d,
    fit_position_model,
    fit_step_model,
    integrate_step_model,
    s_curve_amplitude,
    square_window,
    subpixel,
    uncorrected_metrics,
)
from . import _core

COMMANDS = ("render", "microstep", "fieldgrid", "starmap", "attitude", "calibrate", "sweep")


def _have_pandas() -> bool:
    return importlib.util.find_spec("pandas") is not None


class Result:
    """What one run of a command produced (pystarsim.run).

    tables  -- {name: table} for every CSV of the result folder, named by its
               path without '.csv' ("metrics", "runs/centre_x", ...). A table
               is a pandas DataFrame when pandas is installed (tables="auto"),
               its units in DataFrame.attrs["units"], else a dict {column:
               numpy array}. The tables the run computed come from memory,
               exactly as it wrote them, each column of its own type (int64,
               float64, str); any other CSV (a frames_csv angles.csv) is read
               back: int64 for integer columns, float64 for numbers (empty
               cells NaN), str otherwise.
    arrays  -- the same tables, always as dicts of numpy arrays.
    units   -- {name: {column: unit}} of the tables from memory ("px",
               "arcsec", "" for a dimensionless number or a label).
    models  -- {name: Model or CorrectionSet} for the fitted models' JSON files.
    texts   -- {file: text} for the Markdown, TOML and JSON files (report.md, ...).
    images  -- {name: float32 array} for the FITS frames (render, starmap).
    summary -- what `starsim COMMAND` prints.
    out     -- the result folder when run(..., out=DIR) kept one, else None.
    """

    def __init__(self, raw: Dict[str, Any], tables: str):
        self.command: str = raw["command"]
        self.summary: str = raw["summary"]
        self.out: Optional[str] = raw["out"]
        self.arrays: Dict[str, Dict[str, Any]] = raw["tables"]
        self.units: Dict[str, Dict[str, str]] = raw["units"]
        self.models: Dict[str, Any] = raw["models"]
        self.texts: Dict[str, str] = raw["texts"]
        self.images: Dict[str, Any] = raw["images"]
        if tables not in ("auto", "numpy", "pandas"):
            raise ValueError("tables: 'auto', 'numpy' or 'pandas', got %r" % (tables,))
        use_pandas = tables == "pandas" or (tables == "auto" and _have_pandas())
        if use_pandas:
            import pandas as pd  # ImportError for tables="pandas" without pandas
            self.tables: Dict[str, Any] = {}
            for k, v in self.arrays.items():
                df = pd.DataFrame(v)
                df.attrs["units"] = dict(self.units.get(k, {}))
                self.tables[k] = df
        else:
            self.tables = self.arrays

    @property
    def report(self) -> Optional[str]:
        """The Markdown report (report.md), when the command writes one."""
        return self.texts.get("report.md")

    def __repr__(self) -> str:
        return "Result(%s, tables=[%s])" % (self.command, ", ".join(sorted(self.tables)))


def run(command: str, scenario: Optional[Scenario] = None, *, out: Optional[os.PathLike] = None,
        force: bool = False, threads: Optional[int] = None, progress: Optional[bool] = None,
        tables: str = "auto", images: bool = True, **options: Any) -> Result:
    """Run a command of the command line in this process and return its results.

    command   -- render, microstep, fieldgrid, starmap, attitude, calibrate or sweep.
    scenario  -- a Scenario (None: the command's embedded scenario, as
                 `starsim COMMAND` without a file; calibrate and sweep need one).
    out       -- keep the result folder there (replaced as a whole, as --out);
                 None: a private temporary folder, removed after it is read.
                 The folder is byte-identical to `starsim COMMAND --out DIR`'s.
    force     -- replace a non-empty folder that is not a starsim run (--force).
    threads   -- worker threads (None or 0: all cores); results do not depend on it.
    progress  -- progress with ETA on stderr (None: when stderr is a terminal).
    tables    -- "auto" (DataFrames when pandas is installed), "numpy" or "pandas".
    images    -- also read the FITS frames back as arrays (render, starmap).
    options   -- the command's own options: render/starmap frames=, seed=,
                 formats=; attitude attitudes=, seed=; microstep frames_format=;
                 sweep resume=.
    Bad input raises InputError (nothing is written); warnings are issued as
    StarsimWarning; Ctrl-C stops the run and removes its partial output.
    """
    if command not in COMMANDS:
        raise ValueError("run: unknown command %r (%s)" % (command, ", ".join(COMMANDS)))
    raw = _core._run(command, scenario, None if out is None else os.fspath(out), force, threads, progress,
                     images, options)
    return Result(raw, tables)


__all__ = [
    "__version__", "COMMANDS", "Centroid", "Centroider", "CorrectionSet", "Detector", "InputError", "Model", "OutputError",
    "ParamError", "Psf", "Result", "Scenario", "Scene", "Series", "StarsimWarning", "analyse", "compensation_methods",
    "extract", "fit_fourier2d",
    "fit_position_model", "fit_step_model", "integrate_step_model", "run", "s_curve_amplitude", "sensors", "square_window",
    "subpixel", "uncorrected_metrics",
]
