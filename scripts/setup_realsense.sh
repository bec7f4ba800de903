#!/usr/bin/env bash
# librealsense for realsense-rust without building it: the PyPI pyrealsense2 wheel links
# librealsense statically into its Python module, which exports the whole rs2_* C API.
# We rename that module into a shared library with a soname, make it load libpython, and
# write a pkg-config file. Cached in $MANIGRAPH_CACHE keyed by version; linked into .deps/.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"

RS_WHEEL_VERSION=2.56.5.9235
RS_LIB_VERSION=2.56.5
rs_dir="$MANIGRAPH_CACHE/librealsense-$RS_WHEEL_VERSION"
lib="$rs_dir/lib/librealsense2.so.$RS_LIB_VERSION"

missing=()
for pkg in libusb-1.0-0 patchelf; do
  dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  log "installing ${missing[*]} (apt)"
  apt-get update -qq && apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if [ ! -f "$rs_dir/lib/pkgconfig/realsense2.pc" ]; then
  log "installing librealsense $RS_LIB_VERSION from the pyrealsense2 $RS_WHEEL_VERSION wheel into $rs_dir"
  work="$(mktemp -d)"
  trap 'rm -rf "$work"' EXIT
  python3 -m pip download --quiet --disable-pip-version-check --no-deps \
    --dest "$work" "pyrealsense2==$RS_WHEEL_VERSION"
  python3 - "$work" <<'PY'
import sys, zipfile, pathlib
work = pathlib.Path(sys.argv[1])
wheel = next(work.glob("pyrealsense2-*.whl"))
with zipfile.ZipFile(wheel) as archive:
    name = next(n for n in archive.namelist()
                if n.startswith("pyrealsense2/pyrealsense2.cpython-311") and n.endswith(".so"))
    (work / "module.so").write_bytes(archive.read(name))
PY
  rm -rf "$rs_dir.partial"
  mkdir -p "$rs_dir.partial/lib/pkgconfig"
  part_lib="$rs_dir.partial/lib/librealsense2.so.$RS_LIB_VERSION"
  cp "$work/module.so" "$part_lib"
  # Two separate patchelf calls: combining them corrupts the file with patchelf 0.14.
  patchelf --set-soname librealsense2.so.2.56 "$part_lib"
  patchelf --add-needed libpython3.11.so.1.0 "$part_lib"
  ln -s "librealsense2.so.$RS_LIB_VERSION" "$rs_dir.partial/lib/librealsense2.so.2.56"
  ln -s "librealsense2.so.2.56" "$rs_dir.partial/lib/librealsense2.so"
  cat > "$rs_dir.partial/lib/pkgconfig/realsense2.pc" <<PC
prefix=$rs_dir
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: realsense2
Description: librealsense $RS_LIB_VERSION (from the pyrealsense2 $RS_WHEEL_VERSION wheel)
Version: $RS_LIB_VERSION
Libs: -L\${libdir} -lrealsense2
Cflags:
PC
  mv "$rs_dir.partial" "$rs_dir"
fi
mkdir -p "$REPO_ROOT/.deps"
ln -sfn "$rs_dir" "$REPO_ROOT/.deps/librealsense"
test -f "$lib"
