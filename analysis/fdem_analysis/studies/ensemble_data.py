"""The data of the study on N meshes per configuration (:mod:`.ensemble_report`): one
group's ``sweep.nc`` over the meshes (:class:`Ensemble`: its values by alpha and mesh,
NaN where a run failed), a statement tested on the ensemble (:class:`Row`), and how the
report writes a number and an interval (:func:`fmt`, :func:`iv_text`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..core.ensemble import Interval
from ..core.io import DAMAGE_CLASSES
from ..plot.sweepplots import REALISATION
from ..sweeps.sweepfile import Sweep
from ..sweeps.sweepdata import run_folder

#: The dimension of the meshes (``mesh.seed`` = 1 .. N) in a ``sweep.nc``.
R = REALISATION


def fmt(v: float, scale: float = 1e-6, digits: int = 1) -> str:
    """``v * scale`` with ``digits`` decimals (MPa by default); ``n/a`` for none or NaN."""
    return "n/a" if v is None or not math.isfinite(v) else f"{v * scale:.{digits}f}"


def iv_text(iv: Interval, scale: float = 1e-6, digits: int = 1) -> str:
    """``81.3 [76.1, 86.5]``: the mean and its 95 % interval (``81.3`` alone with fewer
    than two values)."""
    if iv.n == 0:
        return "n/a"
    if not math.isfinite(iv.low):
        return fmt(iv.mean, scale, digits)
    boot = " (bootstrap)" if iv.method == "bootstrap" else ""
    return (f"{fmt(iv.mean, scale, digits)} [{fmt(iv.low, scale, digits)}, "
            f"{fmt(iv.high, scale, digits)}]{boot}")


@dataclass
class Ensemble:
    """One group of the study: its sweep, folder and ``sweep.nc`` (dims ``alpha_deg``,
    ``realisation`` for a flaw sweep; ``realisation`` alone for a calibration test)."""

    key: str
    sweep: Sweep
    folder: Path
    ds: xr.Dataset

    @property
    def n_meshes(self) -> int:
        return int(self.ds.sizes[R])

    def alpha(self) -> np.ndarray:
        return np.asarray(self.ds["alpha_deg"].values, dtype=float)

    def values(self, name: str, **sel: Any) -> np.ndarray:
        """``name`` as (alpha, realisation) floats (realisation alone for a calibration
        test), NaN where a run failed."""
        ds = self.ds.sel(sel) if sel else self.ds
        da = ds[name]
        dims = [d for d in ("alpha_deg", R) if d in da.dims]
        v = np.asarray(da.transpose(*dims).values, dtype=float)
        done = np.asarray((ds["status"] == "done").transpose(*dims).values)
        return np.where(done, v, np.nan)

    def shares(self, stage: str) -> dict[str, np.ndarray]:
        """Each damage class's share of the joints broken by ``stage``, (alpha,
        realisation)."""
        c = self.ds["broken_by_stage"].sel(stage=stage)
        total = c.sum("damage_class")
        dims = [d for d in ("alpha_deg", R) if d in c.dims]
        done = np.asarray((self.ds["status"] == "done").transpose(*dims).values)
        out = {}
        for cls in DAMAGE_CLASSES:
            v = np.asarray((c.sel(damage_class=cls) / total.where(total > 0))
                           .transpose(*dims).values, dtype=float)
            out[cls] = np.where(done, v, np.nan)
        return out

    def run_dir(self, alpha: float | None, realisation: int) -> Path:
        sel: dict[str, Any] = {R: realisation}
        if alpha is not None:
            sel["alpha_deg"] = alpha
        idx = {d: int(np.nonzero(np.asarray(self.ds[d].values) == v)[0][0])
               for d, v in sel.items()}
        return run_folder(self.ds, self.folder, **idx)


@dataclass
class Row:
    """A statement tested on the ensemble: what we measured, the rule, the verdict and,
    when not resolved, the meshes per configuration that would resolve it."""

    statement: str
    source: str
    measured: str
    rule: str
    verdict: str
    n_to_resolve: int | None = None
    why: str = ""
    parts: list[dict[str, Any]] = field(default_factory=list)


__all__ = ["Ensemble", "R", "Row", "fmt", "iv_text"]
