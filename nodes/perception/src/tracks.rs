//! Object tracks for the scene-graph builder: a pose network misses an object for a few
//! frames (the hand in front of it, a weak belief map) or fires once on clutter, and every
//! such flicker adds or drops a node and so makes a keyframe. A track keeps a confirmed
//! object at its last pose while it is missed for up to `max_missed_frames` frames, and a new
//! object enters the graph only once it was detected in `min_consecutive_frames` frames in a
//! row (a tracker's max age and min hits). Objects are matched by instance id.
//!
//! An object nothing moves cannot leave by itself: with `still_objects`, an object that
//! nothing the hand moves touched in its last graph (see [`ObjectTracks::mark_moved`]) is
//! held much longer, so a bystander the network loses for seconds stays in the graph.

use indexmap::IndexMap;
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
    /// The longer hold of still objects; unset: `max_missed_frames` for every object.
    pub still_objects: Option<StillHold>,
}

/// How long a still object is held (YAML `object_tracks: still_objects:`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StillHold {
    /// Frames an object stays after its last detection when it was not moved in its last
    /// graph.
    pub max_missed_frames: usize,
    /// Detections (in all) before an object can be held that long: a false detection of a
    /// frame or two is not.
    pub min_detections: usize,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self {
            max_missed_frames: 0,
            min_consecutive_frames: 1,
            still_objects: None,
        }
    }
}

impl TrackConfig {
    /// False when the tracks would pass every detection through unchanged.
    pub fn is_active(&self) -> bool {
        self.max_missed_frames > 0
            || self.min_consecutive_frames > 1
            || self.still_objects.is_some_and(|s| s.max_missed_frames > 0)
    }
}

#[derive(Debug, Clone)]
struct Track<T> {
    last: T,
    consecutive: usize,
    missed: usize,
    confirmed: bool,
    /// Frames it was detected in, in all.
    detections: usize,
    /// Whether something the hand moves touched it in its last graph.
    moved: bool,
}

/// Tracks of any object type `T` (the builder tracks its validated nodes), keyed by id.
#[derive(Debug, Clone)]
pub struct ObjectTracks<T> {
    config: TrackConfig,
    tracks: IndexMap<String, Track<T>>,
}

impl<T: Clone> ObjectTracks<T> {
    pub fn new(config: TrackConfig) -> Self {
        Self {
            config,
            tracks: IndexMap::new(),
        }
    }

    /// One frame's detections (each with its id, `None`: not trackable) in, the objects of
    /// its graph out: the confirmed detections in their order, then the confirmed objects
    /// missed in this frame at their last pose. Detections without an id, or with an id
    /// seen before in the same frame, pass through untracked.
    pub fn update(&mut self, detections: Vec<(Option<String>, T)>) -> Vec<T> {
        let mut out = Vec::with_capacity(detections.len() + self.tracks.len());
        let mut seen: Vec<String> = Vec::with_capacity(detections.len());
        for (id, detection) in detections {
            let Some(id) = id.filter(|id| !seen.contains(id)) else {
                out.push(detection);
                continue;
            };
            let track = self.tracks.entry(id.clone()).or_insert_with(|| Track {
                last: detection.clone(),
                consecutive: 0,
                missed: 0,
                confirmed: false,
                detections: 0,
                moved: false,
            });
            track.last = detection.clone();
            track.detections += 1;
            track.consecutive += 1;
            track.missed = 0;
            track.confirmed |= track.consecutive >= self.config.min_consecutive_frames;
            if track.confirmed {
                out.push(detection);
            }
            seen.push(id);
        }
        let (max_missed, still) = (self.config.max_missed_frames, self.config.still_objects);
        self.tracks.retain(|id, track| {
            if seen.contains(id) {
                return true;
            }
            track.consecutive = 0;
            track.missed += 1;
            let limit = match still {
                Some(still) if !track.moved && track.detections >= still.min_detections => {
                    still.max_missed_frames.max(max_missed)
                }
                _ => max_missed,
            };
            // An unconfirmed object is noise until it is detected again in a row.
            track.confirmed && track.missed <= limit
        });
        for (id, track) in &self.tracks {
            if !seen.contains(id) {
                out.push(track.last.clone());
            }
        }
        out
    }

    /// After the frame's relations: which tracked objects something the hand moves touched
    /// (held ones at their last pose included). Decides how long each is held when missed
    /// next.
    pub fn mark_moved(&mut self, moved: impl Fn(&str) -> bool) {
        for (id, track) in &mut self.tracks {
            track.moved = moved(id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A detection: its id and its x position.
    fn cup(id: &str, x: f64) -> (Option<String>, (String, f64)) {
        ((!id.is_empty()).then(|| id.to_owned()), (id.to_owned(), x))
    }

    fn update(
        tracks: &mut ObjectTracks<(String, f64)>,
        frame: &[(Option<String>, (String, f64))],
    ) -> Vec<(String, f64)> {
        tracks.update(frame.to_vec())
    }

    #[test]
    fn the_default_passes_every_detection_through() {
        let mut tracks = ObjectTracks::new(TrackConfig::default());
        assert!(!TrackConfig::default().is_active());
        let frame = vec![cup("a", 0.1), cup("", 0.2), cup("b", 0.3)];
        let objects: Vec<_> = frame.iter().map(|(_, o)| o.clone()).collect();
        assert_eq!(update(&mut tracks, &frame), objects);
        assert!(update(&mut tracks, &[]).is_empty());
    }

    #[test]
    fn a_missed_object_stays_at_its_last_pose_for_max_missed_frames() {
        let mut tracks = ObjectTracks::new(TrackConfig {
            max_missed_frames: 2,
            min_consecutive_frames: 1,
            still_objects: None,
        });
        update(&mut tracks, &[cup("a", 0.1), cup("b", 0.5)]);
        let a_only = [cup("a", 0.2)];
        // b missed twice: held at x = 0.5 after a's detection; the third miss drops it.
        for _ in 0..2 {
            assert_eq!(
                update(&mut tracks, &a_only),
                [("a".to_owned(), 0.2), ("b".to_owned(), 0.5)]
            );
        }
        assert_eq!(update(&mut tracks, &a_only), [("a".to_owned(), 0.2)]);
        // Seen again, it is a new track (confirmed at once here).
        assert_eq!(update(&mut tracks, &[cup("b", 0.6)]).len(), 2);
    }

    #[test]
    fn a_new_object_enters_after_min_consecutive_frames() {
        let mut tracks = ObjectTracks::new(TrackConfig {
            max_missed_frames: 3,
            min_consecutive_frames: 3,
            still_objects: None,
        });
        let frame = [cup("a", 0.1)];
        assert!(update(&mut tracks, &frame).is_empty());
        // A one-frame gap restarts the count and holds nothing: it was never confirmed.
        assert!(update(&mut tracks, &[]).is_empty());
        assert!(update(&mut tracks, &frame).is_empty());
        assert!(update(&mut tracks, &frame).is_empty());
        assert_eq!(update(&mut tracks, &frame).len(), 1);
        // Once confirmed, a gap is held.
        assert_eq!(update(&mut tracks, &[]), [("a".to_owned(), 0.1)]);
    }

    #[test]
    fn anonymous_and_repeated_detections_pass_through_untracked() {
        let mut tracks = ObjectTracks::new(TrackConfig {
            max_missed_frames: 5,
            min_consecutive_frames: 2,
            still_objects: None,
        });
        // The second "a" of the frame is not the track's; the anonymous one has none.
        let frame = [cup("a", 0.1), cup("a", 0.2), cup("", 0.3)];
        assert_eq!(
            update(&mut tracks, &frame),
            [("a".to_owned(), 0.2), (String::new(), 0.3)],
            "the first a waits for confirmation, the others pass"
        );
        // Only the first "a" was tracked, and it was never confirmed: nothing is held.
        assert!(update(&mut tracks, &[]).is_empty());
    }

    #[test]
    fn a_still_object_is_held_longer_than_a_moved_one() {
        let mut tracks = ObjectTracks::new(TrackConfig {
            max_missed_frames: 1,
            min_consecutive_frames: 1,
            still_objects: Some(StillHold {
                max_missed_frames: 4,
                min_detections: 2,
            }),
        });
        let both = [cup("bowl", 0.1), cup("cup", 0.5)];
        for _ in 0..2 {
            update(&mut tracks, &both);
            // The hand moves the cup; nothing touches the bowl.
            tracks.mark_moved(|id| id == "cup");
        }
        // Both missed: the moved cup goes after one frame, the still bowl after four.
        let mut held = Vec::new();
        for _ in 0..6 {
            let out = update(&mut tracks, &[]);
            tracks.mark_moved(|id| id == "cup");
            held.push(out.into_iter().map(|(id, _)| id).collect::<Vec<_>>());
        }
        assert_eq!(
            held,
            [
                vec!["bowl", "cup"],
                vec!["bowl"],
                vec!["bowl"],
                vec!["bowl"],
                vec![],
                vec![],
            ]
        );
        // Seen once only (a false detection, say): the short hold.
        update(&mut tracks, &[cup("apple", 0.3)]);
        tracks.mark_moved(|_| false);
        assert_eq!(update(&mut tracks, &[]).len(), 1);
        assert!(update(&mut tracks, &[]).is_empty());
        // A held still object that the hand then touches at its last pose goes at once.
        let mut tracks = ObjectTracks::new(tracks.config);
        for _ in 0..2 {
            update(&mut tracks, &[cup("bowl", 0.1)]);
            tracks.mark_moved(|_| false);
        }
        assert_eq!(update(&mut tracks, &[]).len(), 1);
        assert_eq!(update(&mut tracks, &[]).len(), 1);
        tracks.mark_moved(|id| id == "bowl");
        assert!(update(&mut tracks, &[]).is_empty());
    }
}
