//! `manigraph_launch FILE.yaml`: starts the nodes of a launch file and supervises them (see
//! the library). Ctrl-C or SIGTERM stops them all; the exit code is 0 when every node ended
//! normally or on request.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context as _;
use clap::Parser;
use manigraph_launcher::{LaunchFile, Supervisor};

#[derive(Parser)]
#[command(about = "Start the nodes of a launch file, stop them all on Ctrl-C")]
struct Cli {
    /// Launch file (launch_scripts/*.yaml).
    launch_file: PathBuf,
    /// Launch arguments, `NAME:=VALUE` (declared under `arguments:` in the file).
    arguments: Vec<String>,
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("[launch] error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<bool> {
    let mut file = LaunchFile::load(&cli.launch_file)?;
    file.apply_arguments(&cli.arguments, &cli.launch_file)?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("installing signal handlers")?;
    }
    let own_dir = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(PathBuf::from));
    if !file.description.is_empty() {
        println!("[launch] {}", file.description);
    }
    let supervisor = Supervisor::new(file, own_dir, Box::new(std::io::stdout()));
    let reports = supervisor.run(&stop)?;
    println!("[launch] summary:");
    let mut all_ok = true;
    for report in &reports {
        all_ok &= report.ending.success();
        let starts = if report.starts > 1 {
            format!(" (started {} times)", report.starts)
        } else {
            String::new()
        };
        println!("[launch]   {}: {}{starts}", report.node, report.ending);
    }
    Ok(all_ok)
}
