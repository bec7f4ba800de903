//! Object tracks for the scene-graph builder: a pose network misses an object for a few
//! frames (the hand in front of it, a weak belief map) or fires once on clutter, and every
//! such flicker adds or drops a node and so makes a keyframe. A track keeps a confirmed
//! object at its last pose while it is missed for up to `max_missed_frames` frames, and a new
//! object enters the graph only once it was detected in `min_consecutive_frames` frames in a
//! row (a tracker's max age and min hits). Objects are matched by instance id.

use indexmap::IndexMap;
use manigraph_msgs::ObjectPose;
use serde::{Deserialize, Serialize};

/// Track settings (YAML `builder: object_tracks:`; unknown keys rejected). The default
/// (0 and 1) passes every detection through unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackConfig {
    /// Frames a confirmed object stays at its last pose after its last detection.
    pub max_missed_frames: usize,
    /// Consecutive detections before a new object enters the graph (1: at once).
    pub min_consecutive_frames: usize,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self {
            max_missed_frames: 0,
            min_consecutive_frames: 1,
        }
    }
}

impl TrackConfig {
    /// False when the tracks would pass every detection through unchanged.
    pub fn is_active(&self) -> bool {
        self.max_missed_frames > 0 || self.min_consecutive_frames > 1
    }
}

#[derive(Debug, Clone)]
struct Track {
    last: ObjectPose,
    consecutive: usize,
    missed: usize,
    confirmed: bool,
}

#[derive(Debug, Clone)]
pub struct ObjectTracks {
    config: TrackConfig,
    tracks: IndexMap<String, Track>,
}

impl ObjectTracks {
    pub fn new(config: TrackConfig) -> Self {
        Self {
            config,
            tracks: IndexMap::new(),
        }
    }

    /// One frame's detections in, the objects of its graph out: the confirmed detections
    /// in their order, then the confirmed objects missed in this frame at their last pose.
    /// Detections `trackable` refuses (no instance id, a pose the builder will reject)
    /// pass through untouched, so the builder still reports them.
    pub fn update(
        &mut self,
        detections: &[ObjectPose],
        trackable: impl Fn(&ObjectPose) -> bool,
    ) -> Vec<ObjectPose> {
        let mut out = Vec::with_capacity(detections.len() + self.tracks.len());
        let mut seen = Vec::with_capacity(detections.len());
        for detection in detections {
            if !trackable(detection)
                || detection.instance_id.is_empty()
                || seen.contains(&detection.instance_id)
            {
                out.push(detection.clone());
                continue;
            }
            seen.push(detection.instance_id.clone());
            let track = self
                .tracks
                .entry(detection.instance_id.clone())
                .or_insert_with(|| Track {
                    last: detection.clone(),
                    consecutive: 0,
                    missed: 0,
                    confirmed: false,
                });
            track.last = detection.clone();
            track.consecutive += 1;
            track.missed = 0;
            track.confirmed |= track.consecutive >= self.config.min_consecutive_frames;
            if track.confirmed {
                out.push(detection.clone());
            }
        }
        let max_missed = self.config.max_missed_frames;
        self.tracks.retain(|id, track| {
            if seen.contains(id) {
                return true;
            }
            track.consecutive = 0;
            track.missed += 1;
            // An unconfirmed object is noise until it is detected again in a row.
            track.confirmed && track.missed <= max_missed
        });
        for (id, track) in &self.tracks {
            if !seen.contains(id) {
                out.push(track.last.clone());
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_msgs::{Point, Pose};

    fn cup(id: &str, x: f64) -> ObjectPose {
        ObjectPose {
            class_name: "cup".into(),
            instance_id: id.into(),
            pose: Pose {
                position: Point { x, y: 0.0, z: 1.0 },
                ..Pose::default()
            },
            score: 0.9,
            ..ObjectPose::default()
        }
    }

    fn ids(objects: &[ObjectPose]) -> Vec<(String, f64)> {
        objects
            .iter()
            .map(|o| (o.instance_id.clone(), o.pose.position.x))
            .collect()
    }

    #[test]
    fn the_default_passes_every_detection_through() {
        let mut tracks = ObjectTracks::new(TrackConfig::default());
        assert!(!TrackConfig::default().is_active());
        let frame = vec![cup("a", 0.1), cup("", 0.2), cup("b", 0.3)];
        assert_eq!(ids(&tracks.update(&frame, |_| true)), ids(&frame));
        assert!(tracks.update(&[], |_| true).is_empty());
    }

    #[test]
    fn a_missed_object_stays_at_its_last_pose_for_max_missed_frames() {
        let mut tracks = ObjectTracks::new(TrackConfig {
            max_missed_frames: 2,
            min_consecutive_frames: 1,
        });
        tracks.update(&[cup("a", 0.1), cup("b", 0.5)], |_| true);
        let a_only = [cup("a", 0.2)];
        // b missed twice: held at x = 0.5 after a's detection; the third miss drops it.
        for _ in 0..2 {
            assert_eq!(
                ids(&tracks.update(&a_only, |_| true)),
                [("a".to_owned(), 0.2), ("b".to_owned(), 0.5)]
            );
        }
        assert_eq!(
            ids(&tracks.update(&a_only, |_| true)),
            [("a".to_owned(), 0.2)]
        );
        // Seen again, it is a new track (confirmed at once here).
        assert_eq!(ids(&tracks.update(&[cup("b", 0.6)], |_| true)).len(), 2);
    }

    #[test]
    fn a_new_object_enters_after_min_consecutive_frames() {
        let mut tracks = ObjectTracks::new(TrackConfig {
            max_missed_frames: 3,
            min_consecutive_frames: 3,
        });
        let frame = [cup("a", 0.1)];
        assert!(tracks.update(&frame, |_| true).is_empty());
        // A one-frame gap restarts the count and holds nothing: it was never confirmed.
        assert!(tracks.update(&[], |_| true).is_empty());
        assert!(tracks.update(&frame, |_| true).is_empty());
        assert!(tracks.update(&frame, |_| true).is_empty());
        assert_eq!(tracks.update(&frame, |_| true).len(), 1);
        // Once confirmed, a gap is held.
        assert_eq!(ids(&tracks.update(&[], |_| true)), [("a".to_owned(), 0.1)]);
    }

    #[test]
    fn refused_and_anonymous_detections_pass_through_untracked() {
        let mut tracks = ObjectTracks::new(TrackConfig {
            max_missed_frames: 5,
            min_consecutive_frames: 2,
        });
        let mut broken = cup("a", f64::NAN);
        broken.score = 0.9;
        let frame = [broken, cup("", 0.3)];
        let finite = |o: &ObjectPose| o.pose.position.x.is_finite();
        assert_eq!(
            tracks.update(&frame, finite).len(),
            2,
            "both passed through"
        );
        // Nothing was tracked, so nothing is held.
        assert!(tracks.update(&[], finite).is_empty());
    }
}
