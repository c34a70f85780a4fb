"""The statistics of mesh realisations (``mesh.seed``): element count, smallest angle,
edge lengths and triangle areas (quantiles, in h and h^2) and the joint-compliance factor
c of each seed's mesh, from ``fdem mesh``, and whether seed 0 (the mesh as it always
was) is one of them.

``python -m fdem_analysis mesh-realisations CASE... --seeds 0-4 [--element-size H] -o DIR``
writes ``DIR/mesh_realisations.md`` and ``.json`` (``docs/convergence/``).
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path
from typing import Any, Sequence

#: The numbers compared between seeds: (key, label, format).
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("triangles", "triangles", "{:.0f}"),
    ("min_angle_deg", "min angle [deg]", "{:.2f}"),
    ("mean_edge_h", "mean edge / h", "{:.4f}"),
    ("joint_compliance_c", "c", "{:.4f}"),
    ("edge_q05", "edge 5 % / h", "{:.3f}"),
    ("edge_q50", "edge 50 % / h", "{:.3f}"),
    ("edge_q95", "edge 95 % / h", "{:.3f}"),
    ("area_q05", "area 5 % / h2", "{:.3f}"),
    ("area_q50", "area 50 % / h2", "{:.3f}"),
    ("area_q95", "area 95 % / h2", "{:.3f}"),
)


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,3,7"`` -> [0, 3, 7]."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            lo, hi = int(a), int(b)
            if lo < 0 or hi < lo:
                raise ValueError(f"bad seed range {part!r}")
            out.extend(range(lo, hi + 1))
        elif part:
            k = int(part)
            if k < 0:
                raise ValueError(f"a seed is >= 0, got {k}")
            out.append(k)
    if not out:
        raise ValueError(f"no seeds in {text!r}")
    return out


def mesh_stats(binary: str, case: Path, seed: int, element_size: float | None) -> dict[str, Any]:
    """One seed's mesh statistics (``fdem mesh``), flattened."""
    cmd = [binary, "mesh", str(case), "--mesh-seed", str(seed), "--threads", "1"]
    if element_size is not None:
        cmd += ["--element-size", repr(element_size)]
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {p.stderr.strip()}")
    d = json.loads(p.stdout)
    h = d["element_size_m"]
    q = d["joint_length_quantiles_h"]
    a = d["triangle_area_quantiles_h2"]
    return {"case": case.stem, "seed": seed, "element_size_m": h,
            "triangles": d["triangles"], "min_angle_deg": d["min_angle_deg"],
            "mean_edge_h": d["mean_edge"] / h, "joint_compliance_c": d["joint_compliance_c"],
            "edge_q05": q["5"], "edge_q50": q["50"], "edge_q95": q["95"],
            "area_q05": a["5"], "area_q50": a["50"], "area_q95": a["95"]}


def seed_zero_within(rows: Sequence[dict[str, Any]], key: str) -> tuple[float, float, float]:
    """The mean and standard deviation of ``key`` over the seeds other than 0, and seed
    0's distance from that mean in standard deviations (NaN without two other seeds)."""
    others = [float(r[key]) for r in rows if r["seed"] != 0]
    zero = [float(r[key]) for r in rows if r["seed"] == 0]
    if len(others) < 2 or not zero:
        return math.nan, math.nan, math.nan
    m = sum(others) / len(others)
    sd = math.sqrt(sum((x - m) ** 2 for x in others) / (len(others) - 1))
    return m, sd, (zero[0] - m) / sd if sd > 0 else math.nan


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The tables, one per case, with the other seeds' mean and sd and seed 0's z."""
    out = ["# Mesh realisations: the statistics of each seed's mesh", "",
           "Made by `python -m fdem_analysis mesh-realisations` (`fdem mesh --mesh-seed N`). "
           "Seed 0 is the mesh as it always was; the other seeds add a randomly offset, "
           "jittered lattice of interior points (spacing 6 h) before the same Delaunay "
           "refinement (`src/setup/mesh.rs`, `mesh_realisation`). Edge lengths are the "
           "joints' (interior edges), in element sizes h; areas in h^2; c is the joints' "
           "compliance factor sum l^2 / (2 A). The last two rows: the mean and standard "
           "deviation over the seeds other than 0, and how many of those standard "
           "deviations seed 0 lies from their mean.", ""]
    for case in dict.fromkeys(r["case"] for r in rows):
        rs = [r for r in rows if r["case"] == case]
        out += [f"## {case} (h = {rs[0]['element_size_m'] * 1e3:g} mm)", "",
                "| seed | " + " | ".join(c[1] for c in COLUMNS) + " |",
                "|---|" + "---|" * len(COLUMNS)]
        for r in rs:
            out.append(f"| {r['seed']} | " + " | ".join(f.format(r[k]) for k, _, f in COLUMNS)
                       + " |")
        stats = [seed_zero_within(rs, k) for k, _, _ in COLUMNS]
        out.append("| mean ± sd, seeds > 0 | " + " | ".join(
            f"{f.format(m)} ± {f.format(sd)}" for (m, sd, _), (_, _, f) in zip(stats, COLUMNS))
            + " |")
        out.append("| seed 0 in sd | " + " | ".join(f"{z:+.1f}" for _, _, z in stats) + " |")
        out.append("")
    return "\n".join(out)


def main(binary: str, cases: Sequence[Path], seeds: Sequence[int],
         element_size: float | None, out: Path) -> list[dict[str, Any]]:
    rows = [mesh_stats(binary, c, k, element_size) for c in cases for k in seeds]
    out.mkdir(parents=True, exist_ok=True)
    (out / "mesh_realisations.json").write_text(json.dumps(rows, indent=2) + "\n",
                                                encoding="utf-8")
    (out / "mesh_realisations.md").write_text(markdown(rows), encoding="utf-8")
    return rows
