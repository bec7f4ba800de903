//! Corrupted copies of real files: every error names the file (and where in it), no panic.

use std::fs;
use std::path::{Path, PathBuf};

use manigraph_core::settings::{bimacs_zed_dir, maniac_dir};
use manigraph_datasets::bimacs::BimacsDataset;
use manigraph_datasets::maniac::ManiacDataset;

fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).expect("mkdir");
    for entry in fs::read_dir(from).unwrap_or_else(|e| panic!("{}: {e}", from.display())) {
        let entry = entry.expect("entry");
        let target = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            fs::copy(entry.path(), &target).expect("copy");
            let mut perms = fs::metadata(&target).expect("meta").permissions();
            #[allow(clippy::permissions_set_readonly_false)]
            perms.set_readonly(false);
            fs::set_permissions(&target, perms).expect("chmod");
        }
    }
}

/// A writable copy of MANIAC with one demonstration per split (keeps the test fast).
fn small_maniac() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let root = tmp.path().join("maniac");
    for (split, demo) in [
        ("training", "CHOPPING_SECs/Chopping_01"),
        ("validation", "CUTTING_SECs/Cutting_11"),
        ("test", "HIDING_SECs/Hiding_14"),
    ] {
        copy_tree(
            &maniac_dir().join(split).join(demo),
            &root.join(split).join(demo),
        );
    }
    (tmp, root)
}

fn edit(path: &Path, f: impl FnOnce(String) -> String) {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    fs::write(path, f(text)).expect("write");
}

fn maniac_error(root: &Path) -> String {
    match ManiacDataset::load(root) {
        Ok(_) => panic!(
            "corrupt input under {} loaded without an error",
            root.display()
        ),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_small_copy_loads() {
    let (_tmp, root) = small_maniac();
    let ds = ManiacDataset::load(&root).expect("load");
    assert_eq!(ds.demonstrations.len(), 3);
}

#[test]
fn truncated_graphml_names_the_file() {
    let (_tmp, root) = small_maniac();
    let file = root.join("validation/CUTTING_SECs/Cutting_11/GraphML.xml");
    edit(&file, |t| t[..t.len() / 2].to_owned());
    let e = maniac_error(&root);
    assert!(
        e.starts_with(&format!("{}: malformed XML", file.display())),
        "{e}"
    );
}

#[test]
fn unknown_object_class_names_file_line_and_element() {
    let (_tmp, root) = small_maniac();
    let file = root.join("test/HIDING_SECs/Hiding_14/GraphML.xml");
    edit(&file, |t| {
        t.replacen("obj=\"Hand\"", "obj=\"Spaceship\"", 1)
    });
    let e = maniac_error(&root);
    assert!(e.starts_with(&file.display().to_string()), "{e}");
    assert!(
        e.contains("<Object>") && e.contains("unknown MANIAC object class \"Spaceship\""),
        "{e}"
    );
}

#[test]
fn bad_numbers_and_dangling_edges_name_the_element() {
    let (_tmp, root) = small_maniac();
    let file = root.join("training/CHOPPING_SECs/Chopping_01/GraphML.xml");
    // Segment 4 is a Cucumber (segment 3 is `null`, whose position is never read).
    edit(&file, |t| {
        t.replacen("pos_Y=\"-0.272956\"", "pos_Y=\"NaN\"", 1)
    });
    let e = maniac_error(&root);
    assert!(e.contains("<Node>") && e.contains("pos_Y"), "{e}");

    let (_tmp, root) = small_maniac();
    let file = root.join("training/CHOPPING_SECs/Chopping_01/GraphML.xml");
    edit(&file, |t| {
        t.replacen("<Edge target=\"4\"", "<Edge target=\"777\"", 1)
    });
    let e = maniac_error(&root);
    assert!(e.contains("<Edge>") && e.contains("\"777\""), "{e}");

    let (_tmp, root) = small_maniac();
    let file = root.join("training/CHOPPING_SECs/Chopping_01/GraphML.xml");
    edit(&file, |t| {
        t.replacen("relation=\"Touching\"", "relation=\"Hugging\"", 1)
    });
    let e = maniac_error(&root);
    assert!(e.contains("unknown MANIAC relation \"Hugging\""), "{e}");
}

#[test]
fn corrupt_sec_names_file_and_line() {
    let (_tmp, root) = small_maniac();
    let file = root.join("training/CHOPPING_SECs/Chopping_01/SEC.dat");
    edit(&file, |t| t.replacen("\t1\t", "\t5\t", 1));
    let e = maniac_error(&root);
    assert!(e.starts_with(&format!("{}:", file.display())), "{e}");
    assert!(e.contains("relation code \"5\""), "{e}");
}

#[test]
fn missing_files_and_folders_are_named() {
    let (_tmp, root) = small_maniac();
    fs::remove_dir_all(root.join("test")).expect("rm");
    let e = maniac_error(&root);
    assert!(
        e.contains(&root.join("test").display().to_string()) && e.contains("missing test folder"),
        "{e}"
    );

    let (_tmp, root) = small_maniac();
    let file = root.join("validation/CUTTING_SECs/Cutting_11/GraphML.xml");
    fs::remove_file(&file).expect("rm");
    let e = maniac_error(&root);
    assert!(
        e.starts_with(&format!("{}: cannot read", file.display())),
        "{e}"
    );

    let e = maniac_error(Path::new("/nonexistent/maniac"));
    assert!(e.contains("/nonexistent/maniac"), "{e}");

    let (_tmp, root) = small_maniac();
    fs::rename(root.join("test/HIDING_SECs"), root.join("test/FLYING_SECs")).expect("mv");
    let e = maniac_error(&root);
    assert!(
        e.contains("FLYING_SECs") && e.contains("unknown MANIAC action"),
        "{e}"
    );
}

/// A writable copy of one ZED take with its ground truth.
fn small_bimacs() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let root = tmp.path().join("bimacs");
    let take = "subject_2/task_1_k_cooking/take_3";
    copy_tree(
        &bimacs_zed_dir().join("zed_derived_data").join(take),
        &root.join("zed_derived_data").join(take),
    );
    let gt = format!("{take}.json");
    let gt_target = root.join("zed_data_ground_truth").join(&gt);
    fs::create_dir_all(gt_target.parent().expect("parent")).expect("mkdir");
    fs::copy(
        bimacs_zed_dir().join("zed_data_ground_truth").join(&gt),
        &gt_target,
    )
    .expect("copy");
    (tmp, root)
}

fn bimacs_error(root: &Path) -> String {
    match BimacsDataset::load(root) {
        Ok(_) => panic!(
            "corrupt input under {} loaded without an error",
            root.display()
        ),
        Err(e) => e.to_string(),
    }
}

fn take_dir(root: &Path) -> PathBuf {
    root.join("zed_derived_data/subject_2/task_1_k_cooking/take_3")
}

#[test]
fn the_small_bimacs_copy_loads() {
    let (_tmp, root) = small_bimacs();
    let ds = BimacsDataset::load(&root).expect("load");
    assert_eq!(ds.recordings.len(), 1);
    assert_eq!(ds.recordings[0].frames.len(), 511);
}

#[test]
fn corrupt_bimacs_json_names_file_and_json_path() {
    let (_tmp, root) = small_bimacs();
    let file = take_dir(&root).join("3d_objects/frame_17.json");
    edit(&file, |t| t[..t.len() - 20].to_owned());
    let e = bimacs_error(&root);
    assert!(
        e.starts_with(&format!("{}: at JSON path", file.display())),
        "{e}"
    );

    let (_tmp, root) = small_bimacs();
    let file = take_dir(&root).join("3d_objects/frame_5.json");
    edit(&file, |t| t.replacen("\"whisk\"", "\"wisk\"", 1));
    let e = bimacs_error(&root);
    assert!(
        e.contains("frame_5.json") && e.contains(".class_name") && e.contains("\"wisk\""),
        "{e}"
    );

    let (_tmp, root) = small_bimacs();
    let file = take_dir(&root).join("spatial_relations/frame_9.json");
    edit(&file, |t| {
        t.replacen("\"object_index\": 1", "\"object_index\": 42", 1)
    });
    let e = bimacs_error(&root);
    assert!(
        e.contains("frame_9.json") && e.contains("object_index") && e.contains("42"),
        "{e}"
    );

    let (_tmp, root) = small_bimacs();
    let file = take_dir(&root).join("spatial_relations/frame_9.json");
    edit(&file, |t| t.replacen("\"left of\"", "\"sideways\"", 1));
    let e = bimacs_error(&root);
    assert!(e.contains("relation_name") && e.contains("sideways"), "{e}");
}

#[test]
fn corrupt_ground_truth_and_missing_parts_are_named() {
    let (_tmp, root) = small_bimacs();
    let gt = root.join("zed_data_ground_truth/subject_2/task_1_k_cooking/take_3.json");
    edit(&gt, |t| t.replacen("[1,", "[\"one\",", 1));
    let e = bimacs_error(&root);
    assert!(
        e.starts_with(&format!("{}: at JSON path", gt.display())) && e.contains("_hand["),
        "{e}"
    );

    let (_tmp, root) = small_bimacs();
    let gt = root.join("zed_data_ground_truth/subject_2/task_1_k_cooking/take_3.json");
    fs::remove_file(&gt).expect("rm");
    let e = bimacs_error(&root);
    assert!(
        e.starts_with(&format!("{}: cannot read", gt.display())),
        "{e}"
    );

    let (_tmp, root) = small_bimacs();
    fs::remove_dir_all(take_dir(&root).join("spatial_relations")).expect("rm");
    let e = bimacs_error(&root);
    assert!(
        e.contains("spatial_relations") && e.contains("missing"),
        "{e}"
    );

    let (_tmp, root) = small_bimacs();
    fs::remove_file(take_dir(&root).join("spatial_relations/frame_100.json")).expect("rm");
    let e = bimacs_error(&root);
    assert!(
        e.contains("spatial_relations/frame_100.json: cannot read"),
        "{e}"
    );

    let e = bimacs_error(Path::new("/nonexistent/bimacs"));
    assert!(e.contains("/nonexistent/bimacs"), "{e}");
}
