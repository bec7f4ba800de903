//! What the two camera-network nodes (`dope_pose`, `hand_box`) share: the colour image
//! (+ its aligned depth) paired by capture stamp, the intrinsics from the camera info topic
//! (or fixed by the config), and the newest-frame-only intake. Included by both binaries
//! (`#[path]`): it uses the DDS streams, so it is not part of the library.

use std::pin::Pin;
use std::time::Instant;

use manigraph_msgs::{CameraInfo, Image};
use manigraph_perception::color_depth::ColorDepthPart;
use manigraph_perception::dope_estimator::intrinsics_of;
use manigraph_perception::geometry::Intrinsics;
use manigraph_perception::sync::{ApproximateSync, SyncConfig, keep_newest};
use manigraph_runtime::registry::{CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE};
use manigraph_runtime::{Health, Input, Shutdown, StopReason, next_input};

/// One input of the node: a colour (stream 0) or depth (stream 1) image with its stamp, or
/// camera info.
pub enum Incoming {
    Part(usize, i64, ColorDepthPart),
    Camera(Box<CameraInfo>),
}

/// The parts of one complete colour (+ depth) set, oldest first.
pub type FrameSet = Vec<(i64, ColorDepthPart)>;

/// The node's subscription streams (`async_stream()` of each, pinned).
pub struct CameraStreams<'a, Images: ?Sized, Infos: ?Sized> {
    pub colors: Pin<&'a mut Images>,
    /// Unset when the node runs on colour alone.
    pub depths: Option<Pin<&'a mut Images>>,
    pub cameras: Pin<&'a mut Infos>,
}

impl<Images, Infos, M, E> CameraStreams<'_, Images, Infos>
where
    E: std::fmt::Debug,
    Images: smol::stream::Stream<Item = Result<(Image, M), E>> + ?Sized,
    Infos: smol::stream::Stream<Item = Result<(CameraInfo, M), E>> + ?Sized,
{
    /// The next input of any stream; where both image streams have one ready, depth's
    /// with `depth_first`, else colour's (the camera info's last).
    pub async fn next(&mut self, depth_first: bool) -> Input<Incoming> {
        let depths = &mut self.depths;
        let depth = async move {
            match depths {
                Some(stream) => {
                    next_input(stream, DEPTH_IMAGE.name, |m: Image| {
                        Incoming::Part(1, m.header.stamp.to_nanos(), ColorDepthPart::Depth(m))
                    })
                    .await
                }
                None => std::future::pending().await,
            }
        };
        let color = next_input(&mut self.colors, COLOR_IMAGE.name, |m: Image| {
            Incoming::Part(0, m.header.stamp.to_nanos(), ColorDepthPart::Color(m))
        });
        let images = async {
            if depth_first {
                smol::future::or(depth, color).await
            } else {
                smol::future::or(color, depth).await
            }
        };
        smol::future::or(
            images,
            next_input(&mut self.cameras, CAMERA_INFO.name, |m| {
                Incoming::Camera(Box::new(m))
            }),
        )
        .await
    }
}

/// The sets one awaited input made complete, when that input arrived, and whether the
/// inputs closed.
pub struct Taken {
    pub sets: Vec<FrameSet>,
    pub received: Instant,
    pub closed: bool,
}

/// Pairing, intrinsics and the counts of frames the node could not use.
pub struct CameraIntake {
    sync: ApproximateSync<ColorDepthPart>,
    camera: Option<Intrinsics>,
    camera_from_topic: bool,
    /// Complete sets skipped because a newer one was already queued.
    stale_frames: u64,
    /// Colour images seen before any camera info (no intrinsics: skipped).
    frames_without_camera: u64,
}

impl CameraIntake {
    /// `with_depth`: pair each colour image with its depth; `camera`: fixed intrinsics
    /// (unset: from the camera info topic).
    pub fn new(with_depth: bool, sync: SyncConfig, camera: Option<Intrinsics>) -> Self {
        Self {
            sync: ApproximateSync::new(if with_depth { 2 } else { 1 }, sync),
            camera,
            camera_from_topic: camera.is_none(),
            stale_frames: 0,
            frames_without_camera: 0,
        }
    }

    /// Waits for the next input of any stream (or the stop signal) and files it; with
    /// `latest_only`, once a set is complete, also takes in what is already queued (without
    /// waiting) and keeps only the newest set.
    pub async fn next<Images, Infos, M, E>(
        &mut self,
        streams: &mut CameraStreams<'_, Images, Infos>,
        shutdown: &Shutdown,
        health: &mut Health,
        latest_only: bool,
    ) -> Result<Taken, StopReason>
    where
        E: std::fmt::Debug,
        Images: smol::stream::Stream<Item = Result<(Image, M), E>> + ?Sized,
        Infos: smol::stream::Stream<Item = Result<(CameraInfo, M), E>> + ?Sized,
    {
        let first = smol::future::or(async { Err(shutdown.wait().await) }, async {
            Ok(streams.next(self.depth_lags()).await)
        })
        .await?;
        let received = Instant::now();
        let Some(mut sets) = self.absorb(first, health) else {
            return Ok(Taken {
                sets: Vec::new(),
                received,
                closed: true,
            });
        };
        let mut closed = false;
        if latest_only && !sets.is_empty() {
            while let Some(input) = smol::future::poll_once(streams.next(self.depth_lags())).await {
                match self.absorb(input, health) {
                    Some(more) => sets.extend(more),
                    None => {
                        closed = true;
                        break;
                    }
                }
            }
            self.stale_frames += keep_newest(&mut sets) as u64;
        }
        Ok(Taken {
            sets,
            received,
            closed,
        })
    }

    /// Whether fewer depth than colour images wait in the pairing. The lagging stream is
    /// read first: a node behind the camera, always taking colour first, would fill the
    /// colour queue until the pairing gave up colour images whose depth was still queued.
    fn depth_lags(&self) -> bool {
        self.sync.queued(1) < self.sync.queued(0)
    }

    /// Files one input: camera info updates the intrinsics (unless fixed), image parts go
    /// to the pairing; an undecodable message is counted and logged. `None`: the inputs
    /// closed.
    fn absorb(&mut self, input: Input<Incoming>, health: &mut Health) -> Option<Vec<FrameSet>> {
        match input {
            Input::Closed => None,
            Input::Undecodable { topic, reason } => {
                health.errors += 1;
                tracing::error!("undecodable message on {topic}: {reason}");
                Some(Vec::new())
            }
            Input::Message(Incoming::Camera(info)) => {
                if self.camera_from_topic {
                    self.camera = intrinsics_of(&info).or(self.camera);
                }
                Some(Vec::new())
            }
            Input::Message(Incoming::Part(stream, stamp, part)) => {
                if stream == 0 {
                    health.received += 1;
                }
                Some(self.sync.push(stream, stamp, part))
            }
        }
    }

    /// The intrinsics for the next frame; without them the frame is counted and skipped
    /// (warned about once).
    pub fn intrinsics(&mut self) -> Option<Intrinsics> {
        if self.camera.is_none() {
            if self.frames_without_camera == 0 {
                tracing::warn!("no {} yet: images skipped", CAMERA_INFO.name);
            }
            self.frames_without_camera += 1;
        }
        self.camera
    }

    /// Colour images not processed: given up by the pairing, skipped as stale or for want
    /// of camera info.
    pub fn dropped(&self) -> u64 {
        self.sync.dropped[0] + self.stale_frames + self.frames_without_camera
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_msgs::{Header, Time};
    use smol::stream::StreamExt as _;

    fn image(stamp_ns: i64, encoding: &str) -> Result<(Image, ()), String> {
        Ok((
            Image {
                header: Header {
                    stamp: Time::from_nanos(stamp_ns),
                    frame_id: "camera".into(),
                },
                encoding: encoding.into(),
                ..Image::default()
            },
            (),
        ))
    }

    /// The colour stamps of the sets `take` hands out, three colour + depth frames and then
    /// a camera info already queued (the streams stay open), and the intake's drop count.
    fn taken_stamps(latest_only: bool) -> (Vec<Vec<i64>>, u64, bool) {
        let frames = [0i64, 33_000_000, 66_000_000];
        let colors =
            smol::stream::iter(frames.map(|t| image(t, "rgb8"))).chain(smol::stream::pending());
        let depths =
            smol::stream::iter(frames.map(|t| image(t, "16UC1"))).chain(smol::stream::pending());
        let mut info = CameraInfo::default();
        info.p[0] = 500.0;
        info.p[5] = 500.0;
        let cameras =
            smol::stream::iter([Ok::<_, String>((info, ()))]).chain(smol::stream::pending());
        let mut streams = CameraStreams {
            colors: std::pin::pin!(colors),
            depths: Some(std::pin::pin!(depths)),
            cameras: std::pin::pin!(cameras),
        };
        let mut intake = CameraIntake::new(true, SyncConfig::default(), None);
        let mut health = Health::new("test", None);
        let shutdown = Shutdown::install().expect("signal handlers");
        smol::block_on(async {
            let mut handed_out = Vec::new();
            let mut had_camera = false;
            // Seven inputs: three colour, three depth, one camera info; then nothing is
            // queued, and the next call would wait.
            for _ in 0..7 {
                let next = intake.next(&mut streams, &shutdown, &mut health, latest_only);
                let Some(taken) = smol::future::poll_once(next).await else {
                    break;
                };
                let taken = taken.expect("no stop signal");
                assert!(!taken.closed);
                for set in taken.sets {
                    had_camera |= intake.intrinsics().is_some();
                    handed_out.push(set.iter().map(|(t, _)| *t).collect());
                }
            }
            (handed_out, intake.dropped(), had_camera)
        })
    }

    #[test]
    fn a_backlog_of_both_streams_is_paired_without_losing_frames() {
        // Eight colour and eight depth images already queued and a pairing that keeps two
        // per stream: reading the lagging stream first pairs every frame.
        let frames: Vec<i64> = (0..8).map(|k| k * 33_000_000).collect();
        let queued = |encoding| {
            let images: Vec<_> = frames.iter().map(|&t| image(t, encoding)).collect();
            smol::stream::iter(images).chain(smol::stream::pending())
        };
        let colors = queued("rgb8");
        let depths = queued("16UC1");
        let cameras = smol::stream::pending::<Result<(CameraInfo, ()), String>>();
        let mut streams = CameraStreams {
            colors: std::pin::pin!(colors),
            depths: Some(std::pin::pin!(depths)),
            cameras: std::pin::pin!(cameras),
        };
        let sync = SyncConfig {
            queue_size: 2,
            ..SyncConfig::default()
        };
        let mut intake = CameraIntake::new(true, sync, None);
        let mut health = Health::new("test", None);
        let shutdown = Shutdown::install().expect("signal handlers");
        let paired = smol::block_on(async {
            let mut paired = Vec::new();
            for _ in 0..16 {
                let next = intake.next(&mut streams, &shutdown, &mut health, false);
                let taken = smol::future::poll_once(next)
                    .await
                    .expect("queued input")
                    .expect("no stop signal");
                paired.extend(taken.sets.iter().map(|set| set[0].0));
            }
            paired
        });
        assert_eq!(paired, frames);
        assert_eq!(intake.sync.dropped, vec![0, 0]);
    }

    #[test]
    fn newest_frame_only_skips_the_queued_frames_and_counts_them() {
        // Newest only: the first complete set pulls in everything queued; the newest set is
        // handed out, the two older ones count as dropped, and the camera info queued behind
        // them has arrived by then.
        let (sets, dropped, had_camera) = taken_stamps(true);
        assert_eq!(sets, vec![vec![66_000_000, 66_000_000]]);
        assert_eq!(dropped, 2);
        assert!(had_camera);
        // Every frame in order: each set by itself; the frames before the camera info are
        // skipped for want of intrinsics and count as dropped.
        let (sets, dropped, _) = taken_stamps(false);
        assert_eq!(
            sets,
            vec![
                vec![0, 0],
                vec![33_000_000, 33_000_000],
                vec![66_000_000, 66_000_000]
            ]
        );
        assert_eq!(dropped, 3);
    }
}
