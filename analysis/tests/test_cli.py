"""``python -m fdem_analysis report|compare`` on real result files."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

from fdem_analysis import open_result, summary
from fdem_analysis.cli import REPORT_FIGURES

ANALYSIS = Path(__file__).resolve().parents[1]


def cli(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """Run ``python -m fdem_analysis ARGS`` (the package from this tree)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ANALYSIS), *filter(None, [os.environ.get("PYTHONPATH")])]), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "fdem_analysis", *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=300)


def test_report(run_dirs: dict[str, Path], tmp_path: Path) -> None:
    result = run_dirs["flaw45"] / "result.nc"
    p = cli("report", result, "-o", tmp_path / "rep")
    assert p.returncode == 0, p.stderr
    names = [n for n, _ in REPORT_FIGURES] + ["summary.json"]
    lines = p.stdout.splitlines()
    assert len(lines) == len(names)
    for k, (line, name) in enumerate(zip(lines, names), start=1):
        assert line.startswith(f"[{k}/{len(names)}] {name}"), line
        assert "skipped" not in line
        assert (tmp_path / "rep" / name).stat().st_size > 0
    written = json.loads((tmp_path / "rep" / "summary.json").read_text())
    with open_result(result) as ds:
        assert written == json.loads(json.dumps(summary(ds)))


def test_compare(run_dirs: dict[str, Path], tmp_path: Path) -> None:
    results = [d / "result.nc" for d in run_dirs.values()]
    p = cli("compare", *results, "-o", tmp_path / "cmp")
    assert p.returncode == 0, p.stderr
    out = tmp_path / "cmp"
    for name in ("peak_vs_flaw_angle.png", "stress_strain_overlay.png"):
        assert (out / name).stat().st_size > 10_000
    with open(out / "compare_summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["label"] for r in rows] == list(run_dirs)
    table = json.loads((out / "compare_summary.json").read_text())
    assert len(table) == len(results)
    for row, d in zip(rows, run_dirs.values()):
        rust = json.loads((d / "summary.json").read_text())
        assert float(row["peak_axial_stress_pa"]) == rust["peak_axial_stress_pa"]
        assert int(row["broken_shear"]) == rust["broken_joints"]["shear"]


def test_compare_label_count_mismatch(run_dirs: dict[str, Path], tmp_path: Path) -> None:
    p = cli("compare", run_dirs["flaw45"] / "result.nc", "-o", tmp_path, "--labels", "a", "b")
    assert p.returncode == 2
    assert "labels" in p.stderr


def test_missing_file_exit_code(tmp_path: Path) -> None:
    p = cli("report", tmp_path / "missing.nc", "-o", tmp_path / "out")
    assert p.returncode == 2
    assert "missing.nc: no such file" in p.stderr
    assert not (tmp_path / "out").exists()


def test_non_fdem_file_exit_code(tmp_path: Path) -> None:
    bogus = tmp_path / "bogus.nc"
    bogus.write_text("hello\n")
    for args in (("report", bogus, "-o", tmp_path / "o1"),
                 ("compare", bogus, bogus, "-o", tmp_path / "o2")):
        p = cli(*args)
        assert p.returncode == 2
        assert "not a readable NetCDF file" in p.stderr


def test_report_skips_figures_without_their_fields(few_fields_result: Path, tmp_path: Path) -> None:
    p = cli("report", few_fields_result, "-o", tmp_path)
    assert p.returncode == 0, p.stderr
    skipped = {line.split()[1] for line in p.stdout.splitlines() if "skipped" in line}
    assert skipped == {"fracture_pattern_broken.png", "fracture_pattern_damaged.png",
                       "damage_progression.png"}
    assert "joint_damage_type" in p.stdout and "output.fields" in p.stdout
    for name in ("stress_strain.png", "crack_counts.png", "energies.png", "events.png",
                 "summary.json"):
        assert (tmp_path / name).is_file(), name
    for name in skipped:
        assert not (tmp_path / name).exists()


def test_report_of_killed_run(killed_result: Path, tmp_path: Path) -> None:
    p = cli("report", killed_result, "-o", tmp_path)
    assert p.returncode == 0, p.stderr
    assert "skipped" not in p.stdout
    assert json.loads((tmp_path / "summary.json").read_text())["stop_reason"] is None


def test_paper_realisations_refused_by_name(tmp_path: Path) -> None:
    """--realisations takes an ensemble (N >= 2) and not --coalescence-only; a sweep that
    already varies mesh.seed is refused by name. Nothing is run or written."""
    p = cli("paper", "-o", tmp_path / "p", "--realisations", "1")
    assert p.returncode == 2 and "--realisations must be >= 2" in p.stderr
    p = cli("paper", "-o", tmp_path / "p", "--realisations", "3", "--coalescence-only")
    assert p.returncode == 2 and "do not go together" in p.stderr
    p = cli("paper", "-o", tmp_path / "p", "--realisations", "3", "--groups", "ucs,brazillian")
    assert p.returncode == 2 and "'brazillian' is not a group of the study" in p.stderr
    assert "ucs, single_flaw, double_flaw, brazilian" in p.stderr
    p = cli("paper", "-o", tmp_path / "p", "--groups", "ucs")
    assert p.returncode == 2 and "--groups needs --realisations" in p.stderr
    assert not (tmp_path / "p").exists()
    from fdem_analysis.studies.paper import ensemble
    from fdem_analysis.sweeps.sweepfile import SweepError, load_sweep

    import pytest

    twice = ensemble(load_sweep(ANALYSIS / "tests" / "cases" / "sweep_two_angles.toml"), 2)
    assert [a.name for a in twice.axes][-1] == "realisation"
    assert '"mesh.seed"' in twice.file_text() and "values = [1, 2]" in twice.file_text()
    with pytest.raises(SweepError, match="axis over mesh.seed already"):
        ensemble(twice, 2)


def test_every_command_is_bound_to_its_function_and_documented() -> None:
    """Each sub-command is bound to its own function (``set_defaults(func=...)``, no chain
    of command names), and named in ``--help`` and in the module's docstring."""
    import argparse

    from fdem_analysis import cli as cli_module

    parser = cli_module.make_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    names = list(sub.choices)
    assert names == ["report", "compare", "sweep", "report-sweep", "paper", "convergence",
                     "coalescence", "mesh-realisations", "paraview", "calibrate", "digest",
                     "envelope", "confined-flaw"]
    funcs = [p.get_default("func") for p in sub.choices.values()]
    assert all(callable(f) for f in funcs) and len(set(funcs)) == len(names)
    help_text = parser.format_help()
    for name, help_line in zip(names, sub._choices_actions):
        assert help_line.dest == name and help_line.help
        assert f"    {name} " in help_text, name
        assert f"* ``{name} " in cli_module.__doc__, name
    source = Path(cli_module.__file__).read_text()
    assert "args.command ==" not in source and "args.command in" not in source
