"""The ``coalescence`` command (``python -m fdem_analysis coalescence RESULT.nc [-o
DIR]``): one run's initiation, coalescence and network tables (:mod:`.coalescence`)
printed, and with ``-o`` written as CSV and JSON with the figure (:mod:`.coalescence_plots`)
and the trace export (:mod:`.traces`). It lies above the analysis, its figures and its
export, which do not import it.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import xarray as xr

from ..core.digest import is_digest, open_run
from ..core.io import n_frames, open_result
from ..plot import plots
from . import coalescence_plots, traces
from .coalescence import (Coalescence, analyse, initiation_rows, link_rows, network_rows,
                          text_report, to_json)


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("", encoding="utf-8")
        return
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def write_outputs(c: Coalescence, ds: xr.Dataset, out: Path, dpi: int = 150,
                  export: bool = True, stream: Any = None) -> dict[str, Path]:
    """Write ``initiation.csv``, ``coalescence.csv``, ``network.csv``,
    ``coalescence.json``, the figure ``coalescence.png`` and (with geopandas installed)
    the trace export ``traces.gpkg`` into ``out``; returns name -> path."""
    stream = stream or sys.stdout
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    for name, rows in (("initiation.csv", initiation_rows(c)),
                       ("coalescence.csv", link_rows(c)),
                       ("network.csv", network_rows(c))):
        _write_csv(out / name, rows)
        written[name] = out / name
    (out / "coalescence.json").write_text(json.dumps(to_json(c), indent=2) + "\n",
                                          encoding="utf-8")
    written["coalescence.json"] = out / "coalescence.json"
    if n_frames(ds):
        fig = coalescence_plots.coalescence_figure(ds, c)
        written["coalescence.png"] = plots.save(fig, out / "coalescence.png", dpi=dpi)
    if export:
        try:
            written["traces.gpkg"] = traces.export(c, out / "traces.gpkg")
        except traces.ExportUnavailable as e:
            print(f"[coalescence] no trace export: {e}", file=stream, flush=True)
    return written


def main(args: argparse.Namespace) -> int:
    """``python -m fdem_analysis coalescence RESULT.nc [-o DIR]``."""
    digest = is_digest(args.result) or Path(args.result).is_dir()
    with (open_run(args.result) if digest
          else open_result(args.result, engine=args.engine)) as ds:
        c = analyse(ds)
        print(text_report(c), end="", flush=True)
        if args.out is not None:
            written = write_outputs(c, ds, args.out, dpi=args.dpi,
                                    export=not args.no_export)
            for p in written.values():
                print(f"[coalescence] {p}", flush=True)
    return 0


__all__ = ["main", "write_outputs"]
