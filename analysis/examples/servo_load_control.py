"""A servo-controlled test through fmpy's low-level API: load control, then a constant
displacement rate through the peak.

The master drives the FMU itself (``fmpy.fmi2.FMU2Slave``, or ``fmpy.fmi3.FMU3Slave``
with ``--fmi3``): read_model_description, extract, instantiate, parameters set by value
reference, setupExperiment / enterInitializationMode / exitInitializationMode, then one
``doStep`` per communication step h, terminate, freeInstance.

Phase 1, load control: before each step a discrete PI controller sets
``platen_velocity`` so that the ``axial_stress`` output follows the ramp
``sigma_target(t) = rate * t``::

    e_k = rate * t_k - sigma_k
    v_k = clamp(v_ff + Kp * e_k + I_k, 0, v_max)
    I_k+1 = I_k + Ki * h * e_k     (not while v_k is clamped and e_k pushes further out)

up to ``--switch-stress``. Phase 2: a constant displacement rate, ``--hold-velocity``
or else the velocity the controller had settled on at the switch (``v_ff + I``, its
smooth part, without the proportional term's ripple), through the peak until the
``failed`` output is true (or ``--stop-time``).

How the gains follow from the specimen. Between the platens the specimen is a spring:
``d sigma / dt ~= E_app * v / H`` (H the height, E_app the apparent modulus), so the plant
is an integrator of gain ``K = E / H`` [Pa/m]. The controller takes ``E`` and ``H`` from
the case file (for ``ucs``: 55 GPa, 120 mm, so ``K = 4.6e11 Pa/m``); ``--plant-gain``
overrides it.

* Feedforward ``v_ff = rate / K``: the velocity of the ramp if the specimen were as stiff
  as ``E`` says. It carries most of the command, so the loop only corrects the
  difference (the case compensates the joints' penalty compliance, so the FMU's UCS
  specimen gives ``E_app = 54.6 GPa`` at h = 2.5 mm, 99 % of ``E``, measured by the
  convergence study's UCS run; the integral term learns the rest, and the larger
  mismatch of a case run without the compensation, 46 GPa).
* Proportional gain ``Kp = omega_c / K``: with an integrator plant the open loop
  ``K Kp / s`` crosses 1 at ``omega_c = 2 pi f_c``, the closed loop's bandwidth.
* Integral gain ``Ki = Kp * omega_c / 4``: the PI zero a factor 4 below the crossover
  (``Ti = 4 / omega_c``, 0.16 ms at 4 kHz), where it costs 14 degrees of phase; it
  removes the ramp error that a modulus mismatch leaves (``rate (1 - E_app / E) /
  (K Kp)`` with P alone) within a few ``Ti``.
* The upper limit of ``Kp`` is not ``K`` but the specimen's acoustic impedance: a
  change ``dv`` of the platen velocity raises the stress under the top platen at once by
  ``rho c dv`` (``c = sqrt(E / rho)`` = 4.6 km/s, ``rho c = 12 MPa s/m`` for the granite);
  the bottom platen sees it ``H / c = 26 us`` later, so the ``axial_stress`` output (the
  mean of the two) jumps by ``rho c dv / 2`` within the step. The loop therefore rings
  from step to step (the velocity alternates) once ``Kp rho c / 2`` nears 1:
  ``Kp < 2 / (rho c) = 1.66e-7 (m/s)/Pa``, ``f_c < 12 kHz`` for the ucs case (the
  ramp's own ``K Kp h = omega_c h`` per step, 0.25 at 4 kHz and h = 10 us, adds to it).
  The summary reports ``Kp rho c / 2`` (``impedance_ratio``) and the run warns above
  0.5.

The default ``--bandwidth 4000`` [Hz] (``Kp = 5.5e-8 (m/s)/Pa``, ``Ki = 3.4e-4
(m/s)/(Pa s)``, ``impedance_ratio = 0.33``: a gain margin of 3) was chosen by running the
5 mm specimen to 2.5 ms at ``f_c`` = 1, 2, 4, 8, 12 and 16 kHz: the RMS relative error
after 0.2 ms was 3.4, 1.4, 0.30, 0.012 % at 1-8 kHz (the error is the start-up
transient of the integral, ``v_ff`` being 16 % low); 8 kHz (ratio 0.66) alternates
for the first steps, 12 kHz (0.99) and 16 kHz run away to bang-bang between 0 and
``2 v``. The default ``--rate 5e10`` [Pa/s] (50 GPa/s) brings the specimen to 100 MPa in
2 ms at a velocity near the seed paper's 0.1 m/s (0.13 m/s); ``--switch-stress 1.2e8``
[Pa] is about 60 % of the UCS specimen's strength (192 MPa at h = 5 mm, 204 MPa at
2.5 mm). With the defaults the load-control phase tracks the ramp with an RMS relative
error of 0.23 % (max 1.67 %) at h = 2.5 mm and 0.24 % (1.70 %) at 5 mm.

The tracking error is reported (and written into ``servo_summary.json``) as the RMS and
the largest ``|sigma - sigma_target| / sigma_target`` over the load-control phase after
the start-up transient, the points with ``t >= --settle-time`` (default 0.2 ms: about
four axial wave round trips ``2 H / c`` and one ``Ti``).

Commands (from the repository root, after ``scripts/pack-fmu.sh``)::

    python analysis/examples/servo_load_control.py --out out/servo
    python analysis/examples/servo_load_control.py --fmi3 --out out/servo_fmi3
    python analysis/examples/servo_load_control.py --element-size 5e-3 --out out/servo_5mm
    python analysis/examples/servo_load_control.py --element-size 5e-3 --stop-time 2.5e-3 \\
        --switch-stress 8e7 --out out/servo_quick

Written into ``--out`` (default ``out/servo``): ``servo.png`` (target and achieved stress
against time, the tracking error, and the platen velocity), ``servo_history.csv`` (one
row per communication point t_k: ``phase`` 0 load control / 1 hold, the target, the
outputs at t_k, and ``velocity_m_per_s``, the velocity set for the step from t_k; floats
with 17 digits) and ``servo_summary.json`` (gains, errors, switch, peak); with
``--write-result`` the FMU's ``fmu/result.nc`` and ``fmu/summary.json`` too.

Exit codes: 0 done, 1 the simulation failed (or no failure by ``--max-time``), 2 bad
arguments or no FMU.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import sys
import time
import tomllib
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common as common  # noqa: E402

#: Columns of ``servo_history.csv``.
HISTORY_COLUMNS = (
    "time_s", "phase", "target_stress_pa", "axial_stress_pa", "axial_strain",
    "platen_displacement_m", "velocity_m_per_s", "peak_axial_stress_pa",
    "broken_joints", "failed",
)
LOAD, HOLD = 0, 1


@dataclass
class PI:
    """Discrete PI controller with feedforward, output clamp and conditional-integration
    anti-windup (the integral is frozen while the output is clamped and the error pushes
    it further out)."""

    kp: float
    ki: float
    feedforward: float
    v_min: float
    v_max: float
    integral: float = 0.0

    def update(self, error: float, h: float) -> float:
        """The velocity for the next step from the error now; advances the integral."""
        raw = self.feedforward + self.kp * error + self.integral
        v = min(max(raw, self.v_min), self.v_max)
        saturated_high = raw > self.v_max and error > 0
        saturated_low = raw < self.v_min and error < 0
        if not (saturated_high or saturated_low):
            self.integral += self.ki * h * error
        return v

    @property
    def smooth(self) -> float:
        """Feedforward plus integral: the velocity the loop has settled on."""
        return min(max(self.feedforward + self.integral, self.v_min), self.v_max)


@dataclass
class Gains:
    plant_gain_pa_per_m: float
    bandwidth_hz: float
    kp: float
    ki: float
    feedforward_m_per_s: float
    impedance_pa_s_per_m: float
    #: ``Kp rho c / 2``: the loop rings from step to step as it nears 1
    impedance_ratio: float


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Load control (PI on the axial stress) then a constant displacement "
                    "rate through the peak, with fmpy's FMU2Slave / FMU3Slave.")
    common.add_fmu_arguments(p)
    p.add_argument("--rate", type=float, default=5e10,
                   help="target stress rate of the load-control phase [Pa/s] "
                        "[default: 5e10, 50 GPa/s]")
    p.add_argument("--switch-stress", type=float, default=1.2e8,
                   help="axial stress at which load control ends [Pa] [default: 1.2e8]")
    p.add_argument("--hold-velocity", type=float, default=None,
                   help="platen velocity after the switch [m/s] [default: the "
                        "controller's velocity at the switch]")
    p.add_argument("--v-max", type=float, default=0.5,
                   help="upper bound of the platen velocity [m/s] [default: 0.5]")
    p.add_argument("--bandwidth", type=float, default=4000.0,
                   help="closed-loop bandwidth f_c [Hz]: Kp = 2 pi f_c / K, "
                        "Ki = Kp 2 pi f_c / 4 [default: 4000]")
    p.add_argument("--plant-gain", type=float, default=None,
                   help="K = d sigma / d displacement [Pa/m] [default: E / H of the case]")
    p.add_argument("--kp", type=float, default=None,
                   help="proportional gain [(m/s)/Pa] [default: from --bandwidth]")
    p.add_argument("--ki", type=float, default=None,
                   help="integral gain [(m/s)/(Pa s)] [default: from --bandwidth]")
    p.add_argument("--friction", type=float, default=0.5,
                   help="input platen_friction [1] [default: 0.5]")
    p.add_argument("--settle-time", type=float, default=2e-4,
                   help="start-up transient left out of the tracking error [s] "
                        "[default: 2e-4]")
    p.add_argument("--stop-time", type=float, default=None,
                   help="stop time [s] [default: run until the failed output is true]")
    p.add_argument("--max-time", type=float, default=0.02,
                   help="without --stop-time: give up at this time [s] [default: 0.02]")
    p.add_argument("--write-result", action="store_true",
                   help="set output_dir: the FMU writes fmu/result.nc and fmu/summary.json")
    p.add_argument("--out", type=Path, default=Path("out/servo"),
                   help="output folder [default: out/servo]")
    return p


def case_file(case: str, unzipdir: Path) -> Path:
    """The case file the FMU will read: a shipped case in ``resources/`` or a path."""
    if "/" in case or case.endswith(".toml"):
        return Path(case)
    return unzipdir / "resources" / f"{case}.toml"


@dataclass
class Specimen:
    """What the gains need of a case file."""

    youngs_modulus_pa: float
    height_m: float
    density_kg_per_m3: float

    @classmethod
    def of(cls, path: Path) -> Specimen:
        """From a case file (for a disc, the height is its diameter)."""
        with open(path, "rb") as f:
            case = tomllib.load(f)
        geo = case["geometry"]
        height = float(geo["height"]) if "height" in geo else 2.0 * float(geo["radius"])
        return cls(float(case["material"]["youngs_modulus"]), height,
                   float(case["material"]["density"]))

    @property
    def plant_gain(self) -> float:
        """``K = E / H`` [Pa/m]."""
        return self.youngs_modulus_pa / self.height_m

    @property
    def impedance(self) -> float:
        """``rho c = sqrt(E rho)`` [Pa s/m]."""
        return math.sqrt(self.youngs_modulus_pa * self.density_kg_per_m3)


def design_gains(k: float, impedance: float, rate: float, bandwidth_hz: float,
                 kp: float | None = None, ki: float | None = None) -> Gains:
    """The PI gains from the plant gain ``K`` and the bandwidth (see the module text);
    ``impedance`` (``rho c``) gives the stability ratio ``Kp rho c / 2``."""
    w = 2.0 * math.pi * bandwidth_hz
    kp = w / k if kp is None else kp
    ki = kp * w / 4.0 if ki is None else ki
    return Gains(plant_gain_pa_per_m=k, bandwidth_hz=bandwidth_hz, kp=kp, ki=ki,
                 feedforward_m_per_s=rate / k, impedance_pa_s_per_m=impedance,
                 impedance_ratio=kp * impedance / 2.0)


class Slave:
    """The few calls the servo needs, over FMU2Slave or FMU3Slave."""

    def __init__(self, fmu: Path, instance_name: str = "servo") -> None:
        from fmpy import extract, read_model_description

        self.md = read_model_description(str(fmu))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzipdir = Path(extract(str(fmu)))
        kw = dict(guid=self.md.guid, unzipDirectory=str(self.unzipdir),
                  modelIdentifier=self.md.coSimulation.modelIdentifier,
                  instanceName=instance_name)
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave
            self.fmu: Any = FMU3Slave(**kw)
        else:
            from fmpy.fmi2 import FMU2Slave
            self.fmu = FMU2Slave(**kw)
        self.fmu.instantiate()
        self.alive = True

    def set_real(self, names: Sequence[str], values: Sequence[float]) -> None:
        vrs = [self.vr[n] for n in names]
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(vrs, list(values))

    def get_real(self, names: Sequence[str]) -> list[float]:
        vrs = [self.vr[n] for n in names]
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(vrs)

    def get_integer(self, names: Sequence[str]) -> list[int]:
        vrs = [self.vr[n] for n in names]
        return (self.fmu.getInt32 if self.fmi3 else self.fmu.getInteger)(vrs)

    def get_boolean(self, name: str) -> bool:
        return bool(self.fmu.getBoolean([self.vr[name]])[0])

    def set_parameters(self, values: dict[str, Any]) -> None:
        for name, x in values.items():
            vr = [self.vr[name]]
            if isinstance(x, str):
                self.fmu.setString(vr, [x])
            elif isinstance(x, bool):
                self.fmu.setBoolean(vr, [x])
            elif isinstance(x, int):
                (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)(vr, [x])
            else:
                self.set_real([name], [float(x)])

    def initialize(self, parameters: dict[str, Any], stop_time: float) -> None:
        if self.fmi3:
            self.set_parameters(parameters)
            self.fmu.enterInitializationMode(startTime=0.0, stopTime=stop_time)
        else:
            self.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
            self.set_parameters(parameters)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        """Terminate (closes result.nc), free the instance, remove the extracted FMU."""
        if self.alive:
            self.alive = False
            try:
                self.fmu.terminate()
            finally:
                self.fmu.freeInstance()
                shutil.rmtree(self.unzipdir, ignore_errors=True)


def run(args: argparse.Namespace, fmu: Path, out: Path) -> dict[str, Any]:
    """The servo loop; returns the history (column -> list) and the summary."""
    slave = Slave(fmu)
    try:
        specimen = Specimen.of(case_file(args.case, slave.unzipdir))
        k = args.plant_gain or specimen.plant_gain
        gains = design_gains(k, specimen.impedance, args.rate, args.bandwidth,
                             args.kp, args.ki)
        if gains.impedance_ratio > 0.5:
            print(f"warning: Kp rho c / 2 = {gains.impedance_ratio:.2f} > 0.5: the loop "
                  f"will ring or run away (lower --bandwidth or --kp)", file=sys.stderr)
        pi = PI(kp=gains.kp, ki=gains.ki, feedforward=gains.feedforward_m_per_s,
                v_min=0.0, v_max=args.v_max)
        until_failure = args.stop_time is None
        stop_time = args.max_time if until_failure else args.stop_time
        params = common.parameters(args, out / "fmu" if args.write_result else None)
        params["platen_friction"] = float(args.friction)
        slave.initialize(params, stop_time)

        h = args.step
        n = common.n_steps(stop_time, h)
        history: dict[str, list[float]] = {c: [] for c in HISTORY_COLUMNS}
        phase, v_hold, t_switch = LOAD, math.nan, math.nan
        reals = ["axial_stress", "axial_strain", "platen_displacement", "peak_axial_stress"]
        broken = ["broken_joints_tensile", "broken_joints_shear", "broken_joints_mixed"]
        t = 0.0
        for i in range(n + 1):
            t = min(i * h, stop_time)
            stress, strain, disp, peak = slave.get_real(reals)
            failed = slave.get_boolean("failed")
            if phase == LOAD and stress >= args.switch_stress:
                phase, t_switch = HOLD, t
                v_hold = args.hold_velocity if args.hold_velocity is not None else pi.smooth
            target = args.rate * t
            if phase == LOAD:
                v = pi.update(target - stress, h)
            else:
                v = v_hold
            row = (t, phase, target, stress, strain, disp, v, peak,
                   sum(slave.get_integer(broken)), int(failed))
            for c, x in zip(HISTORY_COLUMNS, row):
                history[c].append(x)
            if i == n or (until_failure and failed):
                break
            slave.set_real(["platen_velocity"], [v])
            slave.do_step(t, min((i + 1) * h, stop_time) - t)
        failed = bool(history["failed"][-1])
    finally:
        slave.close()

    summary = {
        "fmu": str(fmu),
        "fmi_version": slave.md.fmiVersion,
        "case": args.case,
        "element_size_m": args.element_size,
        "communication_step_s": args.step,
        "rate_pa_per_s": args.rate,
        "switch_stress_pa": args.switch_stress,
        "v_max_m_per_s": args.v_max,
        "gains": asdict(gains),
        "settle_time_s": args.settle_time,
        "switch_time_s": t_switch,
        "hold_velocity_m_per_s": v_hold,
        **tracking_error(history, args.settle_time),
        "peak_axial_stress_pa": max(history["peak_axial_stress_pa"]),
        "end_time_s": t,
        "failed": failed,
    }
    return {"history": history, "summary": summary}


def tracking_error(history: dict[str, list[float]], settle_time: float) -> dict[str, Any]:
    """RMS and largest relative error of the load-control phase after ``settle_time``."""
    t = np.asarray(history["time_s"])
    phase = np.asarray(history["phase"])
    target = np.asarray(history["target_stress_pa"])
    stress = np.asarray(history["axial_stress_pa"])
    sel = (phase == LOAD) & (t >= settle_time) & (target > 0)
    if not sel.any():
        return {"tracking_points": 0, "rms_relative_error": None,
                "max_relative_error": None, "mean_relative_error": None}
    rel = (stress[sel] - target[sel]) / target[sel]
    return {
        "tracking_points": int(sel.sum()),
        "rms_relative_error": float(np.sqrt(np.mean(rel ** 2))),
        "max_relative_error": float(np.max(np.abs(rel))),
        "mean_relative_error": float(np.mean(rel)),
    }


def write_history(path: Path, history: dict[str, list[float]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(HISTORY_COLUMNS)
        for row in zip(*(history[c] for c in HISTORY_COLUMNS)):
            w.writerow([repr(float(x)) if isinstance(x, float) else str(x) for x in row])


def plot(path: Path, history: dict[str, list[float]], summary: dict[str, Any]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(history["time_s"]) * 1e3
    phase = np.asarray(history["phase"])
    target = np.asarray(history["target_stress_pa"]) / 1e6
    stress = np.asarray(history["axial_stress_pa"]) / 1e6
    v = np.asarray(history["velocity_m_per_s"])
    load = phase == LOAD
    fig, (a1, a2, a3) = plt.subplots(3, 1, sharex=True, figsize=(7.5, 8.0),
                                     height_ratios=(3, 1.5, 2), layout="constrained")
    a1.plot(t[load], target[load], "k--", lw=1.2, label="target (rate t)")
    a1.plot(t, stress, "C0", lw=1.5, label="achieved axial stress")
    a1.axhline(summary["switch_stress_pa"] / 1e6, color="0.6", lw=0.8, ls=":")
    a1.set_ylabel("axial stress [MPa]")
    a1.legend(loc="upper left")
    g = summary["gains"]
    a1.set_title(f"servo: {summary['rate_pa_per_s'] / 1e9:g} GPa/s load control, then "
                 f"{summary['hold_velocity_m_per_s']:.3g} m/s\n"
                 f"Kp = {g['kp']:.3g} (m/s)/Pa, Ki = {g['ki']:.3g} (m/s)/(Pa s), "
                 f"f_c = {g['bandwidth_hz']:g} Hz", fontsize=10)
    sel = load & (np.asarray(history["time_s"]) >= summary["settle_time_s"]) & (target > 0)
    rel = np.full_like(stress, np.nan)
    rel[sel] = 100 * (stress[sel] - target[sel]) / target[sel]
    a2.plot(t, rel, "C3", lw=1.0)
    a2.axhline(0, color="0.6", lw=0.8)
    a2.set_ylabel("tracking error [%]")
    if summary["rms_relative_error"] is not None:
        a2.set_title(f"after {summary['settle_time_s'] * 1e3:g} ms: RMS "
                     f"{100 * summary['rms_relative_error']:.2f} %, max "
                     f"{100 * summary['max_relative_error']:.2f} %", fontsize=9)
    a3.step(t, v, where="post", color="C2", lw=1.2, label="platen_velocity")
    top = max(1.15 * float(np.max(v)), 1e-3)
    v_max = summary["v_max_m_per_s"]
    if v_max <= top:
        a3.axhline(v_max, color="0.6", lw=0.8, ls=":", label="v_max")
    else:
        a3.text(0.01, 0.05, f"bounds [0, {v_max:g}] m/s", transform=a3.transAxes,
                fontsize=8, color="0.4")
    a3.set_ylim(0, top)
    a3.set_ylabel("velocity [m/s]")
    a3.set_xlabel("time [ms]")
    a3.legend(loc="lower right")
    for ax in (a1, a2, a3):
        if math.isfinite(summary["switch_time_s"]):
            ax.axvline(summary["switch_time_s"] * 1e3, color="0.4", lw=0.8, ls="--")
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    common.check_arguments(parser, args)
    why = common.missing_fmpy()
    if why is not None:
        print(f"error: {why}", file=sys.stderr)
        return common.EXIT_USAGE
    for name in ("rate", "switch_stress", "v_max", "bandwidth", "max_time"):
        if not getattr(args, name) > 0:
            parser.error(f"--{name.replace('_', '-')} must be > 0")
    if args.stop_time is not None and not args.stop_time > 0:
        parser.error(f"--stop-time must be > 0, got {args.stop_time}")
    if args.hold_velocity is not None and not 0 <= args.hold_velocity <= args.v_max:
        parser.error("--hold-velocity must be in [0, --v-max]")
    try:
        fmu = common.fmu_path(args.fmu, args.fmi3)
    except common.MissingFmuError as e:
        print(f"error: {e}", file=sys.stderr)
        return common.EXIT_USAGE
    out = args.out
    refused = common.refuse_overwrite(args, out / "fmu") if args.write_result else None
    if refused:
        print(f"error: {refused}", file=sys.stderr)
        return common.EXIT_USAGE
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    try:
        res = run(args, fmu, out)
    except Exception as e:  # fmpy raises FMICallException and plain Exception
        print(f"error: the simulation failed: {e}", file=sys.stderr)
        return common.EXIT_FAILED
    s = res["summary"]
    s["wall_time_s"] = time.perf_counter() - t0
    write_history(out / "servo_history.csv", res["history"])
    (out / "servo_summary.json").write_text(json.dumps(s, indent=2) + "\n", encoding="utf-8")
    plot(out / "servo.png", res["history"], s)

    g = s["gains"]
    print(f"{fmu.name}: K = {g['plant_gain_pa_per_m']:.3g} Pa/m, f_c = "
          f"{g['bandwidth_hz']:g} Hz: Kp = {g['kp']:.3g} (m/s)/Pa, "
          f"Ki = {g['ki']:.3g} (m/s)/(Pa s), v_ff = {g['feedforward_m_per_s']:.4g} m/s")
    if s["rms_relative_error"] is not None:
        print(f"load control ({s['tracking_points']} points after "
              f"{s['settle_time_s']:g} s): RMS relative error "
              f"{100 * s['rms_relative_error']:.3f} %, max {100 * s['max_relative_error']:.3f} %")
    if math.isfinite(s["switch_time_s"]):
        print(f"switched at t = {s['switch_time_s']:.4g} s to "
              f"{s['hold_velocity_m_per_s']:.4g} m/s")
    print(f"peak axial stress {common.mpa(s['peak_axial_stress_pa'])}; end at "
          f"t = {s['end_time_s']:.4g} s, failed = {s['failed']}; "
          f"{s['wall_time_s']:.1f} s of wall time")
    print(f"files: servo.png, servo_history.csv, servo_summary.json"
          + (", fmu/result.nc, fmu/summary.json" if args.write_result else "") + f" in {out}")
    if args.stop_time is None and not s["failed"]:
        print(f"error: no failure by t = {args.max_time:g} s (raise --max-time)",
              file=sys.stderr)
        return common.EXIT_FAILED
    return common.EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
