"""The FMU's cost over the CLI, and the cost of FMU states.

    .venv/bin/python scripts/bench_fmu.py overhead [--element-size 2.5e-3] [--end 1e-3] [--threads 2]
    .venv/bin/python scripts/bench_fmu.py state [--element-size 1e-3] [--threads 2]

`overhead` runs the UCS case to END with the CLI (series every communication step, no
NetCDF) and through the FMI 2 FMU at communication steps of 1 us and 10 us, in two
ways: fmpy's `simulate_fmu` (records every output at every step) and a bare
low-level loop (`doStep` and one `getReal` per step); it prints wall times, the
triangle-steps per second and the overhead against the CLI at the same interval.

`state` builds the UCS model at the element size, steps it to 1e-4 s, and times
`fmi2GetFMUstate` (a new state, and into an existing one), `fmi2SetFMUstate`,
`fmi2SerializedFMUstateSize`, `fmi2SerializeFMUstate` and `fmi2DeSerializeFMUstate`.

Needs `scripts/pack-fmu.sh` and `cargo build --release` first.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FMU = REPO / "target" / "fmu" / "FdemSpecimen.fmu"
FDEM = REPO / "target" / "release" / "fdem"


def case_file(tmp: Path, end: float, interval: float) -> Path:
    text = (REPO / "cases" / "ucs.toml").read_text()
    text = text.replace("[loading.stop]", f"[loading.stop]\nend_time = {end!r}", 1)
    text += f"\n[output]\nseries_interval = {interval!r}\nnetcdf = false\n"
    p = tmp / f"ucs_{interval:g}.toml"
    p.write_text(text)
    return p


def cli(tmp: Path, h: float, end: float, interval: float, threads: int) -> dict:
    case = case_file(tmp, end, interval)
    out = tmp / f"cli_{interval:g}"
    t0 = time.perf_counter()
    subprocess.run([str(FDEM), "run", str(case), "--element-size", str(h), "--out", str(out),
                    "--quiet", "--threads", str(threads)], check=True, capture_output=True)
    wall = time.perf_counter() - t0
    s = json.loads((out / "summary.json").read_text())
    return {"wall": wall, "steps": s["steps"], "triangles": s["triangles"],
            "solver_wall": s["wall_time_s"]}


def fmpy_simulate(h, end, interval, threads):
    from fmpy import simulate_fmu

    t0 = time.perf_counter()
    r = simulate_fmu(str(FMU), stop_time=end, output_interval=interval,
                     start_values={"element_size": h, "threads": threads})
    return {"wall": time.perf_counter() - t0, "rows": len(r)}


def slave(h, threads, tmpdir):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(FMU))
    d = extract(str(FMU), unzipdir=tmpdir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="FdemSpecimen",
                  instanceName="bench")
    s.instantiate()
    s.setReal([vr["element_size"]], [h])
    s.setInteger([vr["threads"]], [threads])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, vr


def raw_loop(h, end, interval, threads, tmpdir):
    t0 = time.perf_counter()
    s, vr = slave(h, threads, tmpdir)
    n = round(end / interval)
    t = 0.0
    a = [vr["axial_stress"]]
    for k in range(n):
        nxt = (k + 1) * interval
        s.doStep(currentCommunicationPoint=t, communicationStepSize=nxt - t)
        t = nxt
        s.getReal(a)
    s.terminate()
    s.freeInstance()
    return {"wall": time.perf_counter() - t0, "steps_done": n}


def overhead(a):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        print(f"UCS at h = {a.element_size:g} m to t = {a.end:g} s, {a.threads} threads")
        for interval in (1e-5, 1e-6):
            c = cli(tmp, a.element_size, a.end, interval, a.threads)
            rate = c["steps"] * c["triangles"] / c["wall"]
            print(f"  interval {interval:g} s: CLI {c['wall']:.2f} s "
                  f"({c['steps']} steps, {c['triangles']} triangles, {rate / 1e6:.2f} M triangle-steps/s)")
            f = fmpy_simulate(a.element_size, a.end, interval, a.threads)
            print(f"    fmpy simulate_fmu   {f['wall']:.2f} s  overhead {100 * (f['wall'] / c['wall'] - 1):+.1f} %")
            r = raw_loop(a.element_size, a.end, interval, a.threads, str(tmp / f"x{interval:g}"))
            print(f"    low-level doStep loop {r['wall']:.2f} s  overhead {100 * (r['wall'] / c['wall'] - 1):+.1f} %")


def state(a):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s, vr = slave(a.element_size, a.threads, tmp)
        build = time.perf_counter() - t0
        t = 0.0
        for k in range(10):
            nxt = (k + 1) * 1e-5
            s.doStep(currentCommunicationPoint=t, communicationStepSize=nxt - t)
            t = nxt
        print(f"UCS at h = {a.element_size:g} m (model built in {build:.2f} s), t = {t:g} s")

        def timed(f, n=20):
            best = float("inf")
            for _ in range(n):
                t1 = time.perf_counter()
                out = f()
                best = min(best, time.perf_counter() - t1)
            return best, out

        tg, st = timed(lambda: s.getFMUstate())
        s.freeFMUstate(st)
        st = s.getFMUstate()
        ti, _ = timed(lambda: s.fmi2GetFMUstate(s.component, __import__("ctypes").byref(st)))
        ts, _ = timed(lambda: s.setFMUstate(st))
        tz, blob = timed(lambda: s.serializeFMUstate(st), n=5)
        td, st2 = timed(lambda: s.deSerializeFMUstate(blob), n=5)
        print(f"  fmi2GetFMUstate (new)       {tg * 1e3:8.2f} ms")
        print(f"  fmi2GetFMUstate (into old)  {ti * 1e3:8.2f} ms")
        print(f"  fmi2SetFMUstate             {ts * 1e3:8.2f} ms")
        print(f"  serialise (size + copy)     {tz * 1e3:8.2f} ms  ({len(blob) / 1e6:.1f} MB)")
        print(f"  deserialise                 {td * 1e3:8.2f} ms")
        s.freeInstance()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=["overhead", "state"])
    p.add_argument("--element-size", type=float, default=None)
    p.add_argument("--end", type=float, default=1e-3)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args(argv)
    for f in (FMU, FDEM):
        if not f.is_file():
            print(f"error: {f} is missing: run scripts/pack-fmu.sh and cargo build --release", file=sys.stderr)
            return 2
    if a.what == "overhead":
        a.element_size = a.element_size or 2.5e-3
        overhead(a)
    else:
        a.element_size = a.element_size or 1e-3
        state(a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
