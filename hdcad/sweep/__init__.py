"""Product-line sweeps: sweep files, their points, and their run on Dask distributed."""

from .run import EngineError, SweepOutcome, run_point, run_sweep
from .spec import Point, Sweep, SweepError, load_sweep

__all__ = ["EngineError", "Point", "Sweep", "SweepError", "SweepOutcome", "load_sweep", "run_point", "run_sweep"]
