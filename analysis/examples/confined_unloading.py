"""A confined test that fails by unloading its confinement at constant axial stress: a
servo path a case file cannot express, through the FMU's ``confining_pressure`` input.

The master drives the FMU itself (fmpy's ``FMU2Slave``, or ``FMU3Slave`` with
``--fmi3``), one ``doStep`` per communication step h, in three phases:

0. **Hydrostatic**: the platens close at ``--velocity`` while the master sets the
   confining pressure to the axial stress of the step before (never less than it set
   before, at most ``--confinement``): sigma_1 = sigma_3 rise together, as the case
   file's hydrostatic stage does, until the sides carry ``--confinement``.
1. **Deviatoric**: the confinement held, the platens close at ``--velocity`` until the
   axial stress reaches ``--hold-stress``, a stress the specimen carries under this
   confinement but not without it.
2. **Unloading**: a PI servo on the platen velocity holds the axial stress at
   ``--hold-stress`` (the gains of ``servo_load_control.py``: the specimen between the
   platens is an integrator of gain E / H; ``--bandwidth`` sets the crossover), while the
   confinement falls at ``--unload-rate`` [Pa/s]. The specimen fails when the
   confinement no longer holds sigma_1 up: the axial stress drops below ``(1 -
   --drop) * --hold-stress`` with joints breaking, or the servo runs the platens at its
   limit. The confinement at failure is the point of the envelope this path crosses:
   with Mohr-Coulomb sigma_1 = sigma_c + k sigma_3 (``--sigma-c``, ``--k``, e.g. from
   ``python -m fdem_analysis envelope``) it is ``(hold - sigma_c) / k``, printed beside
   the measured one.

Commands (from the repository root, after ``scripts/pack-fmu.sh``)::

    python analysis/examples/confined_unloading.py --out out/unloading
    python analysis/examples/confined_unloading.py --element-size 5e-3 --velocity 0.3 \\
        --out out/unloading_5mm

Written into ``--out`` (default ``out/unloading``): ``unloading.png`` (stresses and
confinement against time, the stress path sigma_1 against sigma_3),
``unloading_history.csv`` (one row per communication point: phase, the inputs set for
the step from it, the outputs at it) and ``unloading_summary.json`` (the confinement and
time at failure, the prediction, the hold's tracking error). Exit codes: 0 the specimen
failed, 1 it did not by ``--max-time``, 2 bad arguments or no FMU.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402
from servo_load_control import PI, Slave, Specimen, case_file, design_gains  # noqa: E402

HYDROSTATIC, DEVIATORIC, UNLOADING = 0, 1, 2
HISTORY_COLUMNS = ("time_s", "phase", "confining_pressure_pa", "velocity_m_per_s",
                   "axial_stress_pa", "deviatoric_stress_pa", "axial_strain",
                   "lateral_strain", "volumetric_strain", "broken_joints")


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    common.add_fmu_arguments(p)
    p.add_argument("--confinement", type=float, default=20e6,
                   help="the confining pressure of phases 0-1 [Pa] [default: 20e6]")
    p.add_argument("--hold-stress", type=float, default=215e6,
                   help="the axial stress held while the confinement falls [Pa] "
                        "[default: 215e6, between the UCS specimen's unconfined and its "
                        "20 MPa strength]")
    p.add_argument("--unload-rate", type=float, default=2e10,
                   help="the confinement's fall [Pa/s] [default: 2e10, 20 MPa per ms]")
    p.add_argument("--velocity", type=float, default=0.1,
                   help="platen velocity of phases 0-1 [m/s] [default: 0.1]")
    p.add_argument("--bandwidth", type=float, default=4000.0,
                   help="the hold servo's crossover [Hz] [default: 4000]")
    p.add_argument("--v-limit", type=float, default=0.5,
                   help="the hold servo's velocity limit, both ways [m/s] [default: 0.5]")
    p.add_argument("--drop", type=float, default=0.1,
                   help="failure: the axial stress below (1 - drop) hold with joints "
                        "breaking [default: 0.1]")
    p.add_argument("--sigma-c", type=float, default=None,
                   help="Mohr-Coulomb sigma_c of the envelope [Pa], for the prediction")
    p.add_argument("--k", type=float, default=None,
                   help="Mohr-Coulomb slope k of the envelope, for the prediction")
    p.add_argument("--max-time", type=float, default=0.02,
                   help="stop here if the specimen has not failed [s] [default: 0.02]")
    p.add_argument("--out", type=Path, default=Path("out/unloading"))
    p.add_argument("--write-result", action="store_true",
                   help="let the FMU write result.nc and summary.json into OUT/fmu")
    return p


def run(args: argparse.Namespace, fmu: Path, out: Path) -> dict[str, Any]:
    """The three phases; the history and the summary."""
    slave = Slave(fmu, "unloading")
    try:
        spec = Specimen.of(case_file(args.case, slave.unzipdir))
        gains = design_gains(spec.plant_gain, spec.impedance, 0.0, args.bandwidth)
        servo = PI(gains.kp, gains.ki, 0.0, -args.v_limit, args.v_limit)
        params = common.parameters(args, out / "fmu" if args.write_result else None)
        slave.set_real(["platen_velocity", "confining_pressure"], [args.velocity, 0.0])
        slave.initialize(params, args.max_time)
        hist: dict[str, list[float]] = {c: [] for c in HISTORY_COLUMNS}
        t, h, phase = 0.0, args.step, HYDROSTATIC
        p_set, v = 0.0, args.velocity
        t_unload = failure = None
        broken0 = 0
        while t < args.max_time - 0.5 * h:
            sigma, q, eps, lat, vol = slave.get_real(
                ["axial_stress", "deviatoric_stress", "axial_strain", "lateral_strain",
                 "volumetric_strain"])
            broken = sum(slave.get_integer(["broken_joints_tensile", "broken_joints_shear",
                                            "broken_joints_mixed"]))
            if phase == HYDROSTATIC:
                p_set = min(args.confinement, max(p_set, sigma))
                if p_set >= args.confinement:
                    phase = DEVIATORIC
            elif phase == DEVIATORIC and sigma >= args.hold_stress:
                phase, t_unload, broken0 = UNLOADING, t, broken
            if phase == UNLOADING:
                p_set = max(0.0, args.confinement - args.unload_rate * (t - t_unload))
                v = servo.update(args.hold_stress - sigma, h)
                dropped = sigma < (1.0 - args.drop) * args.hold_stress and broken > broken0
                pinned = abs(v) >= args.v_limit and t - t_unload > 10 * h
                if failure is None and (dropped or pinned):
                    failure = {"time_s": t, "confining_pressure_pa": hist["confining_pressure_pa"][-1],
                               "axial_stress_pa": sigma, "by": "drop" if dropped else "servo limit"}
            else:
                v = args.velocity
            for name, x in zip(HISTORY_COLUMNS, (t, phase, p_set, v, sigma, q, eps, lat, vol,
                                                 broken)):
                hist[name].append(float(x))
            if failure is not None:
                break
            slave.set_real(["platen_velocity", "confining_pressure"], [v, p_set])
            slave.do_step(t, h)
            t += h
    finally:
        slave.close()
    unload = np.array(hist["phase"]) == UNLOADING
    held = np.array(hist["axial_stress_pa"])[unload]
    err = (np.abs(held - args.hold_stress) / args.hold_stress) if held.size else np.array([])
    predicted = None
    if args.sigma_c is not None and args.k is not None:
        predicted = max(0.0, (args.hold_stress - args.sigma_c) / args.k)
    summary = {
        "confinement_pa": args.confinement, "hold_stress_pa": args.hold_stress,
        "unload_rate_pa_per_s": args.unload_rate, "unloading_start_s": t_unload,
        "failure": failure, "predicted_failure_confinement_pa": predicted,
        "hold_error_rms": float(np.sqrt(np.mean(err[:-1] ** 2))) if err.size > 1 else None,
        "hold_error_max": float(err[:-1].max()) if err.size > 1 else None,
        "gains": {"kp": gains.kp, "ki": gains.ki, "impedance_ratio": gains.impedance_ratio},
        "steps": len(hist["time_s"]),
    }
    return {"history": hist, "summary": summary}


def plot(path: Path, hist: dict[str, list[float]], summary: dict[str, Any]) -> None:
    from matplotlib.figure import Figure

    t = np.array(hist["time_s"]) * 1e3
    fig = Figure(figsize=(9.6, 4.0))
    a1, a2 = fig.subplots(1, 2)
    a1.plot(t, np.array(hist["axial_stress_pa"]) / 1e6, label="sigma_1 (axial)")
    a1.plot(t, np.array(hist["confining_pressure_pa"]) / 1e6, label="sigma_3 (set)")
    a1.set_xlabel("time [ms]")
    a1.set_ylabel("stress [MPa]")
    a1.legend(fontsize=8)
    a2.plot(np.array(hist["confining_pressure_pa"]) / 1e6,
            np.array(hist["axial_stress_pa"]) / 1e6, "-")
    f = summary.get("failure")
    if f:
        a2.plot([f["confining_pressure_pa"] / 1e6], [f["axial_stress_pa"] / 1e6], "rx",
                label="failure")
    if summary.get("predicted_failure_confinement_pa") is not None:
        a2.axvline(summary["predicted_failure_confinement_pa"] / 1e6, ls=":", color="k",
                   label="Mohr-Coulomb envelope")
    a2.set_xlabel("sigma_3 [MPa]")
    a2.set_ylabel("sigma_1 [MPa]")
    a2.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    p = make_parser()
    args = p.parse_args(argv)
    common.check_arguments(p, args)
    for name in ("confinement", "hold_stress", "unload_rate", "velocity"):
        x = getattr(args, name)
        if not (math.isfinite(x) and x > 0):
            p.error(f"--{name.replace('_', '-')} must be finite and > 0, got {x}")
    missing = common.missing_fmpy()
    if missing:
        print(missing, file=sys.stderr)
        return 2
    try:
        fmu = common.fmu_path(args.fmu, args.fmi3)
    except common.MissingFmuError as e:
        print(f"confined_unloading: {e}", file=sys.stderr)
        return 2
    if args.write_result:
        refused = common.refuse_overwrite(args, args.out / "fmu")
        if refused:
            print(refused, file=sys.stderr)
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    r = run(args, fmu, args.out)
    hist, summary = r["history"], r["summary"]
    with open(args.out / "unloading_history.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(HISTORY_COLUMNS)
        for row in zip(*(hist[c] for c in HISTORY_COLUMNS)):
            w.writerow([f"{x:.17g}" for x in row])
    (args.out / "unloading_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot(args.out / "unloading.png", hist, summary)
    f = summary["failure"]
    if f is None:
        print(f"confined_unloading: no failure by {args.max_time:g} s", file=sys.stderr)
        return 1
    pred = summary["predicted_failure_confinement_pa"]
    print(f"failed at t = {f['time_s'] * 1e3:.3f} ms ({f['by']}), confinement "
          f"{f['confining_pressure_pa'] / 1e6:.2f} MPa, axial stress "
          f"{f['axial_stress_pa'] / 1e6:.1f} MPa"
          + (f"; Mohr-Coulomb predicts {pred / 1e6:.2f} MPa" if pred is not None else "")
          + f"; hold error rms {summary['hold_error_rms']:.2%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
