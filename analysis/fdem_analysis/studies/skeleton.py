"""The skeleton of every ``REPORT.md`` of the seed's study, the single-mesh report's
(:mod:`.report`) and the ensemble's (:mod:`.ensemble_report`): both are made of these
parts, in this order, with their own tables and verdicts in between:

1. the figures, drawn into ``figures/`` (:class:`Figures`) with the seed's reference lines
   (:func:`seed_references`), named by the seed's figure numbers (:data:`FIGURE_IDS`);
2. the timing, measured once the figures are drawn (:func:`measured`), and the provenance
   (:func:`provenance`: commits, machine, time);
3. the text: the title and introduction (:func:`header`), how the report was made
   (:func:`how_made`, with :func:`provenance_line` and :func:`wall_time`), what is
   assumed (:func:`assumed`: the flaw geometry, :func:`flaw_table`, and the material,
   :func:`material_text`), the sections, the notes (:func:`notes_text`) and the wall
   times (:func:`wall_times`);
4. ``REPORT.md`` and ``study.json`` written, and with ``--publish`` copied with the
   figures and tables (:func:`write_report_files`, :func:`publish_study`).

A calibration run's numbers come from :func:`calibration_run`; a study's wall time over
its invocations from :func:`study_time` and :func:`invocations_note`.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time
import tomllib
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from ..core import repo
from ..core.digest import open_run, run_result
from ..core.summary import summary
from ..plot import plots, sweepplots
from ..sweeps.sweepfile import Sweep
from .seed import SEED_DOUBLE_HIGH, SEED_SINGLE_0, SEED_TABLE1, SEED_UCS_SIM

#: The seed's figure numbers of a flaw sweep's parts: (its section's figures, the time
#: progression, the pattern grid, the stress-strain curves).
FIGURE_IDS = {"single_flaw": ("Figs. 6-14", "fig06", "fig07-12", "fig13"),
              "double_flaw": ("Figs. 15-22", "fig15", "fig16-20", "fig21")}

#: A report's groups: key -> (sweep, folder, run records).
Groups = dict[str, tuple[Sweep, Path, list[dict[str, Any]]]]


def flaw_what(key: str) -> str:
    """A flaw sweep in the figures' titles."""
    return "single flaw" if key == "single_flaw" else "double flaw (\u03b1 = secondary)"


def section_what(key: str) -> str:
    """A flaw sweep in its section's heading."""
    return ("Single flaw" if key == "single_flaw"
            else "Double flaw (alpha = the secondary flaw's angle)")


class Figures:
    """A report's figures: each drawn into ``folder`` (created) at ``dpi`` (at most its own
    ``dpi_max``), its name kept in the order drawn; ``announce`` prints a line for each."""

    def __init__(self, folder: Path, dpi: int, announce: bool = False) -> None:
        self.folder = folder
        self.dpi = dpi
        self.announce = announce
        self.names: dict[str, str] = {}
        folder.mkdir(parents=True, exist_ok=True)

    def save(self, name: str, fig: Any, dpi_max: int | None = None) -> None:
        plots.save(fig, self.folder / name, dpi=min(self.dpi, dpi_max) if dpi_max else self.dpi)
        self.names[name] = name
        if self.announce:
            print(f"[paper] {self.folder / name}", flush=True)

    def links(self, captions: Iterable[tuple[str, str]], spaced: bool = False) -> list[str]:
        """``![caption](figures/name)`` of those of ``captions`` (name, caption) drawn; with
        ``spaced``, a blank line after each."""
        out = []
        for name, cap in captions:
            if name in self.names:
                out += [f"![{cap}](figures/{name})"] + ([""] if spaced else [])
        return out


def seed_references() -> list[sweepplots.Reference]:
    """The seed's numbers drawn in the peak-against-alpha figure (Figs. 14 and 22)."""
    return [sweepplots.Reference("seed text: single flaw \u2248 90 MPa at \u03b1 = 0",
                                 [SEED_SINGLE_0], [0], style="none", colour="#1f77b4"),
            sweepplots.Reference("seed text: double flaw \u2248 90 MPa at \u03b1 = 60-90",
                                 [SEED_DOUBLE_HIGH] * 3, [60, 75, 90], style="none",
                                 colour="#ff7f0e"),
            sweepplots.Reference("seed: intact UCS, HOSS", [SEED_UCS_SIM], style=":")]


def measured(timing: dict[str, Any] | Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """The study's timing (:func:`study_time`), measured now where it is a callable: after
    the figures, so that it holds the whole command's time."""
    return timing() if callable(timing) else timing


def element_size_of(h: float | None, runs: Iterable[dict[str, Any] | None]) -> float | None:
    """``h``, else the element size of the first calibration run of ``runs``."""
    if h is not None:
        return h
    return next((c["element_size_m"] for c in runs if c is not None), None)


def header(title: str, intro: str) -> list[str]:
    """The report's title and its introduction."""
    return [f"# {title}", "", intro, ""]


def how_made(bullets: Sequence[str]) -> list[str]:
    """The section on how the report was made: the command, the provenance, the cluster,
    the wall time, the element size (``bullets``, each a Markdown list item)."""
    return ["## How this report was made", "", *bullets, ""]


def wall_time(timing: dict[str, Any]) -> str:
    """The study's wall time, bold, and how it adds up over the invocations."""
    return f"**{dur(study_time(timing))}**{invocations_note(timing)}"


def assumed(intro: Sequence[str], flawed: Iterable[tuple[str, Sweep]], groups: Groups
            ) -> list[str]:
    """What is assumed: ``intro``, each flaw sweep's flaw table and the material."""
    out = ["## What is assumed", "", *intro]
    for key, sweep in flawed:
        out += [f"**{key.replace('_', ' ')}** ({sweep.base.name}):", ""]
        out += flaw_table(sweep) + [""]
    return out + [material_text(groups), ""]


def notes_text(notes: Path | None) -> list[str]:
    """The text of the notes file (``--notes``), if there is one."""
    if notes is None or not notes.is_file():
        return []
    return [notes.read_text(encoding="utf-8").strip(), ""]


def wall_times(heading: str, sentence: str, rows: Sequence[str]) -> list[str]:
    """The last section: the study's wall time in a sentence, then every run's (``rows``)."""
    return [heading, "", sentence, "", *rows, ""]


def study_record(prov: dict[str, Any], timing: dict[str, Any], h: float | None,
                 **more: Any) -> dict[str, Any]:
    """``study.json``: the provenance, the timing, the element size and ``more``."""
    return {"provenance": prov, "timing": timing, "element_size_m": h, **more}


def write_report_files(out: Path, lines: Sequence[str], record: dict[str, Any],
                       figures: dict[str, str], publish: Path | None, files: Iterable[Path],
                       sweeps: dict[str, Path]) -> Path:
    """Write ``out/REPORT.md`` (``lines``) and ``out/study.json`` (``record``); with
    ``publish``, copy them there with the ``figures``, the ``files`` and the ``sweeps``'
    tables (:func:`publish_study`). Returns the report's path."""
    text = "\n".join(lines).rstrip() + "\n"
    (out / "REPORT.md").write_text(text, encoding="utf-8")
    (out / "study.json").write_text(json.dumps(record, indent=2, default=str) + "\n",
                                    encoding="utf-8")
    print(f"[paper] wrote {out / 'REPORT.md'} ({len(figures)} figures)", flush=True)
    if publish is not None:
        publish_study(out, publish, figures, files, sweeps)
    return out / "REPORT.md"


def calibration_run(folder: Path) -> dict[str, Any] | None:
    """A calibration run's summary recomputed from its ``result.nc``, with the wall time,
    steps and speed of its own ``summary.json`` and the ``path``; None without a result."""
    path = run_result(folder)
    if not path.is_file():
        return None
    with open_run(path) as ds:
        s = summary(ds)
    try:
        rust = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        rust = {}
    return {**s, "wall_time_s": rust.get("wall_time_s"), "steps": rust.get("steps", s["steps"]),
            "triangle_steps_per_second": rust.get("triangle_steps_per_second"), "path": path}


def git(*args: str) -> str | None:
    """``git ARGS`` in the repository: its output, or None where git fails."""
    try:
        p = subprocess.run(["git", *args], capture_output=True, text=True, timeout=10,
                           cwd=repo.ROOT)
    except (OSError, subprocess.SubprocessError):
        return None
    return p.stdout.strip() if p.returncode == 0 else None


def provenance() -> dict[str, Any]:
    """The commit (and whether the tree had changes), machine and time."""
    commit = git("rev-parse", "HEAD")
    # the report's own copies (docs/paper) do not make the code dirty
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".",
                 ":(exclude)docs/paper")
    solver = git("log", "-1", "--format=%H", "--", "src", "Cargo.toml", "Cargo.lock")
    solver_dirty = git("status", "--porcelain", "--untracked-files=no", "--", "src",
                        "Cargo.toml", "Cargo.lock")
    return {
        "commit": commit,
        "dirty": bool(dirty),
        "solver_commit": solver,
        "solver_dirty": bool(solver_dirty),
        "host": platform.node(),
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "cpu": cpu_name(),
        "date": time.strftime("%Y-%m-%d %H:%M %Z"),
        "python": sys.version.split()[0],
    }


def provenance_line(prov: dict[str, Any]) -> str:
    """The report's bullet of :func:`provenance`: the commits, the time and the machine."""
    dirty = " (with uncommitted changes)" if prov["dirty"] else ""
    solver_dirty = " (with uncommitted changes)" if prov["solver_dirty"] else ""
    return (f"- Commit `{prov['commit'] or 'unknown'}`{dirty}; the solver (`src/`, "
            f"`Cargo.lock`) as of commit `{prov['solver_commit'] or 'unknown'}`{solver_dirty}; "
            f"written {prov['date']} on `{prov['host']}` ({prov['cores']} cores, "
            f"{prov['cpu']}).")


def solver_commits_line(groups: dict[str, Any]) -> str:
    """The report's bullet of the solver commits the runs were computed with (each run's
    ``sweep_run.json``, which its digest keeps), with how many runs each."""
    counts: dict[str, int] = {}
    for _sweep, _folder, records in groups.values():
        for r in records:
            if r.get("status") == "done":
                c = str(r.get("solver_commit") or "unknown")
                counts[c] = counts.get(c, 0) + 1
    if not counts:
        return "- No run finished."
    parts = [f"`{c}` ({n} run{'s' if n != 1 else ''})" for c, n in
             sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))]
    return f"- The runs were computed by the solver (`src/`) of commit {', '.join(parts)}."


def missing_runs(groups: dict[str, Any]) -> list[str]:
    """A section naming the runs that are not in the report (no finished run and no
    digest in the study's folder), one line a configuration with the meshes it lacks, or
    nothing when every run is there."""
    rows = [(key, r) for key, (_s, _f, records) in groups.items() for r in records
            if r.get("status") != "done"]
    if not rows:
        return []
    total = sum(len(records) for _s, _f, records in groups.values())
    lacking: dict[tuple[str, str, str], list[str]] = {}
    for key, r in rows:
        name = str(r.get("name"))
        config, _, mesh = name.rpartition("realisation=")
        config = config.rstrip("_") or "-"
        lacking.setdefault((key, config, str(r.get("status"))), []).append(mesh or name)
    L = ["## Runs not in this report", "",
         f"{len(rows)} of the study's {total} runs are not in this report (not run yet, "
         "or failed): every number and verdict below is over the runs that are, and each "
         "configuration's N says how many meshes it has.", ""]
    for (key, config, status), meshes in lacking.items():
        where = key if config == "-" else f"{key}, {config.replace('=', ' = ')}"
        L.append(f"- {where}: {status}, mesh{'es' if len(meshes) > 1 else ''} "
                 f"{', '.join(meshes)}")
    return [*L, ""]


def cpu_name() -> str:
    """The processor's model name (``/proc/cpuinfo``)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def dur(s: float | None) -> str:
    """A wall time: ``95 s``, or ``3.2 min`` from two minutes on."""
    if s is None or not math.isfinite(s):
        return "n/a"
    return f"{s / 60:.1f} min" if s >= 120 else f"{s:.0f} s"


def flaw_table(sweep: Sweep) -> list[str]:
    """The flaws of a sweep's base case as a Markdown table (the swept angle named)."""
    data = tomllib.loads(sweep.base_text)
    rows = ["| flaw | centre (x, y) [mm] | length [mm] | aperture [mm] | angle |",
            "|---|---|---|---|---|"]
    swept = {a.key: a for a in sweep.axes}
    for i, f in enumerate(data.get("geometry", {}).get("flaws", [])):
        key = f"geometry.flaws[{i}].angle_deg"
        ang = (f"alpha = {', '.join(str(v) for v in swept[key].values)} deg (swept)"
               if key in swept else f"{f['angle_deg']:g} deg")
        rows.append(f"| {i} | ({f['centre'][0] * 1e3:g}, {f['centre'][1] * 1e3:g}) | "
                    f"{f['length'] * 1e3:g} | {f.get('aperture', 0.0) * 1e3:g} | {ang} |")
    return rows


def material_text(groups: Groups) -> str:
    """The specimen, material and loading of the flawed cases, read from the base case."""
    sweep = next((s for s, _, _ in groups.values() if s.axes), None)
    if sweep is None:
        return ""
    c = tomllib.loads(sweep.base_text)
    m, g, ld = c["material"], c["geometry"], c["loading"]
    stop = c["loading"].get("stop", {})
    rule = (f"Runs stop when the stress falls below {stop['post_peak_fraction']:.0%} of its "
            "peak." if "post_peak_fraction" in stop else "")
    # the solver's default compensates the joints' penalty compliance (src/setup/case/types.rs)
    comp = ("its compliance compensated" if c.get("solver", {}).get(
        "compensate_joint_compliance", True) else "its compliance NOT compensated")
    comp += ": `[solver] compensate_joint_compliance`"
    # the calibration (`fdem_analysis calibrate`) fits f_t and c (with G_I, which Table 1
    # lacks); any other value off Table 1 is the case author's, not a calibrated one
    seed, calibrated, other = [], [], []
    for key, label, scale, unit in (("youngs_modulus", "E", 1e9, "GPa"),
                                    ("poissons_ratio", "nu", 1.0, ""),
                                    ("tensile_strength", "f_t", 1e6, "MPa"),
                                    ("cohesion", "c", 1e6, "MPa"),
                                    ("friction_angle_deg", "phi", 1.0, "deg")):
        v, t1 = float(m[key]), SEED_TABLE1[key]
        text = f"{label} {v / scale:.4g}{' ' + unit if unit else ''}"
        if math.isclose(v, t1, rel_tol=1e-9):
            seed.append(text)
        elif key in ("tensile_strength", "cohesion"):
            calibrated.append(f"{text} (Table 1: {t1 / scale:.4g})")
        else:
            other.append(f"{text} (Table 1: {t1 / scale:.4g})")
    g_i = f"G_I = {m['fracture_energy_i']:g} J/m2"
    return (f"Specimen {g.get('width', 0) * 1e3:g} x {g.get('height', 0) * 1e3:g} mm, plane "
            f"stress. The seed's Table 1: {', '.join(seed) or 'none of its values'}. "
            + (f"Calibrated to the experiment (`cases/README.md`, \"Calibration to the "
               f"experiment\": the Brazilian test for f_t and G_I, then the UCS for c, at "
               f"h = 1 mm): {', '.join(calibrated)}, {g_i}. "
               if calibrated else f"{g_i} (ours). ")
            + (f"Not Table 1's and not part of the calibration (the case's own): "
               f"{', '.join(other)}. " if other else "")
            + f"Top platen at {ld['platen_velocity']:g} m/s, platen friction "
            f"{ld['platen_friction']:g} (the seed's). Chosen, not fitted: G_II = "
            f"{m['fracture_energy_ii']:g} J/m2, joint penalty "
            f"{m['joint_penalty'] / m['youngs_modulus']:g} E ({comp}), contact penalty "
            f"{m['contact_penalty'] / m['youngs_modulus']:g} E and the rest "
            f"(`cases/README.md`). {rule}")


def study_time(timing: dict[str, Any]) -> float | None:
    """The wall time of the invocations that made runs (a study resumed after a kill adds
    up); those that found every run finished only redrew the report."""
    inv = timing.get("invocations", [])
    runs = [i["wall_time_s"] for i in inv if i.get("runs_run", 0) > 0]
    if runs:
        return float(sum(runs))
    return timing.get("total_wall_time_s")


def invocations_note(timing: dict[str, Any]) -> str:
    """How the wall time adds up over the invocations (resumed, or only redrawn)."""
    inv = timing.get("invocations", [])
    with_runs = [i for i in inv if i.get("runs_run", 0) > 0]
    rest = [i for i in inv if i.get("runs_run", 0) == 0]
    parts = []
    if len(with_runs) > 1:
        parts.append(f"over {len(with_runs)} invocations that made runs (a resumed study "
                     "adds up)")
    if with_runs and rest:
        parts.append(f"{len(rest)} later invocation(s) found every run finished and only "
                     f"redrew the report, in {dur(sum(i['wall_time_s'] for i in rest))} "
                     "in all")
    return f" ({'; '.join(parts)})" if parts else ""


def publish_study(out: Path, publish: Path, figures: Iterable[str], files: Iterable[Path],
                  sweeps: dict[str, Path]) -> None:
    """Copy a study's ``REPORT.md`` and ``study.json`` from ``out`` into ``publish``, with
    ``files``, the ``figures`` (of ``out/figures``, replacing ``publish/figures``) and each
    sweep folder's ``sweep_table.csv`` and ``sweep.nc`` as ``<key>_sweep_table.csv`` and
    ``<key>_sweep.nc``."""
    publish.mkdir(parents=True, exist_ok=True)
    for name in ("REPORT.md", "study.json"):
        shutil.copy2(out / name, publish / name)
    for src in files:
        shutil.copy2(src, publish / src.name)
    pf = publish / "figures"
    if pf.exists():
        shutil.rmtree(pf)
    pf.mkdir()
    for name in figures:
        shutil.copy2(out / "figures" / name, pf / name)
    for key, folder in sweeps.items():
        for t in ("sweep_table.csv", "sweep.nc"):
            src = folder / t
            if src.is_file():
                shutil.copy2(src, publish / f"{key}_{t}")
    print(f"[paper] published to {publish}", flush=True)

