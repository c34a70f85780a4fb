"""Calibration to the experiment, in Tatone & Grasselli's order:
``python -m fdem_analysis calibrate -o DIR``.

The elastic constants are the material's (Table 1 of the seed; the joints' compliance is
compensated in the solver). Then two one-parameter fits, each a secant search on the
logarithms, run after run, until the measured value is within the tolerance of the
experiment's:

1. the Brazilian disc (``cases/brazilian.toml``, the flattened disc, whose split starts at
   its centre): the input tensile strength ``material.tensile_strength`` so that the
   tensile strength at crack initiation (``initiation_tensile_strength_pa``: Wang et al.
   2004's ``k 2 P_c / (pi D)``, ``P_c`` the load at the first load drop) is the measured
   9.2 MPa, with ``G_I`` following ``f_t^2`` (``material.fracture_energy_i = G_I0 (f_t /
   f_t0)^2``): the cohesive zone's length ``E G_I / f_t^2`` stays the case's, so the
   specimen's brittleness stays and the strength scales nearly as ``f_t``. Measured
   (cases/README.md): neither ``f_t`` alone (the long cohesive zone makes the strength
   nearly independent of it: 12.7 MPa at 9.2 MPa, 12.2 MPa at 6.7 MPa) nor ``G_I``
   alone (11.1 MPa at ``G_I`` = 8 J m-2) reaches 9.2 MPa;
2. the UCS specimen (``cases/ucs.toml``) with stage 1's ``f_t`` and ``G_I``: the
   cohesion ``c`` (``material.cohesion``) so that the peak axial stress is the measured
   209 MPa. Measured: the 1 mm UCS peak does not follow ``f_t`` (216.2 MPa at 9.2 MPa,
   216.0 MPa at 6.2 MPa): the joints' Mohr-Coulomb strength ``2 c cos(phi) / (1 -
   sin(phi))`` governs it;
3. a check: stage 1's test again with every calibrated value.

Every run is an ordinary ``fdem run`` in ``DIR/<stage>/<key>=<value>/`` (kept: a rerun of
the command reuses the finished runs, so a killed calibration goes on where it stopped).
``DIR/calibration.json`` holds every run and the result; the table for
``cases/README.md`` goes to standard output and ``DIR/calibration.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core import repo
from ..sweeps.runner import SweepLock, default_binary
from ..sweeps.sweepfile import RunSpec, Sweep, SweepError, get_key, load_sweep
from ..sweeps.task import run_one, task_spec


@dataclass(frozen=True)
class Stage:
    """One fit: vary ``key`` of ``case`` until ``measure`` of the summary is ``target``."""

    name: str
    case: str
    key: str
    measure: str
    target: float
    what: str
    unit_scale: float
    unit: str
    lower: float
    upper: float
    #: keys that follow the parameter: (key, power): key = its case value * (value /
    #: the case's value of ``key``) ** power
    follow: tuple[tuple[str, float], ...] = ()


#: The measured values (Lee & Jeon 2011, via the seed's Table 1 and text).
BRAZILIAN_TARGET = 9.2e6
UCS_TARGET = 209e6

#: The most a secant step may change a parameter (factor), so that a flat response does
#: not throw the search out of the physical range.
MAX_STEP_FACTOR = 3.0


def stages(brazilian_target: float, ucs_target: float) -> tuple[Stage, Stage]:
    return (
        Stage("brazilian", "brazilian.toml", "material.tensile_strength",
              "initiation_tensile_strength_pa", brazilian_target,
              "Brazilian tensile strength at crack initiation", 1e-6, "MPa", 1e6, 50e6,
              (("material.fracture_energy_i", 2.0),)),
        Stage("ucs", "ucs.toml", "material.cohesion", "peak_axial_stress_pa",
              ucs_target, "UCS peak axial stress", 1e-6, "MPa", 1e6, 500e6),
    )


def round_sig(x: float, digits: int = 4) -> float:
    """``x`` to ``digits`` significant digits (the case files and folder names stay
    readable; a finer parameter than that is not resolved by the runs anyway)."""
    if x == 0 or not math.isfinite(x):
        return x
    return float(f"{x:.{digits - 1}e}")


def next_value(points: list[tuple[float, float]], target: float, lower: float,
               upper: float, exponent: float) -> float:
    """The next parameter of a secant search on ``log(parameter)`` against
    ``log(measured)``, from ``points`` (parameter, measured) so far. With one point, a
    power law of the given ``exponent`` (``measured ~ parameter ** exponent``). The step
    is limited to :data:`MAX_STEP_FACTOR` and the result to ``[lower, upper]``."""
    x1, y1 = points[-1]
    slope = exponent
    if len(points) >= 2:
        # the two points that bracket the target if there are such, else the last two
        below = [p for p in points if p[1] < target]
        above = [p for p in points if p[1] >= target]
        if below and above:
            a = min(below, key=lambda p: abs(math.log(p[1] / target)))
            b = min(above, key=lambda p: abs(math.log(p[1] / target)))
        else:
            a, b = points[-2], points[-1]
        if a[0] != b[0] and a[1] > 0 and b[1] > 0 and a[1] != b[1]:
            s = math.log(b[1] / a[1]) / math.log(b[0] / a[0])
            if math.isfinite(s) and abs(s) > 1e-3:
                slope = s
        x1, y1 = min((a, b), key=lambda p: abs(math.log(p[1] / target)))
    step = math.log(target / y1) / slope
    step = max(-math.log(MAX_STEP_FACTOR), min(math.log(MAX_STEP_FACTOR), step))
    return min(upper, max(lower, x1 * math.exp(step)))


def _get(data: dict[str, Any], key: str) -> float:
    """The number at ``key`` of a parsed case; a :class:`SweepError` naming the key when
    the case has none."""
    v = get_key(data, key)
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        raise SweepError(f"the case has no number at {key!r} to calibrate")
    return float(v)


def stage_items(stage: Stage, base: dict[str, Any], value: float) -> dict[str, float]:
    """The case keys a stage sets at parameter ``value``: its key, and the keys that
    follow it (rounded as the parameter)."""
    items = {stage.key: value}
    ratio = value / _get(base, stage.key)
    for key, power in stage.follow:
        items[key] = round_sig(_get(base, key) * ratio ** power)
    return items


def _case_sweep(cases: Path, stage: Stage, fixed: dict[str, Any],
                items: dict[str, float]) -> Sweep:
    base = load_sweep(cases / stage.case)
    return Sweep(stage.name, base.title, base.source, base.base, base.base_text, [],
                 {**fixed, **items})


def run_stage(stage: Stage, cases: Path, out: Path, fixed: dict[str, Any], start: float,
              exponent: float, tolerance: float, max_runs: int, binary: str, threads: int,
              element_size: float | None, log: Any) -> dict[str, Any]:
    """Run ``stage``'s search; its record (the runs, the fitted value, whether it met the
    tolerance)."""
    runs: list[dict[str, Any]] = []
    points: list[tuple[float, float]] = []
    value = round_sig(start)
    best: dict[str, Any] | None = None
    base = tomllib.loads((cases / stage.case).read_text(encoding="utf-8"))
    for _ in range(max_runs):
        items = stage_items(stage, base, value)
        sweep = _case_sweep(cases, stage, fixed, items)
        name = "__".join(f"{k.split('.')[-1]}={v:.4g}"
                         for k, v in [*items.items(), *sorted(fixed.items())])
        text = sweep.case_text({}, element_size)
        spec = RunSpec(stage.name, name, dict(items), text, out / stage.name / name)
        print(f"[calibrate] {stage.name}: {stage.key} = {value:.4g} ...", file=log, flush=True)
        record = run_one(task_spec(spec, binary, threads))
        if record.get("status") != "done":
            raise SweepError(f"calibration run {spec.out} failed: {record.get('error')}")
        summary = record["summary"]
        measured = summary.get(stage.measure)
        if measured is None or not math.isfinite(measured) or measured <= 0:
            raise SweepError(f"calibration run {spec.out}: no {stage.measure} in its "
                             "summary.json (no crack initiation or peak was found)")
        rel = measured / stage.target - 1.0
        row = {"value": value, "set": items, "measured": measured, "relative_error": rel,
               "folder": str(spec.out), "reused": bool(record.get("reused")),
               "wall_time_s": record.get("wall_time_s"), "steps": summary.get("steps"),
               "peak_axial_stress_pa": summary.get("peak_axial_stress_pa"),
               "tensile_strength_pa": summary.get("tensile_strength_pa"),
               "initiation_tensile_strength_pa": summary.get("initiation_tensile_strength_pa"),
               "youngs_modulus_pa": summary.get("youngs_modulus_pa")}
        runs.append(row)
        print(f"[calibrate] {stage.name}: {stage.key} = {value:.4g}: {stage.measure} = "
              f"{measured * stage.unit_scale:.3f} {stage.unit} ({100 * rel:+.2f} %), "
              f"{row['wall_time_s'] or 0:.0f} s{' (reused)' if row['reused'] else ''}",
              file=log, flush=True)
        if best is None or abs(rel) < abs(best["relative_error"]):
            best = row
        if abs(rel) <= tolerance:
            break
        points.append((value, measured))
        nxt = round_sig(next_value(points, stage.target, stage.lower, stage.upper, exponent))
        if any(math.isclose(nxt, p[0], rel_tol=1e-9) for p in points):
            break  # the search cannot move at 4 significant digits
        value = nxt
    assert best is not None
    return {"stage": stage.name, "case": stage.case, "key": stage.key,
            "measure": stage.measure, "target": stage.target, "tolerance": tolerance,
            "met": abs(best["relative_error"]) <= tolerance, "value": best["value"],
            "set": best["set"],
            "measured": best["measured"], "relative_error": best["relative_error"],
            "runs": runs, "fixed": dict(fixed)}


def table(result: dict[str, Any]) -> str:
    """The Markdown table of the calibration for cases/README.md."""
    runs = [r for st in result["stages"] for r in st["runs"]]
    total = sum(r.get("wall_time_s") or 0.0 for r in runs)
    total += (result.get("check") or {}).get("wall_time_s") or 0.0
    lines = [f"Calibration at h = {result['element_size_m'] * 1e3:g} mm "
             f"(`python -m fdem_analysis calibrate`; the runs took {total / 60:.0f} min in all "
             f"on {result['threads']} threads, this invocation {result['wall_time_s'] / 60:.0f}"
             " min):", "",
             "| stage | parameter | value | measured | target | error |",
             "|---|---|---|---|---|---|"]
    for st in result["stages"]:
        for k, r in enumerate(st["runs"]):
            chosen = " **(chosen)**" if r["value"] == st["value"] else ""
            lines.append(
                f"| {st['stage']} run {k + 1} | "
                + ", ".join(f"`{key.split('.')[-1]}`" for key in r["set"]) + " | "
                + ", ".join(f"{v:.4g}" for v in r["set"].values()) + f"{chosen} | "
                f"{r['measured'] / 1e6:.2f} MPa | {st['target'] / 1e6:.1f} MPa | "
                f"{100 * r['relative_error']:+.1f} % |")
    chk = result.get("check")
    if chk:
        lines.append(f"| check | all of the above | | {chk['measured'] / 1e6:.2f} MPa | "
                     f"{result['stages'][0]['target'] / 1e6:.1f} MPa | "
                     f"{100 * chk['relative_error']:+.1f} % |")
    lines.append("")
    for st in result["stages"]:
        verdict = "within" if st["met"] else "NOT within"
        what = ", ".join(f"`{key} = {v:.4g}`" for key, v in st["set"].items())
        lines.append(f"- {st['stage']}: {what}, {st['measure']} "
                     f"{st['measured'] / 1e6:.2f} MPa, {verdict} {100 * st['tolerance']:g} % of "
                     f"{st['target'] / 1e6:.1f} MPa.")
    return "\n".join(lines) + "\n"


def main(args: argparse.Namespace) -> int:
    """The ``calibrate`` command; the exit code (1 when a stage misses its tolerance)."""
    t0 = time.time()
    cases: Path = args.cases or repo.CASES
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    binary = args.fdem or default_binary()
    threads = args.threads or (os.cpu_count() or 1)
    brazilian, ucs = stages(args.brazilian_target, args.ucs_target)
    result: dict[str, Any] = {"element_size_m": args.element_size, "threads": threads,
                              "stages": []}
    with SweepLock(out):
        base_b = tomllib.loads((cases / brazilian.case).read_text(encoding="utf-8"))
        base_u = tomllib.loads((cases / ucs.case).read_text(encoding="utf-8"))
        if args.element_size is None:
            result["element_size_m"] = float(base_b["mesh"]["element_size"])
        # strength ~ f_t (exponent 1); UCS peak ~ c (exponent 1: the joints'
        # Mohr-Coulomb strength 2 c cos(phi) / (1 - sin(phi)) governs it), then the
        # secant's own slope
        st1 = run_stage(brazilian, cases, out, {},
                        args.start_tensile_strength or _get(base_b, brazilian.key),
                        1.0, args.brazilian_tolerance, args.max_runs, binary, threads,
                        args.element_size, sys.stdout)
        result["stages"].append(st1)
        fixed = dict(st1["set"])
        st2 = run_stage(ucs, cases, out, fixed, _get(base_u, ucs.key), 1.0,
                        args.ucs_tolerance, args.max_runs, binary, threads, args.element_size,
                        sys.stdout)
        result["stages"].append(st2)
        # the check: stage 1's test again with every calibrated value (stage 2's
        # parameter may move it a little)
        every = {**st1["set"], **st2["set"]}
        check_stage = Stage("brazilian_check", brazilian.case, st2["key"], brazilian.measure,
                            brazilian.target, brazilian.what, 1e-6, "MPa", 0.0, math.inf)
        chk = run_stage(check_stage, cases, out, dict(st1["set"]), st2["value"], 1.0, math.inf,
                        1, binary, threads, args.element_size, sys.stdout)
        result["check"] = {"set": every, "measured": chk["measured"],
                           "relative_error": chk["relative_error"],
                           "folder": chk["runs"][0]["folder"],
                           "wall_time_s": chk["runs"][0]["wall_time_s"]}
    result["wall_time_s"] = time.time() - t0
    result["calibrated"] = {k: v for st in result["stages"] for k, v in st["set"].items()}
    (out / "calibration.json").write_text(json.dumps(result, indent=2) + "\n",
                                          encoding="utf-8")
    text = table(result)
    (out / "calibration.md").write_text(text, encoding="utf-8")
    print(text)
    return 0 if all(st["met"] for st in result["stages"]) else 1
