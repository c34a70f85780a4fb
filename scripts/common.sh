# Shared set-up for scripts/main.sh and scripts/test.sh (source it; do not run it).
#
# Everything here is idempotent: a second call on a set-up machine only checks.

# Go to the repository root.
cd "$(dirname "${BASH_SOURCE[0]}")/.."

_FDEM_APT_UPDATED=${_FDEM_APT_UPDATED:-}

# ensure_packages PKG...: apt-get install the Debian packages that `dpkg -s` reports
# missing (with sudo when not root), running `apt-get update` once first.
ensure_packages() {
    local missing=() p
    if ! command -v dpkg >/dev/null 2>&1; then
        echo "ensure_packages: no dpkg here; assuming $* are installed" >&2
        return 0
    fi
    for p in "$@"; do
        dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
    done
    if [ "${#missing[@]}" -eq 0 ]; then
        return 0
    fi
    local sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        sudo=(sudo)
    fi
    echo "ensure_packages: installing ${missing[*]}" >&2
    if [ -z "$_FDEM_APT_UPDATED" ]; then
        "${sudo[@]}" apt-get update
        _FDEM_APT_UPDATED=1
    fi
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y --no-install-recommends "${missing[@]}"
}

# ensure_rust: the machine's Rust toolchain (cargo with rustfmt and clippy) on PATH.
# Nothing is downloaded here: a machine without cargo gets a clear error.
ensure_rust() {
    if ! command -v cargo >/dev/null 2>&1 && [ -f "$HOME/.cargo/env" ]; then
        # shellcheck disable=SC1091
        . "$HOME/.cargo/env"
    fi
    if ! command -v cargo >/dev/null 2>&1; then
        echo "error: cargo not found: install the Rust toolchain (1.85 or newer) first" >&2
        exit 1
    fi
    if command -v rustup >/dev/null 2>&1; then
        if ! cargo fmt --version >/dev/null 2>&1; then rustup component add rustfmt; fi
        if ! cargo clippy --version >/dev/null 2>&1; then rustup component add clippy; fi
    fi
}

# has_nextest: true when `cargo nextest` is available.
has_nextest() {
    cargo nextest --version >/dev/null 2>&1
}

# VENV: the Python virtual environment of the analysis package (xarray, netCDF4, ...).
VENV=${FDEM_VENV:-.venv}

# The extras of the analysis package (analysis/pyproject.toml) that each command installs:
# the test command everything the tests use (test pulls every extra; ugrid, vtk, cosim and
# network are named too), the main job only fmpy (extra fmu: the FMU driven by fmpy, then
# `python -m fdem_analysis report`).
TEST_EXTRAS=test,ugrid,vtk,cosim,network
MAIN_EXTRAS=fmu

# _extras_closure EXTRAS: the comma-separated EXTRAS with what each pulls in (test: every
# extra), sorted and without repeats, one a line.
_extras_closure() {
    local e
    for e in ${1//,/ }; do
        echo "$e"
        if [ "$e" = test ]; then printf '%s\n' fmu sweep ugrid vtk cosim network fractopo gmsh; fi
    done | sort -u
}

# _venv_has EXTRAS: the package imports, and the modules of each of EXTRAS are installed
# (found, not imported: a second call stays fast).
_venv_has() {
    "$VENV/bin/python" - "$@" >/dev/null 2>&1 <<'PY'
import importlib.util, sys
import fdem_analysis, xarray, netCDF4, h5netcdf, scipy, matplotlib, tomlkit  # noqa: F401
MODULES = {"fmu": ["fmpy"], "sweep": ["distributed", "dask_jobqueue"], "ugrid": ["xugrid"],
           "vtk": ["vtkmodules"], "cosim": ["pythonfmu", "libcosimpy"],
           "network": ["geopandas", "shapely", "pyogrio"], "fractopo": ["fractopo"],
           "gmsh": ["gmsh"],
           "test": ["pytest", "xdist", "hypothesis", "ugrid_checks"]}
missing = [m for e in sys.argv[1:] for m in MODULES.get(e, [])
           if importlib.util.find_spec(m) is None]
sys.exit(1 if missing else 0)
PY
}

# ensure_venv [EXTRAS]: $VENV with the analysis package (analysis/, editable) and the
# comma-separated EXTRAS (default $TEST_EXTRAS, everything; "" for the package alone).
# Skipped when the stamp holds this analysis/pyproject.toml and every extra asked for (a
# venv set up for the tests has the main job's fmu) and they are installed; otherwise
# installs the extras asked for with those the stamp lists (they stay), and stamps them.
ensure_venv() {
    local extras=${1-$TEST_EXTRAS}
    local py=${PYTHON:-python3}
    if ! "$VENV/bin/python" -c "import sys" >/dev/null 2>&1; then
        if ! "$py" -m venv "$VENV" >/dev/null 2>&1; then
            ensure_packages python3-venv
            rm -rf "$VENV"
            "$py" -m venv "$VENV"
        fi
    fi
    local stamp="$VENV/.fdem-analysis-stamp" want hash="" have="" need
    want=$(sha256sum analysis/pyproject.toml | cut -d' ' -f1)
    if [ -f "$stamp" ]; then
        read -r hash have <"$stamp" || true
    fi
    # the extras asked for that the stamp lacks
    need=$(comm -23 <(_extras_closure "$extras") <(_extras_closure "$have"))
    if [ "$hash" = "$want" ] && [ -z "$need" ] &&
        _venv_has $(_extras_closure "$extras"); then
        return 0
    fi
    local all
    all=$( (_extras_closure "$extras"; _extras_closure "$have") | sort -u | paste -sd, -)
    echo "ensure_venv: installing the analysis package${all:+ with [$all]} into $VENV" >&2
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet -e "analysis${all:+[$all]}"
    echo "$want $all" >"$stamp"
}

# The cargo build of the scripts: the whole workspace with its tests (not the criterion
# bench: `cargo bench` builds it, and clippy checks it). The dev-dependencies (the `fmi`
# importer of the FMU's tests) change the features of shared crates (libc, serde, cc,
# ...), and every feature change rebuilds the static netCDF/HDF5 (minutes), so the build,
# clippy, the tests and the FMU share one graph.
CARGO_BUILD=(cargo build --release --workspace --lib --bins --tests)

# ensure_cmake: CMake >= 3.26 in $VENV/bin, a tool of the Rust build only (the static
# netCDF/HDF5 of netcdf-src; .cargo/config.toml points at it), not a dependency of the
# analysis package. Debian 12 has 3.25, so it comes from the Python registry.
ensure_cmake() {
    if "$VENV/bin/python" - >/dev/null 2>&1 <<'PY'
import re, subprocess, sys
out = subprocess.run([sys.prefix + "/bin/cmake", "--version"], capture_output=True, text=True).stdout
m = re.search(r"(\d+)\.(\d+)", out)
sys.exit(0 if m and (int(m[1]), int(m[2])) >= (3, 26) else 1)
PY
    then
        return 0
    fi
    echo "ensure_cmake: installing CMake >= 3.26 into $VENV (the netCDF/HDF5 build)" >&2
    "$VENV/bin/python" -m pip install --quiet "cmake>=3.26"
}

# ensure_offscreen_gl: the Mesa EGL and software OpenGL drivers that the vtk wheel loads at
# run time to render without a display (fdem_analysis.plot.paraview's pictures and its test).
ensure_offscreen_gl() {
    ensure_packages libegl1 libegl-mesa0 libgl1-mesa-dri
}

# ensure_gmsh_libs: the X and GLU libraries the gmsh wheel's libgmsh links against (it
# runs headless, but loads them): the test that meshes the gallery's .geo with it.
ensure_gmsh_libs() {
    ensure_packages libglu1-mesa libxcursor1 libxft2 libxinerama1
}

# ensure_all [EXTRAS]: everything the build and a command need: a C toolchain and
# libclang (the static netCDF/HDF5 build and fmi-sys's bindgen), Rust, the virtual
# environment with the analysis package and EXTRAS (ensure_venv: default the tests'),
# CMake >= 3.26 for the netCDF build (ensure_cmake), and CMAKE pointing at that CMake.
ensure_all() {
    ensure_packages build-essential libclang-14-dev
    ensure_rust
    ensure_venv "$@"
    ensure_cmake
    if [ -z "${CMAKE:-}" ]; then
        case $VENV in
        /*) CMAKE=$VENV/bin/cmake ;;
        *) CMAKE=$PWD/$VENV/bin/cmake ;;
        esac
    fi
    export CMAKE
}

# pack_servo_frame OUTDIR: build the servo frame FMU (fmu/servo_frame/servo_frame.py,
# pythonfmu) into OUTDIR/ServoFrame.fmu.
pack_servo_frame() {
    mkdir -p "$1"
    "$VENV/bin/pythonfmu" build -f fmu/servo_frame/servo_frame.py -d "$1" >/dev/null
    echo "packed $1/ServoFrame.fmu"
}
