"""Mesh realisations' statistics from real ``fdem mesh`` runs (coarse), and the seed
list parser."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from fdem_analysis import cli
from fdem_analysis.studies.meshstats import parse_seeds, seed_zero_within

REPO = Path(__file__).resolve().parents[2]


def test_parse_seeds() -> None:
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,3, 7") == [0, 3, 7]
    assert parse_seeds("2-3,9") == [2, 3, 9]
    for bad in ("", "3-1", "-1", "a"):
        with pytest.raises(ValueError):
            parse_seeds(bad)


def test_seed_zero_within_by_hand() -> None:
    rows = [{"seed": 0, "x": 4.0}, {"seed": 1, "x": 1.0}, {"seed": 2, "x": 3.0}]
    m, sd, z = seed_zero_within(rows, "x")
    assert (m, sd) == (2.0, pytest.approx(2 ** 0.5))
    assert z == pytest.approx(2.0 / 2 ** 0.5)


def test_mesh_realisations_command(tmp_path: Path) -> None:
    binary = Path(os.environ.get("FDEM_BIN") or REPO / "target" / "release" / "fdem")
    if not binary.is_file():
        pytest.skip(f"no fdem binary at {binary}")
    code = cli.main(["mesh-realisations", str(REPO / "cases" / "single_flaw.toml"),
                     "--seeds", "0-3", "--element-size", "3e-3", "-o", str(tmp_path),
                     "--fdem", str(binary)])
    assert code == 0
    rows = json.loads((tmp_path / "mesh_realisations.json").read_text())
    assert [r["seed"] for r in rows] == [0, 1, 2, 3]
    # different meshes of the same size and quality
    assert len({r["triangles"] for r in rows}) > 1
    n0 = rows[0]["triangles"]
    assert all(abs(r["triangles"] / n0 - 1) < 0.05 for r in rows)
    assert all(r["min_angle_deg"] >= 20 for r in rows)
    assert all(0.9 < r["mean_edge_h"] < 1.1 for r in rows)
    text = (tmp_path / "mesh_realisations.md").read_text()
    assert "## single_flaw (h = 3 mm)" in text and "seed 0 in sd" in text
    # a bad seed list is a usage error
    with pytest.raises(SystemExit):
        cli.main(["mesh-realisations", "x.toml", "--seeds", "4-1", "-o", str(tmp_path)])
