//! Helpers for the cross-process system tests in `tests/`.

use std::path::PathBuf;

/// Environment variable naming the Python interpreter of the test virtualenv.
pub const PYTHON_ENV: &str = "MANIGRAPH_PYTHON";

/// The per-user cache that `scripts/setup.sh` fills (`$MANIGRAPH_CACHE` or
/// `~/.cache/manigraph`).
pub fn cache_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("MANIGRAPH_CACHE") {
        return PathBuf::from(dir);
    }
    let home = std::env::var_os("HOME").map_or_else(|| PathBuf::from("/root"), PathBuf::from);
    home.join(".cache/manigraph")
}

/// The test virtualenv's Python (`$MANIGRAPH_PYTHON`, else the one `scripts/setup.sh` made).
/// Panics with the fix if it is missing: these tests must run, not skip.
pub fn python() -> PathBuf {
    let python = std::env::var_os(PYTHON_ENV)
        .map_or_else(|| cache_dir().join("venv/bin/python"), PathBuf::from);
    assert!(
        python.exists(),
        "{} not found: run `bash scripts/setup.sh` (or set {PYTHON_ENV})",
        python.display()
    );
    python
}

/// The workspace root (where `tests/` lives).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Environment variable set inside the private network namespace (see [`in_private_network`]).
pub const NETNS_ENV: &str = "MANIGRAPH_IN_NETNS";

/// DDS tests run inside a private loopback-only network namespace (DEVELOPERS.md). Called
/// first in such a test: outside the namespace it re-runs this one test of the current test
/// binary through `scripts/netns.sh`, asserts it passed and returns `false` (the caller
/// returns); inside it returns `true` and the test body runs.
pub fn in_private_network(test_name: &str) -> bool {
    if std::env::var_os(NETNS_ENV).is_some() {
        return true;
    }
    let exe = std::env::current_exe().expect("test binary path");
    let status = std::process::Command::new("bash")
        .arg(workspace_root().join("scripts/netns.sh"))
        .arg(&exe)
        .args([test_name, "--exact", "--nocapture", "--test-threads=1"])
        .env(NETNS_ENV, "1")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .current_dir(workspace_root())
        .status()
        .expect("run scripts/netns.sh");
    assert!(
        status.success(),
        "{test_name} failed inside the private network namespace"
    );
    false
}

/// A binary of the workspace built in the same profile as this test (`target/release`).
pub fn workspace_bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile>/deps");
    let bin = dir.join(name);
    assert!(
        bin.is_file(),
        "{} not built: run `cargo build --release --workspace` (scripts/setup.sh does)",
        bin.display()
    );
    bin
}

/// A command that runs the ROS 2 Python (rclpy + our built interfaces) on `script` with the
/// environment of `.deps/ros-env.sh` (written by `scripts/setup_ros.sh`).
pub fn ros_python(script: &str) -> std::process::Command {
    let env = workspace_root().join(".deps/ros-env.sh");
    assert!(
        env.is_file(),
        "{} not found: run `bash scripts/setup.sh` (it builds msgs/ with rosidl)",
        env.display()
    );
    let mut command = std::process::Command::new("bash");
    command
        .arg("-c")
        .arg(format!(
            "source {} && exec python -u {script} \"$@\"",
            env.display()
        ))
        .arg("ros_python")
        .current_dir(workspace_root());
    command
}

/// A child process that is killed when the guard drops (a failing test leaves no strays).
pub struct ChildGuard(pub std::process::Child);

impl ChildGuard {
    pub fn spawn(command: &mut std::process::Command) -> Self {
        Self(command.spawn().expect("spawn child process"))
    }

    /// Sends SIGINT (a node's Ctrl-C) and waits for the exit.
    pub fn interrupt(mut self) -> std::process::ExitStatus {
        let _ = std::process::Command::new("kill")
            .args(["-INT", &self.0.id().to_string()])
            .status();
        self.0.wait().expect("wait")
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}
