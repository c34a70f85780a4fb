"""Pack the two FMUs from the built library (standard library only).

    python3 scripts/pack_fmu.py LIBRARY DESCRIBE OUTDIR

LIBRARY: target/release/libfdem_fmu.so; DESCRIBE: target/release/fdem-fmu-describe
(prints the generated model descriptions and documentation); OUTDIR: target/fmu.
The committed modelDescription/*/modelDescription.xml must equal what DESCRIBE prints
(run it and commit the output after changing fmu/src/vars.rs).
"""

import pathlib
import shutil
import subprocess
import sys
import tempfile
import zipfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
ID = "FdemSpecimen"


def describe(tool, what):
    return subprocess.run([tool, what], check=True, capture_output=True, text=True).stdout


def main(argv):
    if len(argv) != 4:
        print(__doc__, file=sys.stderr)
        return 2
    lib, tool, out = pathlib.Path(argv[1]), argv[2], pathlib.Path(argv[3])
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        # the shipped library without debug information (10x smaller)
        so = pathlib.Path(tmp) / f"{ID}.so"
        shutil.copyfile(lib, so)
        if shutil.which("strip"):
            subprocess.run(["strip", "--strip-debug", str(so)], check=True)
        html = describe(tool, "html")
        cases = sorted((ROOT / "cases").glob("*.toml"))
        for version, platform, name in (
            ("fmi2", "linux64", f"{ID}.fmu"),
            ("fmi3", "x86_64-linux", f"{ID}-fmi3.fmu"),
        ):
            xml = describe(tool, version)
            committed = (ROOT / "modelDescription" / version / "modelDescription.xml").read_text()
            if committed != xml:
                print(
                    f"error: modelDescription/{version}/modelDescription.xml differs from what "
                    f"fdem-fmu-describe {version} prints; regenerate and commit it",
                    file=sys.stderr,
                )
                return 1
            target = out / name
            part = target.with_suffix(".fmu.part")
            with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", xml)
                z.write(so, f"binaries/{platform}/{ID}.so")
                for c in cases:
                    z.write(c, f"resources/{c.name}")
                z.write(ROOT / "cases" / "README.md", "resources/README.md")
                z.writestr("documentation/index.html", html)
            part.replace(target)
            print(f"{target} ({target.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
