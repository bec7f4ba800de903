//! Approximate-time synchronisation of several streams by capture stamp, in the manner of
//! ROS `message_filters` ApproximateTime: each stream has a bounded queue; a set (one message
//! per stream) is emitted when its stamps lie within `slop` of each other and no later
//! message could give a closer set; messages that can no longer be part of any set are
//! dropped and counted.

use std::collections::VecDeque;

/// Queue length and slop (YAML `sync:` section).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyncConfig {
    /// Most messages kept per stream while waiting for partners.
    pub queue_size: usize,
    /// Largest spread of stamps within one set (seconds).
    pub slop_s: f64,
}

impl Default for SyncConfig {
    fn default() -> Self {
        Self {
            queue_size: 10,
            slop_s: 0.05,
        }
    }
}

/// Keeps only the newest of the complete sets (they come oldest first) and returns how many
/// older ones it dropped: a node whose work takes longer than a frame interval runs on the
/// latest frame instead of working through a backlog that only adds latency.
pub fn keep_newest<S>(sets: &mut Vec<S>) -> usize {
    let stale = sets.len().saturating_sub(1);
    sets.drain(..stale);
    stale
}

/// Synchronises `N` streams of items of type `T` stamped in nanoseconds.
#[derive(Debug)]
pub struct ApproximateSync<T> {
    queues: Vec<VecDeque<(i64, T)>>,
    queue_size: usize,
    slop_ns: i64,
    /// Dropped messages per stream.
    pub dropped: Vec<u64>,
    /// Highest stamp seen per stream (a message older than it arrived out of order).
    last_stamp: Vec<Option<i64>>,
}

impl<T> ApproximateSync<T> {
    pub fn new(streams: usize, config: SyncConfig) -> Self {
        Self {
            queues: (0..streams).map(|_| VecDeque::new()).collect(),
            queue_size: config.queue_size.max(1),
            slop_ns: (config.slop_s.max(0.0) * 1e9) as i64,
            dropped: vec![0; streams],
            last_stamp: vec![None; streams],
        }
    }

    /// Messages of stream `stream` waiting for partners.
    pub fn queued(&self, stream: usize) -> usize {
        self.queues.get(stream).map_or(0, VecDeque::len)
    }

    /// Adds a message of stream `stream`; returns the sets that became complete, oldest
    /// first (each: one item per stream, in stream order).
    pub fn push(&mut self, stream: usize, stamp_ns: i64, item: T) -> Vec<Vec<(i64, T)>> {
        if stream >= self.queues.len() {
            return Vec::new();
        }
        if self.last_stamp[stream].is_some_and(|last| stamp_ns <= last) {
            // Out of order or repeated: it cannot be matched consistently.
            self.dropped[stream] += 1;
            return Vec::new();
        }
        self.last_stamp[stream] = Some(stamp_ns);
        let queue = &mut self.queues[stream];
        queue.push_back((stamp_ns, item));
        if queue.len() > self.queue_size {
            queue.pop_front();
            self.dropped[stream] += 1;
        }
        let mut out = Vec::new();
        while let Some(set) = self.try_match() {
            out.push(set);
        }
        out
    }

    /// One step: emit the best set if it is decided, else drop what can never match.
    fn try_match(&mut self) -> Option<Vec<(i64, T)>> {
        loop {
            if self.queues.iter().any(VecDeque::is_empty) {
                return None;
            }
            // The pivot: the latest of the streams' oldest messages. Every set must contain
            // a message at or after it in each stream's order.
            let pivot = self
                .queues
                .iter()
                .filter_map(|q| q.front().map(|(s, _)| *s))
                .max()?;
            // Each stream's candidate: its message nearest the pivot. It is decided when the
            // stream already holds a message at or after the pivot (a later arrival can only
            // be farther away).
            let mut chosen = Vec::with_capacity(self.queues.len());
            for q in &self.queues {
                let (index, _) = q
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, (s, _))| (s - pivot).abs())?;
                let decided = q.back().is_some_and(|(s, _)| *s >= pivot);
                if !decided {
                    return None;
                }
                chosen.push(index);
            }
            let stamps: Vec<i64> = chosen
                .iter()
                .zip(&self.queues)
                .map(|(&i, q)| q[i].0)
                .collect();
            let spread = stamps.iter().max()? - stamps.iter().min()?;
            if spread <= self.slop_ns {
                let mut set = Vec::with_capacity(self.queues.len());
                for (s, (&i, q)) in chosen.iter().zip(self.queues.iter_mut()).enumerate() {
                    // Older messages than the chosen one can never be matched now.
                    for _ in 0..i {
                        q.pop_front();
                        self.dropped[s] += 1;
                    }
                    set.push(q.pop_front()?);
                }
                return Some(set);
            }
            // Too far apart: the oldest front message cannot be in any set within slop.
            let (oldest, _) = self
                .queues
                .iter()
                .enumerate()
                .filter_map(|(k, q)| q.front().map(|(s, _)| (k, *s)))
                .min_by_key(|(_, s)| *s)?;
            self.queues[oldest].pop_front();
            self.dropped[oldest] += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    #[test]
    fn matches_streams_with_jitter_and_counts_what_it_drops() {
        let mut sync = ApproximateSync::new(
            2,
            SyncConfig {
                queue_size: 10,
                slop_s: 0.010,
            },
        );
        let mut sets = Vec::new();
        // Stream 0 at 30 Hz, stream 1 the same frames 3 ms later, missing frame 2.
        for k in 0..6i64 {
            sets.extend(sync.push(0, k * 33 * MS, format!("a{k}")));
            if k != 2 {
                sets.extend(sync.push(1, k * 33 * MS + 3 * MS, format!("b{k}")));
            }
        }
        // The last pair waits: a later message of stream 0 might still be closer to b5.
        sets.extend(sync.push(0, 6 * 33 * MS, "a6".to_owned()));
        let pairs: Vec<(String, String)> = sets
            .iter()
            .map(|s| (s[0].1.clone(), s[1].1.clone()))
            .collect();
        assert_eq!(
            pairs,
            [
                ("a0", "b0"),
                ("a1", "b1"),
                ("a3", "b3"),
                ("a4", "b4"),
                ("a5", "b5")
            ]
            .map(|(a, b)| (a.to_owned(), b.to_owned()))
        );
        assert_eq!(sync.dropped, [1, 0], "a2 had no partner within slop");
    }

    #[test]
    fn waits_for_a_possibly_closer_message() {
        let mut sync = ApproximateSync::new(
            2,
            SyncConfig {
                queue_size: 10,
                slop_s: 0.020,
            },
        );
        assert!(sync.push(0, 100 * MS, 'a').is_empty());
        // Within slop of a, but a later b could be closer to a: not decided yet.
        assert!(sync.push(1, 85 * MS, 'x').is_empty());
        let sets = sync.push(1, 101 * MS, 'y');
        assert_eq!(sets.len(), 1);
        assert_eq!((sets[0][0].1, sets[0][1].1), ('a', 'y'));
        assert_eq!(sync.dropped, [0, 1]);
    }

    #[test]
    fn bounded_queues_and_out_of_order_stamps() {
        let mut sync = ApproximateSync::new(
            3,
            SyncConfig {
                queue_size: 3,
                slop_s: 0.005,
            },
        );
        for k in 0..5 {
            assert!(sync.push(0, k * 10 * MS, k).is_empty());
        }
        assert_eq!(sync.dropped[0], 2, "queue of 3 keeps the newest");
        assert!(sync.push(1, 5 * MS, 0).is_empty());
        assert!(
            sync.push(1, 4 * MS, 0).is_empty(),
            "older than the last: dropped"
        );
        assert_eq!(sync.dropped[1], 1);
        assert!(sync.push(5, 0, 0).is_empty(), "unknown stream ignored");
    }

    /// Colour on every frame (33 ms apart); object poses and hand detections from two
    /// network nodes that each skipped other frames. The sets made, as (colour, poses,
    /// hand) stamps in ms, pushed in arrival order.
    fn sets_with_skipping_networks(slop_s: f64) -> Vec<Vec<i64>> {
        let mut sync = ApproximateSync::new(
            3,
            SyncConfig {
                queue_size: 30,
                slop_s,
            },
        );
        let mut sets = Vec::new();
        let arrivals = [
            (0, 0),
            (0, 33),
            (0, 66),
            (0, 99),
            (0, 132),
            (1, 0),
            (1, 66),
            (1, 132),
            (2, 33),
            (2, 66),
            (2, 99),
            (2, 132),
        ];
        for (stream, ms) in arrivals {
            for set in sync.push(stream, ms * MS, ()) {
                sets.push(set.iter().map(|(stamp, _)| stamp / MS).collect());
            }
        }
        sets
    }

    #[test]
    fn a_slop_over_one_frame_pairs_detections_of_neighbouring_frames() {
        // Within 10 ms only the frames both networks answered make a set.
        assert_eq!(
            sets_with_skipping_networks(0.010),
            vec![vec![66, 66, 66], vec![132, 132, 132]]
        );
        // Within 40 ms the frame the pose network skipped takes the neighbouring poses
        // (each message goes into one set only), and frames both answered still pair
        // exactly: the last poses go to frame 132, not to frame 99.
        assert_eq!(
            sets_with_skipping_networks(0.040),
            vec![vec![33, 0, 33], vec![66, 66, 66], vec![132, 132, 132]]
        );
    }

    #[test]
    fn keep_newest_drops_all_but_the_last_set() {
        let mut sets = vec![1, 2, 3];
        assert_eq!(keep_newest(&mut sets), 2);
        assert_eq!(sets, vec![3]);
        let mut none: Vec<i32> = Vec::new();
        assert_eq!(keep_newest(&mut none), 0);
        assert!(none.is_empty());
    }
}
