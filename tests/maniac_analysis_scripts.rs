//! The MANIAC analysis scripts that docs/results.md quotes, run on the project's own export of
//! the real dataset: the numbers they print must be the ones written there.

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

use manigraph_core::settings::maniac_dir;
use manigraph_system_tests::{python, workspace_bin, workspace_root};

/// Runs a workspace binary or a Python script and returns its stdout, failing the test
/// with its stderr when it fails.
fn stdout_of(output: Output, what: &str) -> String {
    assert!(
        output.status.success(),
        "{what} failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("utf-8")
}

fn manigraph<I: AsRef<OsStr>>(args: impl IntoIterator<Item = I>) -> String {
    let output = Command::new(workspace_bin("manigraph"))
        .args(args)
        .current_dir(workspace_root())
        .output()
        .expect("run manigraph");
    stdout_of(output, "manigraph")
}

fn run_script<I: AsRef<OsStr>>(script: &str, args: impl IntoIterator<Item = I>) -> Output {
    Command::new(python())
        .arg(workspace_root().join("scripts").join(script))
        .args(args)
        .output()
        .expect("run python")
}

/// `manigraph dataset export` of MANIAC at `window` keyframes into `out`.
fn export(window: usize, out: &Path) {
    let window = window.to_string();
    manigraph([
        OsStr::new("dataset"),
        "export".as_ref(),
        "--dataset".as_ref(),
        "maniac".as_ref(),
        "--root".as_ref(),
        maniac_dir().as_os_str(),
        "--window".as_ref(),
        window.as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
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
    let table = stdout_of(run_script("maniac_held_classes.py", [&dir]), "script");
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
    manigraph([
        OsStr::new("evaluate"),
        "--model".as_ref(),
        "models/maniac-ours-refit-w4".as_ref(),
        "--dataset".as_ref(),
        "maniac".as_ref(),
        "--root".as_ref(),
        maniac_dir().as_os_str(),
        "--split".as_ref(),
        "test".as_ref(),
        "--with-predictions".as_ref(),
        "--json".as_ref(),
        report.as_os_str(),
    ]);
    let grouped = |actions: &str| {
        run_script(
            "maniac_held_classes.py",
            [
                dir.as_os_str(),
                "--actions".as_ref(),
                actions.as_ref(),
                "--predictions".as_ref(),
                report.as_os_str(),
            ],
        )
    };
    let table = stdout_of(
        grouped("hiding,pushing,put on top,take down,uncover"),
        "script",
    );
    // docs/results.md, "What the hand holds in the test demonstrations lost whole".
    assert_eq!(row(&table, "Take_Down_15")[5], "3 of 11");
    assert_eq!(row(&table, "none"), ["none", "1", "11", "0.273"]);
    assert_eq!(row(&table, "1 or 2"), ["1 or 2", "3", "17", "0.235"]);
    assert_eq!(row(&table, "3 or more"), ["3 or more", "6", "70", "0.729"]);

    let bad = grouped("hiding,juggling");
    assert!(!bad.status.success());
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        stderr.contains("--actions: unknown ['juggling']"),
        "{stderr}"
    );
}

#[test]
fn held_classes_reject_an_export_of_another_window_size() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("w4");
    export(4, &dir);
    let out = run_script("maniac_held_classes.py", [&dir]);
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
    let table = stdout_of(run_script("maniac_window_ambiguity.py", [&dir]), "script");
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

#[test]
fn held_motion_of_the_confused_actions_matches_the_results() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("w1");
    export(1, &dir);
    let table = stdout_of(run_script("maniac_held_motion.py", [&dir]), "script");
    // docs/results.md, "Two views of one window": which way the held objects move.
    assert_eq!(
        row(&table, "take down"),
        ["take down", "13", "13", "4", "11", "-0.35", "+0.11"]
    );
    assert_eq!(
        row(&table, "uncover"),
        ["uncover", "13", "12", "8", "9", "-0.28", "-0.16"]
    );
    assert_eq!(
        row(&table, "hiding"),
        ["hiding", "13", "13", "6", "4", "+0.19", "-0.04"]
    );
    assert_eq!(
        row(&table, "put on top"),
        ["put on top", "13", "13", "8", "1", "-0.06", "-0.16"]
    );
    // The same section's window-level check: the direction reads each confused pair's
    // windows no better than naming the larger action.
    for expected in [
        [
            "take down / uncover",
            "305",
            "218",
            "0.426",
            "0.541",
            "0.521",
        ],
        ["pushing / hiding", "205", "125", "0.483", "0.488", "0.629"],
        [
            "put on top / take down",
            "267",
            "202",
            "0.483",
            "0.540",
            "0.547",
        ],
        [
            "put on top / uncover",
            "280",
            "182",
            "0.536",
            "0.495",
            "0.568",
        ],
    ] {
        assert_eq!(row(&table, expected[0]), expected);
    }
}

/// Writes a cross-validation fold as `scripts/cross_validate.sh` leaves it: the training log's
/// held-out accuracy and selection score per epoch, and the held-out report of the best epoch.
fn write_fold(dir: &Path, windows: usize, epochs: &[(f64, f64)]) {
    std::fs::create_dir_all(dir).expect("fold folder");
    let mut log = String::from("epoch,validation_accuracy,selection_score\n");
    for (i, (accuracy, score)) in epochs.iter().enumerate() {
        log.push_str(&format!("{},{accuracy},{score}\n", i + 1));
    }
    std::fs::write(dir.join("training_log.csv"), log).expect("log");
    let best = epochs
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("epochs");
    let report = format!("{{\"n_samples\": {windows}, \"accuracy\": {}}}", best.0);
    std::fs::write(dir.join("held_out.json"), report).expect("report");
}

#[test]
fn selection_bias_reads_each_fold_at_the_epoch_the_other_folds_choose() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let seed = tmp.path().join("net").join("seed0");
    // Best epochs 2, 3 and 3. Over the other two folds' common epochs, fold 0 would be read
    // at 3 (mean scores 0.5, 0.6, 0.85), fold 1 at 3 (0.45, 0.7, 0.75, 0.5) and fold 2 at 2
    // (0.55, 0.8, 0.7); fold 2's epoch 3 scores high and reads 0.5, as its best did.
    write_fold(
        &seed.join("fold0"),
        10,
        &[(0.5, 0.5), (0.9, 0.9), (0.6, 0.6), (0.7, 0.7)],
    );
    write_fold(
        &seed.join("fold1"),
        30,
        &[(0.6, 0.6), (0.7, 0.7), (0.8, 0.8)],
    );
    write_fold(
        &seed.join("fold2"),
        20,
        &[(0.4, 0.4), (0.5, 0.5), (0.5, 0.9), (0.3, 0.3), (0.2, 0.2)],
    );
    let epochs = tmp.path().join("epochs.json");
    let table = stdout_of(
        run_script(
            "cv_selection_bias.py",
            [
                "--epochs-json".as_ref(),
                epochs.as_os_str(),
                tmp.path().join("net").as_os_str(),
            ],
        ),
        "script",
    );
    // Own best epochs: (10 x 0.9 + 30 x 0.8 + 20 x 0.5) / 60; the other folds' epochs:
    // (10 x 0.6 + 30 x 0.8 + 20 x 0.5) / 60.
    let seed_row = row(&table, "net");
    assert_eq!(seed_row[1], "seed0");
    assert_eq!(seed_row[2], "3 (epochs 2->3, 3->3, 3->2)");
    assert_eq!(seed_row[3], "60");
    assert_eq!(seed_row[4], "0.7167 (0.7167)");
    assert_eq!(seed_row[5], "0.6667");
    assert_eq!(seed_row[6], "+0.0500");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&epochs).expect("epochs file"))
            .expect("JSON");
    assert_eq!(
        written["net"]["seed0"],
        serde_json::json!({"fold0": 3, "fold1": 3, "fold2": 2})
    );
}
