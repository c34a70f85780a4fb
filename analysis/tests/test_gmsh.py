"""Gmsh: the gallery's Gmsh specimen (cases/gallery/inclusion_gmsh.geo) meshed again by the
gmsh wheel gives the committed mesh (to within Gmsh's versions), fdem reads the new file
with its materials and its flaw, and a sweep of a Gmsh case finds the mesh from its run
folders."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
GALLERY = REPO / "cases" / "gallery"


def fdem_bin() -> Path:
    env = os.environ.get("FDEM_BIN")
    return Path(env) if env else REPO / "target" / "release" / "fdem"


def mesh_geo(geo: Path, out: Path) -> None:
    """``gmsh -2 -format msh41 GEO -o OUT`` through the gmsh wheel's Python API, in a
    process of its own (Gmsh keeps global state)."""
    script = f"""
import gmsh
gmsh.initialize(["gmsh", "-v", "2"], interruptible=False)
gmsh.open({str(geo)!r})
gmsh.model.mesh.generate(2)
gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
gmsh.write({str(out)!r})
gmsh.finalize()
"""
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert out.is_file()


def fdem_mesh(case: Path) -> dict:
    p = subprocess.run([str(fdem_bin()), "mesh", str(case)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_the_gallery_geo_meshes_to_the_committed_mesh(tmp_path):
    msh = tmp_path / "inclusion_gmsh.msh"
    mesh_geo(GALLERY / "inclusion_gmsh.geo", msh)
    text = (GALLERY / "inclusion_gmsh.toml").read_text()
    assert 'file = "inclusion_gmsh.msh"' in text
    case = tmp_path / "inclusion_gmsh.toml"
    case.write_text(text)
    new, committed = fdem_mesh(case), fdem_mesh(GALLERY / "inclusion_gmsh.toml")
    # the same specimen: Gmsh's versions may place a node differently, not more
    for key in ("triangles", "interior_edges", "element_size_m"):
        assert abs(new[key] / committed[key] - 1) < 0.03, (key, new[key], committed[key])
    assert new["flaw_edges"] > 0 and abs(new["flaw_edges"] - committed["flaw_edges"]) <= 4
    assert set(new["materials"]) == {"default", "inclusion"}
    inc = new["materials"]["inclusion"]["area_m2"]
    assert abs(inc / (3.141592653589793 * 0.008**2) - 1) < 0.01, inc  # the 8 mm circle
    assert new["interface_joints"] > 0
    assert new["mesh_file_fnv1a"] != ""


def test_a_sweep_of_a_gmsh_case_finds_its_mesh(tmp_path):
    from fdem_analysis.sweeps.sweepfile import load_sweep

    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(f'base = {json.dumps(str(REPO / "tests/cases/ucs_gmsh.toml"))}\n'
                          '[axes]\n"loading.platen_friction" = [0.0, 0.5]\n')
    sweep = load_sweep(sweep_file)
    runs = sweep.points()
    assert len(runs) == 2
    text = sweep.case_text(runs[0])
    case = tmp_path / "run" / "case.toml"
    case.parent.mkdir()
    case.write_text(text)
    # the run's case, in a folder of its own, names the mesh by its whole path
    assert str((REPO / "tests/meshes/ucs.msh").resolve()) in text
    assert fdem_mesh(case)["triangles"] == fdem_mesh(REPO / "tests/cases/ucs_gmsh.toml")["triangles"]
