//! Launch files and the process supervisor behind `manigraph_launch`.
//!
//! A launch file (YAML, unknown keys rejected) lists the nodes with their arguments and
//! environment. The supervisor starts each as its own process, prefixes every line it
//! prints with `[name]`, and when one ends decides by its `on_exit` whether the rest stop.
//! Stopping sends SIGTERM (what Ctrl-C does to a node: it leaves DDS cleanly) and, after the
//! grace period, SIGKILL. At the end it reports how each process ended.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// What happens to the others when a node ends by itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnExit {
    /// Stop every other node (the default: a pipeline with a dead node is broken).
    #[default]
    Shutdown,
    /// Stop every other node only if this one failed.
    ShutdownOnFailure,
    /// Let the others run.
    Ignore,
    /// Start it again after `respawn_delay_s`.
    Respawn,
}

/// One node of a launch file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeSpec {
    /// Log prefix and report name.
    pub name: String,
    /// A binary next to the launcher (target/release), a path with `/`, or a PATH name.
    pub executable: String,
    #[serde(default)]
    pub args: Vec<String>,
    /// Added to the launch file's environment for this node only.
    #[serde(default)]
    pub environment: IndexMap<String, String>,
    /// Seconds to wait after the previous node started.
    #[serde(default)]
    pub start_delay_s: f64,
    #[serde(default)]
    pub on_exit: OnExit,
    #[serde(default = "default_respawn_delay")]
    pub respawn_delay_s: f64,
}

fn default_respawn_delay() -> f64 {
    1.0
}

fn default_grace() -> f64 {
    5.0
}

/// A launch file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    #[serde(default)]
    pub description: String,
    /// Environment of every node (added to the launcher's own).
    #[serde(default)]
    pub environment: IndexMap<String, String>,
    /// Seconds between SIGTERM and SIGKILL when stopping.
    #[serde(default = "default_grace")]
    pub grace_period_s: f64,
    /// Launch arguments and their defaults, used as `$(var NAME)` in node args and
    /// environments and set on the command line as `NAME:=VALUE` (as `ros2 launch`).
    #[serde(default)]
    pub arguments: IndexMap<String, String>,
    pub nodes: Vec<NodeSpec>,
}

#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("cannot read launch file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("invalid launch file {path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error("cannot start node {node} ({executable}): {source}")]
    Spawn {
        node: String,
        executable: String,
        source: std::io::Error,
    },
}

impl LaunchFile {
    pub fn load(path: &Path) -> Result<Self, LaunchError> {
        let text = std::fs::read_to_string(path).map_err(|source| LaunchError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, LaunchError> {
        let invalid = |message: String| LaunchError::Invalid {
            path: path.to_owned(),
            message,
        };
        let file: LaunchFile = serde_yaml_ng::from_str(text).map_err(|e| invalid(e.to_string()))?;
        if file.nodes.is_empty() {
            return Err(invalid("no nodes".into()));
        }
        for (i, node) in file.nodes.iter().enumerate() {
            if node.name.is_empty() || node.executable.is_empty() {
                return Err(invalid(format!(
                    "nodes[{i}]: name and executable are required"
                )));
            }
            if file.nodes[..i].iter().any(|n| n.name == node.name) {
                return Err(invalid(format!(
                    "nodes[{i}]: name {:?} used twice",
                    node.name
                )));
            }
            for (what, value) in [
                ("start_delay_s", node.start_delay_s),
                ("respawn_delay_s", node.respawn_delay_s),
            ] {
                if !(value >= 0.0 && value.is_finite()) {
                    return Err(invalid(format!("nodes[{i}].{what} must be >= 0")));
                }
            }
        }
        if !(file.grace_period_s >= 0.0 && file.grace_period_s.is_finite()) {
            return Err(invalid("grace_period_s must be >= 0".into()));
        }
        Ok(file)
    }

    /// Sets arguments (`NAME:=VALUE`; only declared names) and substitutes every
    /// `$(var NAME)` in node args and environments.
    pub fn apply_arguments(
        &mut self,
        overrides: &[String],
        path: &Path,
    ) -> Result<(), LaunchError> {
        let invalid = |message: String| LaunchError::Invalid {
            path: path.to_owned(),
            message,
        };
        for item in overrides {
            let Some((name, value)) = item.split_once(":=") else {
                return Err(invalid(format!("argument {item:?} is not NAME:=VALUE")));
            };
            let Some(slot) = self.arguments.get_mut(name) else {
                let known: Vec<&String> = self.arguments.keys().collect();
                return Err(invalid(format!(
                    "unknown argument {name:?} (declared: {known:?})"
                )));
            };
            *slot = value.to_owned();
        }
        let arguments = self.arguments.clone();
        let substitute = |text: &str, place: &str| -> Result<String, LaunchError> {
            let mut out = String::new();
            let mut rest = text;
            while let Some(start) = rest.find("$(var ") {
                out.push_str(&rest[..start]);
                let after = &rest[start + 6..];
                let Some(end) = after.find(')') else {
                    return Err(invalid(format!("{place}: unclosed $(var ...) in {text:?}")));
                };
                let name = after[..end].trim();
                let value = arguments
                    .get(name)
                    .ok_or_else(|| invalid(format!("{place}: undeclared argument {name:?}")))?;
                out.push_str(value);
                rest = &after[end + 1..];
            }
            out.push_str(rest);
            Ok(out)
        };
        for node in &mut self.nodes {
            let place = format!("node {}", node.name);
            for arg in &mut node.args {
                *arg = substitute(arg, &place)?;
            }
            for value in node.environment.values_mut() {
                *value = substitute(value, &place)?;
            }
        }
        for value in self.environment.values_mut() {
            *value = substitute(value, "environment")?;
        }
        Ok(())
    }
}

/// Where an executable name points: a path (contains `/`) as given, else the launcher's own
/// folder if it has it, else the name for a PATH lookup.
pub fn resolve_executable(executable: &str, own_dir: Option<&Path>) -> PathBuf {
    if executable.contains('/') {
        return PathBuf::from(executable);
    }
    if let Some(dir) = own_dir {
        let candidate = dir.join(executable);
        if candidate.is_file() {
            return candidate;
        }
    }
    PathBuf::from(executable)
}

/// How a process ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ending {
    Exited(i32),
    Signalled(i32),
    StoppedByLauncher { forced: bool, status: String },
}

impl Ending {
    fn from_status(status: ExitStatus) -> Self {
        use std::os::unix::process::ExitStatusExt;
        match (status.code(), status.signal()) {
            (Some(code), _) => Ending::Exited(code),
            (None, Some(signal)) => Ending::Signalled(signal),
            _ => Ending::Exited(-1),
        }
    }

    pub fn success(&self) -> bool {
        matches!(
            self,
            Ending::Exited(0) | Ending::StoppedByLauncher { forced: false, .. }
        )
    }
}

impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ending::Exited(0) => write!(f, "exited normally (code 0)"),
            Ending::Exited(code) => write!(f, "failed with exit code {code}"),
            Ending::Signalled(9) => write!(f, "was killed (SIGKILL) from outside"),
            Ending::Signalled(signal) => write!(f, "was ended by signal {signal}"),
            Ending::StoppedByLauncher {
                forced: false,
                status,
            } => {
                write!(f, "stopped on request (SIGTERM), {status}")
            }
            Ending::StoppedByLauncher { forced: true, .. } => {
                write!(f, "did not stop within the grace period: killed (SIGKILL)")
            }
        }
    }
}

/// One line of the final report.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Report {
    pub node: String,
    pub ending: Ending,
    pub starts: u32,
}

struct Running {
    spec: NodeSpec,
    child: Option<Child>,
    starts: u32,
    ending: Option<Ending>,
    respawn_at: Option<Instant>,
    stop_requested: bool,
}

/// Starts and watches the processes of one launch file.
pub struct Supervisor {
    file: LaunchFile,
    own_dir: Option<PathBuf>,
    output: Arc<std::sync::Mutex<Box<dyn Write + Send>>>,
}

impl Supervisor {
    /// `output` receives every prefixed line (stdout of the launcher in the binary).
    pub fn new(file: LaunchFile, own_dir: Option<PathBuf>, output: Box<dyn Write + Send>) -> Self {
        Self {
            file,
            own_dir,
            output: Arc::new(std::sync::Mutex::new(output)),
        }
    }

    fn say(&self, line: &str) {
        write_line(&self.output, "launch", line);
    }

    fn spawn(&self, spec: &NodeSpec) -> Result<Child, LaunchError> {
        let program = resolve_executable(&spec.executable, self.own_dir.as_deref());
        let mut command = Command::new(&program);
        command
            .args(&spec.args)
            .envs(&self.file.environment)
            .envs(&spec.environment)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = command.spawn().map_err(|source| LaunchError::Spawn {
            node: spec.name.clone(),
            executable: program.display().to_string(),
            source,
        })?;
        if let Some(out) = child.stdout.take() {
            forward(out, spec.name.clone(), Arc::clone(&self.output));
        }
        if let Some(err) = child.stderr.take() {
            forward(err, spec.name.clone(), Arc::clone(&self.output));
        }
        self.say(&format!("started {} (pid {})", spec.name, child.id()));
        Ok(child)
    }

    /// Runs until every process ended; `stop` (set by a signal handler) starts an orderly
    /// stop. Returns how each node ended.
    pub fn run(&self, stop: &AtomicBool) -> Result<Vec<Report>, LaunchError> {
        let mut nodes: Vec<Running> = Vec::new();
        let mut stopping_since: Option<Instant> = None;
        for spec in &self.file.nodes {
            if spec.start_delay_s > 0.0 {
                let until = Instant::now() + Duration::from_secs_f64(spec.start_delay_s);
                while Instant::now() < until && !stop.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
            if stop.load(Ordering::SeqCst) {
                break;
            }
            let child = match self.spawn(spec) {
                Ok(child) => child,
                Err(e) => {
                    // The ones already running are stopped before the error is returned.
                    self.say(&e.to_string());
                    self.stop_all(&mut nodes);
                    self.wait_stopped(&mut nodes);
                    return Err(e);
                }
            };
            nodes.push(Running {
                spec: spec.clone(),
                child: Some(child),
                starts: 1,
                ending: None,
                respawn_at: None,
                stop_requested: false,
            });
        }
        loop {
            if stop.load(Ordering::SeqCst) && stopping_since.is_none() {
                self.say("stop requested: stopping every node");
                stopping_since = Some(Instant::now());
                self.stop_all(&mut nodes);
            }
            let mut shutdown = false;
            for node in nodes.iter_mut() {
                if let Some(at) = node.respawn_at
                    && Instant::now() >= at
                    && stopping_since.is_none()
                {
                    node.respawn_at = None;
                    node.child = Some(self.spawn(&node.spec)?);
                    node.starts += 1;
                    node.ending = None;
                    continue;
                }
                let Some(child) = node.child.as_mut() else {
                    continue;
                };
                let Ok(Some(status)) = child.try_wait() else {
                    continue;
                };
                node.child = None;
                let ending = if node.stop_requested {
                    Ending::StoppedByLauncher {
                        forced: false,
                        status: Ending::from_status(status).to_string(),
                    }
                } else {
                    Ending::from_status(status)
                };
                let message = format!("{} {ending}", node.spec.name);
                let failed = !ending.success();
                node.ending = Some(ending);
                self.say(&message);
                if stopping_since.is_some() || node.stop_requested {
                    continue;
                }
                match node.spec.on_exit {
                    OnExit::Shutdown => shutdown = true,
                    OnExit::ShutdownOnFailure => shutdown |= failed,
                    OnExit::Ignore => {}
                    OnExit::Respawn => {
                        node.respawn_at = Some(
                            Instant::now() + Duration::from_secs_f64(node.spec.respawn_delay_s),
                        );
                        self.say(&format!(
                            "respawning {} in {:.1} s",
                            node.spec.name, node.spec.respawn_delay_s
                        ));
                    }
                }
            }
            if shutdown && stopping_since.is_none() {
                self.say("a node ended: stopping the others");
                stopping_since = Some(Instant::now());
                self.stop_all(&mut nodes);
            }
            if let Some(since) = stopping_since
                && since.elapsed() >= Duration::from_secs_f64(self.file.grace_period_s)
            {
                self.kill_all(&mut nodes);
            }
            let all_done = nodes
                .iter()
                .all(|n| n.child.is_none() && (n.respawn_at.is_none() || stopping_since.is_some()));
            if all_done {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(nodes
            .into_iter()
            .map(|n| Report {
                node: n.spec.name,
                ending: n.ending.unwrap_or(Ending::Exited(-1)),
                starts: n.starts,
            })
            .collect())
    }

    fn stop_all(&self, nodes: &mut [Running]) {
        for node in nodes.iter_mut() {
            node.respawn_at = None;
            if let Some(child) = &node.child {
                node.stop_requested = true;
                if let Some(pid) = rustix::process::Pid::from_raw(child.id() as i32) {
                    let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
                }
            }
        }
    }

    fn kill_all(&self, nodes: &mut [Running]) {
        for node in nodes.iter_mut() {
            if let Some(mut child) = node.child.take() {
                let _ = child.kill();
                let _ = child.wait();
                node.ending = Some(Ending::StoppedByLauncher {
                    forced: true,
                    status: "killed".into(),
                });
                self.say(&format!(
                    "{} {}",
                    node.spec.name,
                    node.ending
                        .as_ref()
                        .map(ToString::to_string)
                        .unwrap_or_default()
                ));
            }
        }
    }

    fn wait_stopped(&self, nodes: &mut [Running]) {
        let deadline = Instant::now() + Duration::from_secs_f64(self.file.grace_period_s);
        while Instant::now() < deadline
            && nodes.iter_mut().any(|n| {
                n.child
                    .as_mut()
                    .is_some_and(|c| matches!(c.try_wait(), Ok(None)))
            })
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        self.kill_all(nodes);
    }
}

fn write_line(output: &std::sync::Mutex<Box<dyn Write + Send>>, name: &str, line: &str) {
    if let Ok(mut out) = output.lock() {
        let _ = writeln!(out, "[{name}] {line}");
        let _ = out.flush();
    }
}

/// Copies a child's output line by line, prefixed with its name.
fn forward(
    stream: impl Read + Send + 'static,
    name: String,
    output: Arc<std::sync::Mutex<Box<dyn Write + Send>>>,
) {
    std::thread::spawn(move || {
        let reader = BufReader::new(stream);
        for line in reader.lines() {
            match line {
                Ok(line) => write_line(&output, &name, &line),
                Err(_) => break,
            }
        }
    });
}

#[cfg(test)]
mod argument_tests {
    use super::*;

    const FILE: &str = "arguments:\n  bag: default.bag\n  rate: '1'\nnodes:\n  - name: camera\n    executable: camera_driver\n    args: [--bag, $(var bag), --rate=$(var rate)x]\n";

    #[test]
    fn arguments_have_defaults_and_command_line_values() {
        let path = Path::new("test.yaml");
        let mut file = LaunchFile::parse(FILE, path).expect("valid");
        file.apply_arguments(&["bag:=/tmp/a.bag".into()], path)
            .expect("known");
        assert_eq!(file.nodes[0].args, ["--bag", "/tmp/a.bag", "--rate=1x"]);
        let mut file = LaunchFile::parse(FILE, path).expect("valid");
        let unknown = file
            .apply_arguments(&["bagg:=x".into()], path)
            .expect_err("unknown");
        assert!(unknown.to_string().contains("unknown argument \"bagg\""));
        let bad = file
            .apply_arguments(&["bag=x".into()], path)
            .expect_err("syntax");
        assert!(bad.to_string().contains("not NAME:=VALUE"));
        let undeclared = FILE.replace("$(var rate)", "$(var speed)");
        let mut file = LaunchFile::parse(&undeclared, path).expect("valid");
        let missing = file.apply_arguments(&[], path).expect_err("undeclared");
        assert!(
            missing
                .to_string()
                .contains("undeclared argument \"speed\"")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Default)]
    struct Capture(Arc<std::sync::Mutex<Vec<u8>>>);
    impl Write for Capture {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0
                .lock()
                .map_err(|_| std::io::Error::other("poisoned"))?
                .extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl Capture {
        fn text(&self) -> String {
            String::from_utf8_lossy(&self.0.lock().expect("lock")).into_owned()
        }
    }

    fn launch(yaml: &str) -> (Vec<Report>, String) {
        let file = LaunchFile::parse(yaml, Path::new("test.yaml")).expect("valid launch file");
        let capture = Capture::default();
        let supervisor = Supervisor::new(file, None, Box::new(capture.clone()));
        let reports = supervisor.run(&AtomicBool::new(false)).expect("run");
        // Output threads may still be flushing the last lines.
        std::thread::sleep(Duration::from_millis(100));
        (reports, capture.text())
    }

    #[test]
    fn unknown_keys_and_duplicate_names_are_rejected() {
        let error = LaunchFile::parse(
            "nodes:\n  - name: a\n    executable: true\n    restart: always\n",
            Path::new("x.yaml"),
        )
        .expect_err("unknown key")
        .to_string();
        assert!(
            error.contains("unknown field `restart`") && error.contains("x.yaml"),
            "{error}"
        );
        let error = LaunchFile::parse(
            "nodes:\n  - {name: a, executable: 'true'}\n  - {name: a, executable: 'true'}\n",
            Path::new("x.yaml"),
        )
        .expect_err("duplicate")
        .to_string();
        assert!(error.contains("used twice"), "{error}");
    }

    #[test]
    fn logs_are_prefixed_and_a_finished_node_stops_the_rest() {
        let (reports, text) = launch(
            r#"
environment: {GREETING: hello}
grace_period_s: 2
nodes:
  - name: talker
    executable: /bin/sh
    # Exits only after the sleeper has had time to install its TERM trap.
    args: [-c, 'echo "$GREETING from talker"; echo oops >&2; sleep 0.5; exit 0']
  - name: sleeper
    executable: /bin/sh
    args: [-c, 'trap "echo got TERM; exit 0" TERM; while true; do sleep 0.05; done']
    on_exit: ignore
"#,
        );
        assert!(text.contains("[talker] hello from talker"), "{text}");
        assert!(text.contains("[talker] oops"), "{text}");
        assert!(text.contains("[sleeper] got TERM"), "{text}");
        assert_eq!(reports[0].ending, Ending::Exited(0));
        assert!(
            matches!(
                &reports[1].ending,
                Ending::StoppedByLauncher { forced: false, .. }
            ),
            "{:?}",
            reports[1]
        );
    }

    #[test]
    fn a_node_ignoring_sigterm_is_killed_after_the_grace_period() {
        let (reports, text) = launch(
            r#"
grace_period_s: 0.3
nodes:
  - name: stubborn
    executable: /bin/sh
    args: [-c, 'trap "" TERM; while true; do sleep 0.05; done']
  - name: quitter
    executable: /bin/sh
    args: [-c, 'sleep 0.2; exit 3']
    on_exit: shutdown_on_failure
"#,
        );
        assert_eq!(reports[1].ending, Ending::Exited(3));
        assert!(
            matches!(
                reports[0].ending,
                Ending::StoppedByLauncher { forced: true, .. }
            ),
            "{:?}",
            reports[0]
        );
        assert!(text.contains("quitter failed with exit code 3"), "{text}");
    }

    #[test]
    fn respawned_nodes_start_again() {
        let dir = tempfile::tempdir().expect("temp dir");
        let counter = dir.path().join("count");
        let yaml = format!(
            r#"
nodes:
  - name: flaky
    executable: /bin/sh
    args: [-c, 'echo x >> {0}; [ $(wc -l < {0}) -ge 3 ] && exit 0; exit 1']
    on_exit: respawn
    respawn_delay_s: 0.05
  - name: watcher
    executable: /bin/sh
    args: [-c, 'while [ $(cat {0} 2>/dev/null | wc -l) -lt 3 ]; do sleep 0.02; done; sleep 0.3']
"#,
            counter.display()
        );
        let (reports, _) = launch(&yaml);
        assert!(reports[0].starts >= 3, "{:?}", reports[0]);
        assert_eq!(reports[1].ending, Ending::Exited(0));
    }

    #[test]
    fn a_missing_executable_is_named() {
        let file = LaunchFile::parse(
            "nodes:\n  - {name: ghost, executable: /nonexistent/ghost}\n",
            Path::new("x.yaml"),
        )
        .expect("valid");
        let supervisor = Supervisor::new(file, None, Box::new(std::io::sink()));
        let error = supervisor
            .run(&AtomicBool::new(false))
            .expect_err("spawn fails")
            .to_string();
        assert!(
            error.contains("ghost") && error.contains("/nonexistent/ghost"),
            "{error}"
        );
    }
}
