//! The MANIAC analysis scripts that docs/results.md quotes, run on the project's own export of
//! the real dataset: the numbers they print must be the ones written there.

use std::path::Path;
use std::process::Command;

use manigraph_core::settings::maniac_dir;
use manigraph_system_tests::{python, workspace_bin, workspace_root};

fn export(window: usize, out: &Path) {
    let status = Command::new(workspace_bin("manigraph"))
        .args(["dataset", "export", "--dataset", "maniac", "--root"])
        .arg(maniac_dir())
        .args(["--window", &window.to_string(), "--out"])
        .arg(out)
        .output()
        .expect("run manigraph dataset export");
    assert!(
        status.status.success(),
        "export failed:\n{}",
        String::from_utf8_lossy(&status.stderr)
    );
}

fn run_script(script: &str, args: &[&Path]) -> std::process::Output {
    Command::new(python())
        .arg(workspace_root().join("scripts").join(script))
        .args(args)
        .output()
        .expect("run python")
}

/// The row of a markdown table whose first cell is `first`, as its cells.
fn row<'a>(table: &'a str, first: &str) -> Vec<&'a str> {
    table
        .lines()
        .find(|line| line.starts_with(&format!("| {first} |")))
        .unwrap_or_else(|| panic!("no row {first} in:\n{table}"))
        .trim_matches('|')
        .split(" | ")
        .map(str::trim)
        .collect()
}

#[test]
fn held_classes_of_the_test_demonstrations_match_the_results() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("w1");
    export(1, &dir);
    let out = run_script("maniac_held_classes.py", &[&dir]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout).expect("utf-8");
    // The header and one row per test demonstration, 2 per action.
    assert_eq!(
        table.lines().filter(|l| l.starts_with("| ")).count(),
        1 + 16
    );
    assert_eq!(
        row(&table, "Take_Down_15"),
        [
            "Take_Down_15",
            "take down",
            "Spoon (6)",
            "0 of 13",
            "stirring, 8 of 13"
        ]
    );
    assert_eq!(
        row(&table, "Take_Down_14"),
        ["Take_Down_14", "take down", "Apple (4)", "2 of 13", "none"]
    );
    assert_eq!(
        row(&table, "Pushing_15"),
        [
            "Pushing_15",
            "pushing",
            "Bowl (4)",
            "1 of 13",
            "hiding, 10 of 13"
        ]
    );
}

#[test]
fn held_classes_group_a_committed_models_test_windows() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("w1");
    export(1, &dir);
    let report = tmp.path().join("refit.json");
    let status = Command::new(workspace_bin("manigraph"))
        .args(["evaluate", "--model", "models/maniac-ours-refit-w4"])
        .args([
            "--dataset",
            "maniac",
            "--split",
            "test",
            "--with-predictions",
        ])
        .arg("--root")
        .arg(maniac_dir())
        .arg("--json")
        .arg(&report)
        .current_dir(workspace_root())
        .output()
        .expect("run manigraph evaluate");
    assert!(status.status.success(), "evaluate failed");
    let out = Command::new(python())
        .arg(workspace_root().join("scripts/maniac_held_classes.py"))
        .arg(&dir)
        .args(["--actions", "hiding,pushing,put on top,take down,uncover"])
        .arg("--predictions")
        .arg(&report)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout).expect("utf-8");
    // docs/results.md, "What the hand holds in the test demonstrations lost whole".
    assert_eq!(row(&table, "Take_Down_15")[5], "3 of 11");
    assert_eq!(row(&table, "none"), ["none", "1", "11", "0.273"]);
    assert_eq!(row(&table, "1 or 2"), ["1 or 2", "3", "17", "0.235"]);
    assert_eq!(row(&table, "3 or more"), ["3 or more", "6", "70", "0.729"]);

    let bad = Command::new(python())
        .arg(workspace_root().join("scripts/maniac_held_classes.py"))
        .arg(&dir)
        .args(["--actions", "hiding,juggling", "--predictions"])
        .arg(&report)
        .output()
        .expect("run python");
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("--actions: unknown ['juggling']"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}

#[test]
fn held_classes_reject_an_export_of_another_window_size() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("w4");
    export(4, &dir);
    let out = run_script("maniac_held_classes.py", &[&dir]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("export with --window 1 (got 4)") && stderr.contains("w4"),
        "{stderr}"
    );
}

#[test]
fn window_ambiguity_at_four_keyframes_matches_the_results() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("w4");
    export(4, &dir);
    let out = run_script("maniac_window_ambiguity.py", &[&dir]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout).expect("utf-8");
    let rows: Vec<Vec<&str>> = table
        .lines()
        .filter(|l| l.starts_with("| 4 |"))
        .map(|l| l.trim_matches('|').split(" | ").map(str::trim).collect())
        .collect();
    // docs/results.md, "How much the touching relations alone can tell".
    assert_eq!(
        rows[0],
        ["4", "classes", "1599", "19 (1.2%)", "307", "30", "8"]
    );
    assert_eq!(
        rows[1],
        ["4", "structure", "1599", "329 (20.6%)", "307", "146", "28"]
    );
}
