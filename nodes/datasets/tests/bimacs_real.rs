//! The Bimacs loader on the real ZED recording in ../shared/datasets/bimacs_zed.

use std::sync::OnceLock;

use manigraph_core::settings::bimacs_zed_dir;
use manigraph_core::window::{WindowMode, plan_windows};
use manigraph_datasets::bimacs::{BimacsDataset, BimacsVariant, Hand};

fn dataset() -> &'static BimacsDataset {
    static DS: OnceLock<BimacsDataset> = OnceLock::new();
    DS.get_or_init(|| {
        BimacsDataset::load(&bimacs_zed_dir()).unwrap_or_else(|e| {
            panic!(
                "Bimacs must load from {} (set MANIGRAPH_SHARED): {e}",
                bimacs_zed_dir().display()
            )
        })
    })
}

#[test]
fn loads_all_takes_and_frames() {
    let ds = dataset();
    assert_eq!(ds.layout.variant, BimacsVariant::Zed);
    assert_eq!(ds.recordings.len(), 20);
    assert_eq!(ds.subjects(), vec![2, 3]);
    let frames: usize = ds.recordings.iter().map(|r| r.frames.len()).sum();
    assert_eq!(frames, 11_821);
    for r in &ds.recordings {
        for (i, g) in r.frames.iter().enumerate() {
            assert_eq!(g.frames, vec![i as i64], "{} has a gap", r.id());
            g.validate(Some(&ds.schema)).expect("valid frame graph");
        }
    }
}

#[test]
fn labels_follow_the_segments_and_skip_the_unlabelled_last_frame() {
    let ds = dataset();
    for r in &ds.recordings {
        for hand in Hand::BOTH {
            let labels = r.labels(hand);
            assert_eq!(labels.len(), r.frames.len());
            // The last boundary equals the last frame number: that frame has no segment.
            assert_eq!(labels.last(), Some(&None), "{} {hand:?}", r.id());
            assert!(labels[..labels.len() - 1].iter().all(Option::is_some));
        }
    }
    // take_0 of subject 2: right hand idle for 0..24, approach from 24 (ground-truth file).
    let r = &ds.recordings[0];
    assert_eq!((r.subject, r.take), (2, 0));
    let approach = ds.schema.actions.resolve("approach").expect("action") as u16;
    assert_eq!(r.right_hand[23], Some(0));
    assert_eq!(r.right_hand[24], Some(approach));
}

#[test]
fn keeps_multi_relations_in_metres_and_maps_the_bottel_alias() {
    let ds = dataset();
    let g = &ds.recordings[0].frames[0];
    assert!(g.relations.iter().any(|r| r.types.len() > 1));
    let bottle = ds.schema.objects.resolve("bottle").expect("class") as u16;
    assert!(g.objects.iter().any(|o| o.class == bottle));
    for o in &g.objects {
        let b = o.bbox.expect("box");
        assert!(
            b.center[2] > 0.3 && b.center[2] < 3.0,
            "depth in metres: {b:?}"
        );
        assert!(o.past_bbox.is_some());
    }
}

#[test]
fn the_left_hand_sees_the_mirrored_scene() {
    let ds = dataset();
    let s = &ds.schema;
    let r = &ds.recordings[0];
    let left = r.sequence(Hand::Left, s);
    let right = r.sequence(Hand::Right, s);
    let (lh, rh) = (
        s.class_id("left hand").expect("class"),
        s.class_id("right hand").expect("class"),
    );
    let (left_of, right_of) = (
        s.relation_id("left of").expect("rel"),
        s.relation_id("right of").expect("rel"),
    );
    for (m, g) in left.graphs.iter().zip(&right.graphs).take(20) {
        for (mo, o) in m.objects.iter().zip(&g.objects) {
            if o.class == rh {
                assert_eq!(mo.class, lh);
            }
        }
        for (mr, r) in m.relations.iter().zip(&g.relations) {
            assert_eq!(mr.types.contains(left_of), r.types.contains(right_of));
        }
    }
    assert_eq!(left.labels, r.left_hand);
}

#[test]
fn leave_one_subject_out_has_one_fold_per_subject() {
    let ds = dataset();
    let folds = ds.leave_one_subject_out(9);
    assert_eq!(folds.len(), 2);
    for f in &folds {
        assert_eq!(f.test.len(), 10);
        assert_eq!(f.validation.len(), 1);
        assert_eq!(f.train.len(), 9);
        assert!(
            f.test
                .iter()
                .all(|&i| ds.recordings[i].subject == f.test_subject)
        );
        assert!(
            f.train
                .iter()
                .chain(&f.validation)
                .all(|&i| ds.recordings[i].subject != f.test_subject)
        );
    }
    let seq = ds.recordings[0].sequence(Hand::Right, &ds.schema);
    let windows = plan_windows(&[seq], 10, WindowMode::DemoBounded);
    assert_eq!(windows.len(), ds.recordings[0].frames.len() - 10);
}
