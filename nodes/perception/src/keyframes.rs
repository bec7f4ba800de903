//! Keyframes as in the thesis: a graph is a keyframe when its relations change, and a change
//! is accepted only once it has held for `hold_frames` consecutive frames (noise suppression).

use std::collections::BTreeSet;

/// A relation between two object instances: (subject, object, relation name).
pub type RelationKey = (String, String, String);

#[derive(Debug, Clone)]
pub struct KeyframeDetector {
    hold_frames: usize,
    accepted: Option<BTreeSet<RelationKey>>,
    candidate: Option<(BTreeSet<RelationKey>, usize)>,
}

impl KeyframeDetector {
    /// `hold_frames` >= 1 (1 accepts every change at once).
    pub fn new(hold_frames: usize) -> Self {
        Self {
            hold_frames: hold_frames.max(1),
            accepted: None,
            candidate: None,
        }
    }

    /// Takes one frame's relations; true when this frame is a keyframe (the first frame,
    /// and the frame at which a change has held for `hold_frames` frames).
    pub fn update(&mut self, relations: BTreeSet<RelationKey>) -> bool {
        let Some(accepted) = &self.accepted else {
            self.accepted = Some(relations);
            return true;
        };
        if *accepted == relations {
            self.candidate = None;
            return false;
        }
        let count = match &self.candidate {
            Some((candidate, n)) if *candidate == relations => n + 1,
            _ => 1,
        };
        if count >= self.hold_frames {
            self.accepted = Some(relations);
            self.candidate = None;
            true
        } else {
            self.candidate = Some((relations, count));
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(touching: bool) -> BTreeSet<RelationKey> {
        let relation = if touching { "touching" } else { "noconnection" };
        [("hand".into(), "cup".into(), relation.into())].into()
    }

    #[test]
    fn a_change_counts_once_it_held_for_five_frames() {
        let mut d = KeyframeDetector::new(5);
        assert!(d.update(set(false)), "the first frame is a keyframe");
        // A 3-frame flicker is noise.
        for _ in 0..3 {
            assert!(!d.update(set(true)));
        }
        assert!(!d.update(set(false)));
        // A lasting change: keyframe at its fifth frame, then quiet.
        let flags: Vec<bool> = (0..8).map(|_| d.update(set(true))).collect();
        assert_eq!(
            flags,
            [false, false, false, false, true, false, false, false]
        );
        let mut immediate = KeyframeDetector::new(1);
        assert!(immediate.update(set(false)));
        assert!(immediate.update(set(true)));
    }
}
