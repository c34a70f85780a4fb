"""Constant platen velocity through fmpy's ``simulate_fmu``, then the analysis report.

The FMU (FMI 2.0 by default, ``--fmi3`` for the FMI 3.0 one) compresses the specimen at
a constant ``platen_velocity`` and ``platen_friction`` (start values of the two inputs,
which no input signal changes: see ``_common.constant_inputs``) with ``output_dir``
set, so that it writes ``result.nc`` and ``summary.json``; fmpy records every output at
each communication point. Without ``--stop-time`` the run goes on until the ``failed``
output turns true: a ``step_finished`` callback returns False then, and fmpy terminates
the FMU (which closes ``result.nc``) as at a stop time; ``--max-time`` is the backstop.
``python -m fdem_analysis report`` then draws the figures from ``result.nc``.

Commands (from the repository root, after ``scripts/pack-fmu.sh``)::

    python analysis/examples/constant_velocity.py --out out/fmu_ucs
    python analysis/examples/constant_velocity.py --fmi3 --out out/fmu_ucs_fmi3
    python analysis/examples/constant_velocity.py --element-size 5e-3 --stop-time 1e-3 \\
        --out out/fmu_ucs_quick

The first runs the UCS specimen at h = 2.5 mm and 0.1 m/s to failure (peak 204 MPa at
t = 5.3 ms, failed at 5.4 ms; 80 s of wall time on two cores); the last takes 8 s.

Written into ``--out`` (default ``out/constant_velocity``):

* ``fmu/result.nc``, ``fmu/summary.json``: the FMU's own files;
* ``outputs.csv``: every output and input at every communication point (fmpy's result;
  floats with 17 digits);
* the report's figures (``stress_strain.png``, ``crack_counts.png``, ...) and its
  recomputed ``summary.json`` (see ``analysis/README.md``).

Exit codes: 0 done, 1 the simulation or the report failed, 2 bad arguments or no FMU.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

import fdem_analysis  # noqa: E402 (after _common put this checkout's package first)
from fdem_analysis import cli as analysis_cli  # noqa: E402


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Constant platen velocity with fmpy's simulate_fmu, then the "
                    "fdem_analysis report of the FMU's result.nc.")
    common.add_fmu_arguments(p)
    p.add_argument("--velocity", type=float, default=0.1,
                   help="input platen_velocity [m/s] [default: 0.1, the seed paper's]")
    p.add_argument("--friction", type=float, default=0.5,
                   help="input platen_friction [1] [default: 0.5]")
    p.add_argument("--stop-time", type=float, default=None,
                   help="stop time [s] [default: run until the failed output is true]")
    p.add_argument("--max-time", type=float, default=0.02,
                   help="without --stop-time: give up at this time [s] if the specimen "
                        "has not failed (exit code 1) [default: 0.02]")
    p.add_argument("--field-interval", type=float, default=0.0,
                   help="FMU parameter field_interval [s]; 0 = the case's [default: 0]")
    p.add_argument("--out", type=Path, default=Path("out/constant_velocity"),
                   help="output folder [default: out/constant_velocity]")
    return p


def simulate(fmu: Path, args: argparse.Namespace, output_dir: Path) -> np.ndarray:
    """Run the FMU with ``simulate_fmu``; returns fmpy's result (every output and the
    two inputs at every communication point)."""
    import fmpy

    md = fmpy.read_model_description(str(fmu))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    record = outputs + ["platen_velocity", "platen_friction"]
    start_values = common.parameters(args, output_dir)
    start_values["field_interval"] = float(args.field_interval)
    start_values.update(common.constant_inputs(platen_velocity=args.velocity,
                                               platen_friction=args.friction))
    until_failure = args.stop_time is None
    stop_time = args.max_time if until_failure else args.stop_time
    return fmpy.simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=stop_time,
        output_interval=args.step,
        start_values=start_values,
        output=record,
        step_finished=common.stop_when_failed(record) if until_failure else None,
    )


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
    try:
        fmu = common.fmu_path(args.fmu, args.fmi3)
    except common.MissingFmuError as e:
        print(f"error: {e}", file=sys.stderr)
        return common.EXIT_USAGE
    out = args.out
    run_dir = out / "fmu"
    refused = common.refuse_overwrite(args, run_dir)
    if refused:
        print(f"error: {refused}", file=sys.stderr)
        return common.EXIT_USAGE
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    print(f"simulating {fmu.name} ({args.case}, h = {args.element_size:g} m, "
          f"v = {args.velocity:g} m/s, mu = {args.friction:g}) "
          + (f"to t = {args.stop_time:g} s" if args.stop_time is not None
             else f"until failure (at most t = {args.max_time:g} s)"), flush=True)
    try:
        result = simulate(fmu, args, run_dir)
    except Exception as e:  # fmpy raises FMICallException and plain Exception
        print(f"error: the simulation failed: {e}", file=sys.stderr)
        return common.EXIT_FAILED
    wall = time.perf_counter() - t0
    csv_path = common.write_csv(out / "outputs.csv", result)
    last = result[-1]
    print(f"simulated to t = {last['time']:.6g} s in {len(result) - 1} steps, "
          f"{wall:.1f} s of wall time; failed = {bool(last['failed'])}")

    nc = run_dir / "result.nc"
    code = analysis_cli.main(["report", str(nc), "-o", str(out)])
    if code != 0:
        print(f"error: the report of {nc} failed (exit code {code})", file=sys.stderr)
        return common.EXIT_FAILED

    with fdem_analysis.open_result(nc) as ds:
        s = fdem_analysis.summary(ds)
    broken = s["broken_joints"]
    print(f"peak axial stress {common.mpa(s['peak_axial_stress_pa'])} at strain "
          f"{100 * s['axial_strain_at_peak']:.3f} % (t = {s['peak_time_s']:.4g} s); "
          f"FMU output peak_axial_stress {common.mpa(float(last['peak_axial_stress']))}")
    print(f"broken joints: {broken['tensile']} tensile, {broken['shear']} shear, "
          f"{broken['mixed']} mixed; {s['damaged_joints']} damaged; "
          f"{s['fragments']} fragments")
    files = sorted(p for p in out.rglob("*") if p.is_file())
    print("files: " + ", ".join(str(p.relative_to(out)) for p in files) + f" in {out}")
    print(f"outputs: {csv_path}")
    if args.stop_time is None and not bool(last["failed"]):
        print(f"error: no failure by t = {args.max_time:g} s (raise --max-time)",
              file=sys.stderr)
        return common.EXIT_FAILED
    return common.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
