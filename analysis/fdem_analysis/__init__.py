"""Figures and summaries from the ``result.nc`` of the fdem 2-D FDEM rock-fracture simulator.

* :func:`open_result` opens a result file (xarray, times in plain seconds);
* :func:`summary` recomputes the run summary from the series, as the Rust code does;
* :mod:`fdem_analysis.plot.plots` draws the figures (stress-strain curve, fracture
  pattern, damage progression, crack counts, cross-run comparisons);
* :func:`fdem_analysis.fracture.coalescence.analyse` measures initiation at the flaws'
  tips and centres, which flaw features the cracks link (when, at what stress, in which
  mode) and the crack network's topology (docs/coalescence.md);
* ``python -m fdem_analysis report|compare|coalescence|...`` writes them as PNG, CSV and
  JSON files (:mod:`fdem_analysis.cli`, every command).

The package is five sub-packages in layers, each importing only from itself and those
below it: ``core`` (reading ``result.nc``, summaries, statistics) < ``plot`` <
``fracture`` (the cracks) < ``sweeps`` (dask, SLURM, ``sweep.nc``) < ``studies`` (the
seed's study and its reports, calibration, convergence), with ``cli`` on top
(ARCHITECTURE.md; ``tests/test_layers.py`` holds it).
"""

from .core.io import MissingFieldError, ResultFileError, open_result, ugrid_view
from .core.summary import rust_summary, summary

__all__ = [
    "MissingFieldError",
    "ResultFileError",
    "open_result",
    "rust_summary",
    "summary",
    "ugrid_view",
]
__version__ = "0.1.0"
