"""Run digests (``fdem_analysis.core.digest``): a finished run kept as a few small files.

* the round trip: every number the reports read is the same from a run's digest as from
  its run folder (the sweep's metrics, the summary, the coalescence tables, the frames
  the figures pick), and the figures draw the same data (positions within the stored
  step of 1 um, stresses within 10 kPa, everything else exactly);
* a digest whose case or mesh fingerprint does not match, or that is damaged, is refused
  by name;
* ``paper --rebuild`` on the small committed study (``data/digest_study``, made by
  ``digest_study.py``) writes the report the full run folders gave, and one with only
  part of the digests names the runs that are missing.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomlkit
import xarray as xr

from digest_study import BUILT, DATA, SWEEPS, paper_command
from fdem_analysis.core import digest as dg
from fdem_analysis.core.digest import DigestError, open_digest, open_run, write_digest
from fdem_analysis.core.io import open_result
from fdem_analysis.core.summary import after_peak_frame, summary
from fdem_analysis.fracture.coalescence import analyse, text_report
from fdem_analysis.fracture.coalescence_plots import coalescence_grid
from fdem_analysis.plot import plots
from fdem_analysis.studies.skeleton import calibration_run
from fdem_analysis.sweeps.sweepdata import run_metrics, stage_counts
from fdem_analysis.sweeps.sweepfile import set_key
from test_paper import REPO, fdem_binary, small_cases

pytestmark = pytest.mark.skipif(not fdem_binary().is_file(),
                                reason=f"no fdem binary at {fdem_binary()}")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small finished single-flaw run (30 x 60 mm, h = 5 mm, the flaw at 45 degrees)
    with its ``case.toml``, as a sweep leaves it."""
    root = tmp_path_factory.mktemp("digest")
    cases = small_cases(root / "cases", single=[45], double=[90])
    doc = tomlkit.parse((cases / "single_flaw.toml").read_text())
    set_key(doc, "geometry.flaws[0].angle_deg", 45.0)
    out = root / "run"
    out.mkdir()
    (out / "case.toml").write_text(tomlkit.dumps(doc))
    subprocess.run([str(fdem_binary()), "run", str(out / "case.toml"), "--out", str(out),
                    "--threads", "1", "--quiet"], check=True, capture_output=True)
    return out


def _same(a: object, b: object) -> bool:
    """Equal, NaN equal to NaN, through dicts, lists and arrays."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_fdem_mesh_writes_the_runs_mesh(run: Path, tmp_path: Path) -> None:
    """``fdem mesh --netcdf``: the run's mesh and joints, with no record."""
    path = tmp_path / "mesh.nc"
    subprocess.run([str(fdem_binary()), "mesh", str(run / "case.toml"), "--netcdf", str(path)],
                   check=True, capture_output=True)
    with open_result(path) as m, open_result(run / "result.nc") as ds:
        assert m.sizes["series_time"] == 0 and m.sizes["time"] == 0 and m.sizes["event"] == 0
        for name in dg.MESH_VARS:
            assert np.array_equal(m[name].values, ds[name].values), name
        assert dg.mesh_fingerprint(m) == dg.mesh_fingerprint(ds)


def test_round_trip_every_number_the_reports_read(run: Path, tmp_path: Path) -> None:
    path = write_digest(run, tmp_path / "d")
    assert path.name == "digest.npz"
    assert {p.name for p in path.parent.iterdir()} == {"case.toml", "summary.json",
                                                      "digest.npz"}
    size = path.stat().st_size
    assert size < 100_000, size
    full, dig = run_metrics(run / "result.nc"), run_metrics(path)
    assert _same(full, dig)
    with open_result(run / "result.nc") as a, open_digest(path) as b:
        assert _same(summary(a), summary(b))
        assert _same(stage_counts(a), stage_counts(b))
        assert after_peak_frame(a) == after_peak_frame(b)
        assert plots.progression_frames(a) == plots.progression_frames(b)
        assert text_report(analyse(a)) == text_report(analyse(b))
        assert b.attrs["digest_solver_commit"] == "unknown"
        for name in ("series_time", "axial_stress", "axial_strain", "event_time", "event_x",
                     "joint_length", "face_area"):
            assert np.array_equal(a[name].values, b[name].values), name
        # the joint fields at every kept frame, without loss; NaN at the others
        kept = b.attrs["digest_kept_frames"]
        assert len(kept) >= 3 and kept[-1] == a.sizes["time"] - 1
        for name in dg.JOINT_FIELDS:
            x = np.asarray(a[name].isel(time=kept).values, dtype=float)
            y = np.asarray(b[name].isel(time=kept).values, dtype=float)
            assert np.array_equal(x, y, equal_nan=True), name
        others = [k for k in range(a.sizes["time"]) if k not in kept]
        if others:
            assert np.all(np.isnan(b["joint_damage"].isel(time=others).values))
    d2 = tmp_path / "d2"
    shutil.copytree(path.parent, d2)
    assert _same(calibration_run(run) | {"path": None}, calibration_run(d2) | {"path": None})


def _figure_data(fig: object) -> list[tuple[str, np.ndarray]]:
    """What a figure draws: each collection's vertices and colour values, each line's
    points, each text and title, in drawing order (a colour bar's vertices count as
    values)."""
    out: list[tuple[str, np.ndarray]] = []
    for ax in fig.axes:  # type: ignore[attr-defined]
        # a colour bar's paths are in the units of its values, not in mm
        where = "value" if hasattr(ax, "_colorbar") else "paths"
        for c in ax.collections:
            paths = [p.vertices for p in c.get_paths()]
            out.append((where, np.concatenate(paths) if paths else np.zeros((0, 2))))
            arr = c.get_array()
            out.append(("array", np.zeros(0) if arr is None else np.asarray(arr, float)))
        for ln in ax.lines:
            out.append(("line", np.asarray(ln.get_xydata(), float)))
        for t in ax.texts:
            out.append(("text:" + t.get_text(), np.zeros(0)))
        out.append(("title:" + ax.get_title(), np.zeros(0)))
    return out


def _same_figure(a: object, b: object, atol_mm: float, atol_value: float) -> None:
    da, db = _figure_data(a), _figure_data(b)
    assert [k for k, _ in da] == [k for k, _ in db]
    for (k, x), (_, y) in zip(da, db):
        assert x.shape == y.shape, k
        tol = atol_mm if k in ("paths", "line") else atol_value
        assert np.allclose(x, y, rtol=0, atol=tol, equal_nan=True), k


def test_figures_draw_the_same_data(run: Path, tmp_path: Path) -> None:
    path = write_digest(run, tmp_path / "d", fields="frames")
    with open_result(run / "result.nc") as a, open_digest(path) as b:
        i = after_peak_frame(a)
        # positions in mm: within the 1 um step (and the f32 of the run's file)
        _same_figure(plots.fracture_pattern(a, i), plots.fracture_pattern(b, i), 1.1e-3, 0)
        # values: damage and type exactly, stresses in MPa within 10 kPa
        _same_figure(plots.damage_progression(a), plots.damage_progression(b), 1.1e-3, 6e-3)
    fa, _ = coalescence_grid([("a", run / "result.nc")])
    fb, _ = coalescence_grid([("a", path)])
    _same_figure(fa, fb, 1.1e-3, 0)


def test_no_figure_fields_keeps_the_numbers_and_the_first_frame(run: Path,
                                                                tmp_path: Path) -> None:
    light = write_digest(run, tmp_path / "n", fields="none")
    full = write_digest(run, tmp_path / "f", fields="frames")
    assert light.stat().st_size < full.stat().st_size
    assert _same(run_metrics(light), run_metrics(full))
    with open_digest(light) as b:
        assert b.attrs["digest_field_frames"] == [0]
        assert np.all(np.isfinite(b["node_ux"].isel(time=0).values))
        assert np.all(np.isnan(b["node_ux"].isel(time=-1).values))


def test_refusals_name_the_problem(run: Path, tmp_path: Path) -> None:
    path = write_digest(run, tmp_path / "d")
    # the case is not the digest's
    case = path.parent / "case.toml"
    text = case.read_text()
    case.write_text(text.replace("seed", "seed", 1) + "\n# edited\n")
    with pytest.raises(DigestError, match="case fingerprint"):
        open_digest(path)
    case.write_text(text)
    # the mesher gives another mesh than the run had: the fingerprint no longer matches
    d = dg._read(path)
    d.attrs["digest_mesh_sha256"] = "0" * 64
    dg.save(path, d)
    with pytest.raises(DigestError, match="mesh fingerprint"):
        open_digest(path)
    # damaged
    path = write_digest(run, tmp_path / "d")
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(DigestError, match=str(path)):
        open_digest(path)
    path.write_bytes(b"not a digest")
    with pytest.raises(DigestError, match="not a readable digest"):
        open_run(path.parent)
    with pytest.raises(DigestError, match="not a finished run"):
        write_digest(tmp_path / "d")


def _rebuild(digests: Path, out: Path) -> subprocess.CompletedProcess:
    cmd = paper_command(out, DATA / "cases", "--rebuild", str(digests), "--fdem",
                        str(fdem_binary()))
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)


def _masked(text: str) -> str:
    """The report without its provenance line (which commit wrote it, when, where)."""
    return "\n".join(ln for ln in text.splitlines() if not ln.startswith("- Commit `"))


def test_rebuild_from_digests_equals_the_report_of_the_run_folders(tmp_path: Path) -> None:
    out = tmp_path / "rebuilt"
    p = _rebuild(DATA / "digests", out)
    assert p.returncode == 0, p.stdout + p.stderr
    built = DATA / "built"
    assert _masked((out / "REPORT.md").read_text()) == _masked(
        (built / "REPORT.md").read_text())
    assert "Runs not in this report" not in (out / "REPORT.md").read_text()
    got = json.loads((out / "study.json").read_text())
    want = json.loads((built / "study.json").read_text())
    assert got["verdicts"] == want["verdicts"] and got["timing"] == want["timing"]
    for s in SWEEPS:  # the data of every figure of the sweeps
        with xr.open_dataset(out / s / "sweep.nc") as a, \
                xr.open_dataset(built / s / "sweep.nc") as b:
            assert set(a.variables) == set(b.variables)
            for v in a.variables:
                x, y = a[v].values, b[v].values
                same = (np.array_equal(x, y, equal_nan=True) if x.dtype.kind in "fiu"
                        else bool(np.all(x == y)))
                assert same, (s, v)
    assert set(BUILT) <= {p.name for p in out.iterdir()}


def test_rebuild_of_part_of_the_study_names_the_missing_runs(tmp_path: Path) -> None:
    part = tmp_path / "part"
    shutil.copytree(DATA / "digests", part)
    shutil.rmtree(part / "double_flaw" / "alpha_deg=90__realisation=2")
    shutil.rmtree(part / "calibration" / "brazilian" / "realisation=1")
    p = _rebuild(part, tmp_path / "out")
    assert p.returncode == 0, p.stdout + p.stderr
    report = (tmp_path / "out" / "REPORT.md").read_text()
    assert "## Runs not in this report" in report
    assert "2 of the study's 10 runs are not in this report" in report
    assert "- double_flaw, alpha_deg = 90: missing, mesh 2" in report
    assert "- brazilian: missing, mesh 1" in report


def test_digest_command_digests_finished_runs_into_a_tree(run: Path, tmp_path: Path) -> None:
    study = tmp_path / "study"
    shutil.copytree(run, study / "sweep" / "a")
    (study / "sweep" / "b").mkdir()
    shutil.copy2(run / "case.toml", study / "sweep" / "b" / "case.toml")  # not finished
    (study / "sweep" / "sweep.toml").write_text("name = 'x'\n")
    p = subprocess.run([sys.executable, "-m", "fdem_analysis", "digest", str(study), "--to",
                        str(tmp_path / "tree"), "--solver-commit", "abc123"],
                       capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr
    assert "1 run(s) digested" in p.stdout and "1 not finished" in p.stdout
    tree = tmp_path / "tree" / "sweep"
    assert (tree / "a" / "digest.npz").is_file() and (tree / "sweep.toml").is_file()
    assert not (tree / "b").exists()
    assert not (tree / "a" / "result.nc").exists()
    with open_digest(tree / "a") as d:
        assert d.attrs["digest_solver_commit"] == "abc123"


def test_a_study_folder_seeded_with_digests_runs_nothing_again(tmp_path: Path) -> None:
    """A study started again on another machine from the committed digests: copied into
    its folder, each digest counts as a finished run (the same case), so ``paper`` runs
    none of them and writes the same report."""
    study = tmp_path / "study"
    shutil.copytree(DATA / "digests", study)
    cmd = paper_command(study, DATA / "cases", "--fdem", str(fdem_binary()), "--workers", "2")
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "10 of 10 runs already finished: not run again" in p.stdout
    assert not list(study.rglob("result.nc"))
    report = (study / "REPORT.md").read_text()
    assert "Runs not in this report" not in report
    want = _masked((DATA / "built" / "REPORT.md").read_text())
    # the same numbers and verdicts; the wall time is this invocation's
    drop = ("- Wall time of the study", "Study: ")
    assert [ln for ln in _masked(report).splitlines() if not ln.startswith(drop)] == [
        ln for ln in want.splitlines() if not ln.startswith(drop)]


def test_the_figure_fields_follow_the_figures_the_reports_draw(tmp_path: Path) -> None:
    """``digest_fields``: the progression run (alpha = 45, else the middle angle, on mesh 1)
    keeps every kept frame, mesh 1's other runs the pattern after the peak, the other
    meshes none; the digest command takes the angles from the whole sweep's file, not
    from the runs finished so far."""
    from fdem_analysis.core.digest import digest_fields
    from fdem_analysis.studies.digests import sweep_alphas

    assert digest_fields({"alpha_deg": 45, "realisation": 1}, [0, 45, 90]) == "frames"
    assert digest_fields({"alpha_deg": 0, "realisation": 1}, [0, 45, 90]) == "after_peak"
    assert digest_fields({"alpha_deg": 60, "realisation": 1}, [0, 60, 90]) == "frames"
    assert digest_fields({"alpha_deg": 45, "realisation": 2}, [0, 45, 90]) == "none"
    assert digest_fields({"realisation": 1}) == "after_peak"
    assert digest_fields({"alpha_deg": 30}) == "frames"
    sweep = tmp_path / "single_flaw"
    (sweep / "alpha_deg=0__realisation=1").mkdir(parents=True)
    (sweep / "sweep.toml").write_text(
        'name = "single_flaw"\nbase = "../x.toml"\n[axes]\n'
        '"geometry.flaws[0].angle_deg" = { name = "alpha_deg", values = [0, 45, 90] }\n'
        '"mesh.seed" = { name = "realisation", values = [1, 2] }\n')
    assert sweep_alphas(sweep / "alpha_deg=0__realisation=1") == [0.0, 45.0, 90.0]
