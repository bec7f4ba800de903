//! The node binary finds librealsense through `.deps/librealsense` (scripts/setup.sh links
//! the cached copy there) without LD_LIBRARY_PATH.
fn main() {
    println!(
        "cargo:rustc-link-arg-bins=-Wl,-rpath,$ORIGIN/../../.deps/librealsense/lib:$ORIGIN/../../../.deps/librealsense/lib"
    );
}
