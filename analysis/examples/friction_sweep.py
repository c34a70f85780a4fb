"""A sweep of the platen friction with fmpy's ``simulate_fmu``, combined with xarray.

Each value of ``--frictions`` is one ``simulate_fmu`` run of the FMU at a constant
``platen_velocity`` with the ``platen_friction`` input at that value and its own
``output_dir`` (``runs/mu_<value>/result.nc``); ``--jobs N`` runs N of them at a time in
separate processes (``concurrent.futures.ProcessPoolExecutor``, spawned, each FMU
instance with ``--threads`` solver threads, by default the cores shared out). Without
``--stop-time`` each run goes on until its ``failed`` output is true (a
``step_finished`` callback; ``--max-time`` is the backstop).

The runs' ``result.nc`` files are opened with ``fdem_analysis.open_result`` and combined
into one :class:`xarray.Dataset` with a ``platen_friction`` dimension (``sweep.nc``):

* ``axial_stress``, ``axial_strain`` (``platen_friction``, ``series_time``): the series
  of every run on the common time axis of the communication points (NaN after a run's
  end);
* ``peak_axial_stress``, ``axial_strain_at_peak``, ``peak_time``, ``youngs_modulus``,
  ``broken_joints_tensile`` / ``_shear`` / ``_mixed``, ``end_time``, ``failed``
  (``platen_friction``): from ``fdem_analysis.summary`` of each run and its last sample.

Figures: ``peak_vs_friction.png`` (peak stress against friction) and
``stress_strain_overlay.png`` (the stress-strain curves overlaid).

What to expect of the UCS specimen: the friction confines the ends, so before the peak
the specimen is stiffer with more friction (the stress at a given strain does not fall
with the friction), but the effect is small at H / W = 2 and saturates early: the ends
stick fully from about mu = 0.25 (at h = 5 mm and 1 ms, 38.469, 38.581 and 38.581 MPa
for mu = 0, 0.25, 0.5; 0.25 and 0.5 differ by 13 Pa). The strength follows: 190.34,
192.42 and 192.42 MPa at h = 5 mm, 202.02, 204.05 and 204.05 MPa at 2.5 mm, 0.25 and
0.5 equal to 1e-6 (at 5 mm 0.5 is even 0.13 kPa below 0.25).

Commands (from the repository root, after ``scripts/pack-fmu.sh``)::

    python analysis/examples/friction_sweep.py --out out/friction_sweep
    python analysis/examples/friction_sweep.py --frictions 0 0.1 0.25 0.5 1 --jobs 2 \\
        --element-size 5e-3 --out out/friction_sweep_5mm
    python analysis/examples/friction_sweep.py --element-size 5e-3 --stop-time 1e-3 \\
        --jobs 2 --out out/friction_sweep_quick

Exit codes: 0 done, 1 a run failed (or did not fail by ``--max-time``), 2 bad arguments
or no FMU.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

import fdem_analysis  # noqa: E402 (after _common put this checkout's package first)


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Sweep of the platen friction: one simulate_fmu run per value, "
                    "combined into sweep.nc, with figures.")
    common.add_fmu_arguments(p)
    p.add_argument("--frictions", type=float, nargs="+", default=[0.0, 0.25, 0.5],
                   help="platen_friction values [1] [default: 0 0.25 0.5]")
    p.add_argument("--velocity", type=float, default=0.1,
                   help="input platen_velocity [m/s] [default: 0.1]")
    p.add_argument("--stop-time", type=float, default=None,
                   help="stop time [s] [default: each run until its failed output is true]")
    p.add_argument("--max-time", type=float, default=0.02,
                   help="without --stop-time: give up at this time [s] [default: 0.02]")
    p.add_argument("--jobs", type=int, default=1,
                   help="runs at a time, in separate processes [default: 1]")
    p.add_argument("--out", type=Path, default=Path("out/friction_sweep"),
                   help="output folder [default: out/friction_sweep]")
    return p


def run_dir(out: Path, friction: float) -> Path:
    """The output_dir of the run at ``friction``."""
    return out / "runs" / f"mu_{friction:g}"


def run_one(fmu: str, friction: float, velocity: float, params: dict[str, Any],
            stop_time: float, until_failure: bool, step: float) -> dict[str, Any]:
    """One ``simulate_fmu`` run (in a worker process with ``--jobs``); returns what the
    parent reports."""
    import fmpy

    t0 = time.perf_counter()
    record = ["axial_stress", "axial_strain", "peak_axial_stress", "failed"]
    start_values = {**params, **common.constant_inputs(platen_velocity=velocity,
                                                       platen_friction=friction)}
    result = fmpy.simulate_fmu(
        fmu, start_time=0.0, stop_time=stop_time, output_interval=step,
        start_values=start_values, output=record,
        step_finished=common.stop_when_failed(record) if until_failure else None,
    )
    last = result[-1]
    return {
        "friction": friction,
        "end_time": float(last["time"]),
        "axial_stress": float(last["axial_stress"]),
        "failed": bool(last["failed"]),
        "wall_time_s": time.perf_counter() - t0,
    }


def combine(results: Sequence[Path], frictions: Sequence[float],
            failed: Sequence[bool]) -> Any:
    """One Dataset of the runs (``result.nc`` files), along a ``platen_friction``
    dimension; ``failed``: each run's last ``failed`` output."""
    import xarray as xr

    parts = []
    for path, mu, fail in zip(results, frictions, failed):
        with fdem_analysis.open_result(path) as ds:
            s = fdem_analysis.summary(ds)
            series = ds[["axial_stress", "axial_strain"]].load()
        b = s["broken_joints"]
        scalars = {
            "peak_axial_stress": ((), s["peak_axial_stress_pa"],
                                  {"units": "Pa", "long_name": "peak axial stress"}),
            "axial_strain_at_peak": ((), s["axial_strain_at_peak"],
                                     {"units": "1", "long_name": "axial strain at the peak"}),
            "peak_time": ((), s["peak_time_s"], {"units": "s"}),
            "youngs_modulus": ((), np.nan if s["youngs_modulus_pa"] is None
                               else s["youngs_modulus_pa"],
                               {"units": "Pa", "long_name": "secant modulus, 20-50 % of "
                                                            "the peak"}),
            "broken_joints_tensile": ((), b["tensile"], {"units": "1"}),
            "broken_joints_shear": ((), b["shear"], {"units": "1"}),
            "broken_joints_mixed": ((), b["mixed"], {"units": "1"}),
            "end_time": ((), s["end_time_s"], {"units": "s"}),
            "failed": ((), np.int8(fail), {"long_name": "the failed output was true "
                                                        "at the end", "units": "1"}),
        }
        part = series.assign({k: xr.Variable(*v) for k, v in scalars.items()})
        part = part.expand_dims(platen_friction=[float(mu)])
        parts.append(part)
    combined = xr.concat(parts, dim="platen_friction", join="outer",
                         data_vars="all", coords="minimal", compat="override")
    combined["platen_friction"].attrs.update(units="1", long_name="platen friction "
                                                                  "coefficient input")
    combined = combined.drop_vars([v for v in combined.coords
                                   if v not in ("platen_friction", "series_time")])
    # not a result file: none of the runs' global attributes, nor their encodings
    combined.attrs = {"Conventions": "CF-1.11"}
    combined.encoding = {}
    for v in combined.variables.values():
        v.encoding = {}
    return combined


def plot(ds: Any, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mu = ds["platen_friction"].values
    files = []
    fig, ax = plt.subplots(figsize=(5.5, 4.0), layout="constrained")
    ax.plot(mu, ds["peak_axial_stress"].values / 1e6, "o-", color="C0")
    for m, p in zip(mu, ds["peak_axial_stress"].values):
        ax.annotate(f"{p / 1e6:.2f}", (m, p / 1e6), textcoords="offset points",
                    xytext=(0, 6), ha="center", fontsize=8)
    ax.set_xlabel("platen friction coefficient [1]")
    ax.set_ylabel("peak axial stress [MPa]")
    ax.set_title(ds.attrs.get("title", "friction sweep"), fontsize=9)
    ax.grid(alpha=0.3)
    files.append(out / "peak_vs_friction.png")
    fig.savefig(files[-1], dpi=150)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.0, 4.5), layout="constrained")
    for i, m in enumerate(mu):
        run = ds.isel(platen_friction=i)
        ok = np.isfinite(run["axial_stress"].values)
        ax.plot(100 * run["axial_strain"].values[ok], run["axial_stress"].values[ok] / 1e6,
                lw=1.3, label=f"mu = {m:g}")
    ax.set_xlabel("axial strain [%]")
    ax.set_ylabel("axial stress [MPa]")
    ax.set_title(ds.attrs.get("title", "friction sweep"), fontsize=9)
    ax.legend()
    ax.grid(alpha=0.3)
    files.append(out / "stress_strain_overlay.png")
    fig.savefig(files[-1], dpi=150)
    plt.close(fig)
    return files


def main(argv: Sequence[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    common.check_arguments(parser, args)
    why = common.missing_fmpy()
    if why is not None:
        print(f"error: {why}", file=sys.stderr)
        return common.EXIT_USAGE
    if args.stop_time is not None and not args.stop_time > 0:
        parser.error(f"--stop-time must be > 0, got {args.stop_time}")
    if not args.max_time > 0:
        parser.error(f"--max-time must be > 0, got {args.max_time}")
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    if any(not (np.isfinite(m) and m >= 0) for m in args.frictions):
        parser.error("--frictions must be finite and >= 0")
    frictions = sorted(set(args.frictions))
    try:
        fmu = common.fmu_path(args.fmu, args.fmi3)
    except common.MissingFmuError as e:
        print(f"error: {e}", file=sys.stderr)
        return common.EXIT_USAGE
    out = args.out
    refused = common.refuse_overwrite(args, *(run_dir(out, mu) for mu in frictions))
    if refused:
        print(f"error: {refused}", file=sys.stderr)
        return common.EXIT_USAGE
    out.mkdir(parents=True, exist_ok=True)
    jobs = min(args.jobs, len(frictions))
    if args.threads == 0 and jobs > 1:
        args.threads = max(1, (os.cpu_count() or 1) // jobs)
    until_failure = args.stop_time is None
    stop_time = args.max_time if until_failure else args.stop_time

    calls = []
    for mu in frictions:
        params = common.parameters(args, run_dir(out, mu))
        calls.append((str(fmu), mu, args.velocity, params, stop_time, until_failure,
                      args.step))
    t0 = time.perf_counter()
    print(f"{len(frictions)} runs of {fmu.name} ({args.case}, h = {args.element_size:g} m, "
          f"v = {args.velocity:g} m/s), {jobs} at a time, "
          + (f"to t = {args.stop_time:g} s" if not until_failure else "until failure"),
          flush=True)
    try:
        if jobs == 1:
            done = [run_one(*c) for c in calls]
        else:
            ctx = multiprocessing.get_context("spawn")  # no fork of a threaded process
            with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
                done = list(pool.map(run_one, *zip(*calls)))
    except Exception as e:  # fmpy raises FMICallException and plain Exception
        print(f"error: a run failed: {e}", file=sys.stderr)
        return common.EXIT_FAILED
    for d in done:
        print(f"  mu = {d['friction']:g}: t = {d['end_time']:.4g} s, "
              f"axial stress {common.mpa(d['axial_stress'])}, failed = {d['failed']} "
              f"({d['wall_time_s']:.1f} s)")

    ds = combine([run_dir(out, mu) / "result.nc" for mu in frictions], frictions,
                 [d["failed"] for d in done])
    ds.attrs.update(
        title=f"{args.case}, h = {args.element_size * 1e3:g} mm, v = {args.velocity:g} m/s: "
              f"platen friction sweep",
        fmu=fmu.name,
        case=args.case,
        element_size_m=float(args.element_size),
        platen_velocity_m_per_s=float(args.velocity),
        stop=("until failed" if until_failure else f"stop time {args.stop_time:g} s"),
    )
    nc = out / "sweep.nc"
    ds.to_netcdf(nc)
    files = [nc, *plot(ds, out)]
    print("peak axial stress: " + ", ".join(
        f"mu = {m:g}: {common.mpa(p)}" for m, p in
        zip(ds["platen_friction"].values, ds["peak_axial_stress"].values)))
    print(f"files: {', '.join(str(f.relative_to(out)) for f in files)}, runs/mu_*/ in {out} "
          f"({time.perf_counter() - t0:.1f} s)")
    if until_failure and not all(d["failed"] for d in done):
        print(f"error: not every run failed by t = {args.max_time:g} s (raise --max-time)",
              file=sys.stderr)
        return common.EXIT_FAILED
    return common.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
