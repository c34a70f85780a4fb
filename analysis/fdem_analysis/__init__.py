"""Figures and summaries from the ``result.nc`` of the fdem 2-D FDEM rock-fracture simulator.

* :func:`open_result` opens a result file (xarray, times in plain seconds);
* :func:`summary` recomputes the run summary from the series, as the Rust code does;
* :mod:`fdem_analysis.plots` draws the figures (stress-strain curve, fracture pattern,
  damage progression, crack counts, cross-run comparisons);
* ``python -m fdem_analysis report|compare`` writes them as PNG files.
"""

from .io import MissingFieldError, ResultFileError, open_result, ugrid_view
from .summary import rust_summary, summary

__all__ = [
    "MissingFieldError",
    "ResultFileError",
    "open_result",
    "rust_summary",
    "summary",
    "ugrid_view",
]
__version__ = "0.1.0"
