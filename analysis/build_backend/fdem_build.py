"""A minimal in-tree PEP 517 / PEP 660 build backend for ``fdem_analysis``.

It needs nothing but the standard library, so ``pip install -e analysis`` (and
``pip install analysis``) work offline: pip's isolated build environment has nothing to
fetch. It packs the pure-Python package ``fdem_analysis`` with the metadata of
``pyproject.toml``'s ``[project]`` table; an editable install is a ``.pth`` file that puts
this tree on ``sys.path``.
"""

from __future__ import annotations

import base64
import hashlib
import io
import tarfile
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "fdem_analysis"
_TAG = "py3-none-any"


def _project() -> dict:
    with open(ROOT / "pyproject.toml", "rb") as f:
        return tomllib.load(f)["project"]


def _metadata(project: dict) -> str:
    lines = [
        "Metadata-Version: 2.1",
        f"Name: {project['name']}",
        f"Version: {project['version']}",
        f"Summary: {project.get('description', '')}",
        f"Requires-Python: {project.get('requires-python', '')}",
    ]
    lines += [f"Requires-Dist: {d}" for d in project.get("dependencies", [])]
    for extra, deps in project.get("optional-dependencies", {}).items():
        lines.append(f"Provides-Extra: {extra}")
        lines += [f'Requires-Dist: {d}; extra == "{extra}"' for d in deps]
    readme = ROOT / project.get("readme", "README.md")
    body = readme.read_text(encoding="utf-8") if readme.is_file() else ""
    lines.append("Description-Content-Type: text/markdown")
    return "\n".join(lines) + "\n\n" + body


def _entry_points(project: dict) -> str:
    scripts = project.get("scripts", {})
    if not scripts:
        return ""
    return "[console_scripts]\n" + "".join(f"{k} = {v}\n" for k, v in scripts.items())


def _dist_info(project: dict) -> str:
    return f"{project['name']}-{project['version']}.dist-info"


def _wheel_name(project: dict) -> str:
    return f"{project['name']}-{project['version']}-{_TAG}.whl"


def _package_files() -> list[Path]:
    return sorted(
        p
        for p in (ROOT / PACKAGE).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    )


def _write_wheel(directory: str, project: dict, files: dict[str, bytes]) -> str:
    info = _dist_info(project)
    files = dict(files)
    files[f"{info}/METADATA"] = _metadata(project).encode()
    files[f"{info}/WHEEL"] = (
        f"Wheel-Version: 1.0\nGenerator: fdem_build\nRoot-Is-Purelib: true\nTag: {_TAG}\n"
    ).encode()
    entry_points = _entry_points(project)
    if entry_points:
        files[f"{info}/entry_points.txt"] = entry_points.encode()
    record = []
    for name, data in files.items():
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        record.append(f"{name},sha256={digest},{len(data)}")
    record.append(f"{info}/RECORD,,")
    files[f"{info}/RECORD"] = ("\n".join(record) + "\n").encode()
    name = _wheel_name(project)
    with zipfile.ZipFile(Path(directory) / name, "w", zipfile.ZIP_DEFLATED) as z:
        for arcname, data in files.items():
            z.writestr(arcname, data)
    return name


def get_requires_for_build_wheel(config_settings: dict | None = None) -> list[str]:
    """No build requirements."""
    return []


def get_requires_for_build_editable(config_settings: dict | None = None) -> list[str]:
    """No build requirements."""
    return []


def get_requires_for_build_sdist(config_settings: dict | None = None) -> list[str]:
    """No build requirements."""
    return []


def build_wheel(
    wheel_directory: str,
    config_settings: dict | None = None,
    metadata_directory: str | None = None,
) -> str:
    """Build a wheel of the package into ``wheel_directory``; returns its file name."""
    files = {p.relative_to(ROOT).as_posix(): p.read_bytes() for p in _package_files()}
    return _write_wheel(wheel_directory, _project(), files)


def build_editable(
    wheel_directory: str,
    config_settings: dict | None = None,
    metadata_directory: str | None = None,
) -> str:
    """Build an editable wheel: a ``.pth`` file pointing at this source tree."""
    files = {f"_{PACKAGE}_editable.pth": (str(ROOT) + "\n").encode()}
    return _write_wheel(wheel_directory, _project(), files)


def build_sdist(sdist_directory: str, config_settings: dict | None = None) -> str:
    """Build a source archive of the tree (package, backend, tests, metadata)."""
    project = _project()
    base = f"{project['name']}-{project['version']}"
    members = [ROOT / "pyproject.toml", ROOT / "README.md"]
    for sub in (PACKAGE, "build_backend", "tests"):
        members += [
            p
            for p in (ROOT / sub).rglob("*")
            if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
        ]
    name = f"{base}.tar.gz"
    with tarfile.open(Path(sdist_directory) / name, "w:gz") as tar:
        for p in members:
            if p.is_file():
                tar.add(p, arcname=f"{base}/{p.relative_to(ROOT).as_posix()}")
        pkg_info = _metadata(project).encode()
        ti = tarfile.TarInfo(f"{base}/PKG-INFO")
        ti.size = len(pkg_info)
        tar.addfile(ti, io.BytesIO(pkg_info))
    return name
