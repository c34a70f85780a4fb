"""The optional dependencies, each installed by an extra of ``analysis/pyproject.toml``.

The package imports, reads a ``result.nc``, recomputes its summary and draws its figures
without any of them. A command that needs one imports it where it is used, through
:func:`need`, which names the extra to install when it is missing: ``sweep`` (dask,
dask.distributed, dask-jobqueue: the runner of ``sweep``, ``paper`` and ``convergence``),
``fmu`` (fmpy: the FMI masters of ``analysis/examples``), ``vtk`` (the ParaView view),
``ugrid`` (xugrid) and ``network`` (geopandas: the trace export of ``coalescence``).
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: The extra that installs each optional dependency (its top-level module).
EXTRA = {"dask": "sweep", "distributed": "sweep", "dask_jobqueue": "sweep", "yaml": "sweep",
         "fmpy": "fmu", "vtk": "vtk", "xugrid": "ugrid", "geopandas": "network",
         "shapely": "network", "pyogrio": "network"}


class MissingExtraError(ImportError):
    """An optional dependency that a command needs is not installed; the message names
    the extra that installs it."""


def install_hint(extra: str) -> str:
    """How to install an extra: from this checkout, or the package from a registry."""
    return (f"pip install -e 'analysis[{extra}]' from the repository root, or "
            f"pip install 'fdem_analysis[{extra}]'")


def need(module: str, what: str) -> ModuleType:
    """``import module`` (a dotted name) for ``what`` (what needs it, e.g. "the sweep
    runner"); a :class:`MissingExtraError` naming the extra when it is not installed."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        top = module.split(".")[0]
        extra = EXTRA[top]
        raise MissingExtraError(
            f"{what} needs {e.name or top}, which is not installed (the extra {extra!r}: "
            f"{install_hint(extra)})") from e


__all__ = ["EXTRA", "MissingExtraError", "install_hint", "need"]
