//! `camera_driver`: a RealSense device or a recorded `.bag` (`--bag FILE`) published as
//! `/camera/color/image_raw` (rgb8), `/camera/aligned_depth_to_color/image_raw` (16UC1, mm)
//! and `/camera/color/camera_info`, stamped with the capture time, sensor-data QoS.
//! `main` only sets up; `run` loops over typed events (frames from the capture thread, the
//! end of the bag, stop signals).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Parser;
use manigraph_camera::{
    Capture, RealSenseSource, SourceSettings, camera_info, color_image, depth_image,
};
use manigraph_msgs::{Header, Time};
use manigraph_runtime::registry::{CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE};
use manigraph_runtime::{Health, RosNode, RosSettings, Shutdown, StopReason, load_config};
use serde::Deserialize;

const NODE_NAME: &str = "camera_driver";

#[derive(Parser)]
#[command(about = "Publish a RealSense device or .bag as ROS images and camera info")]
struct Cli {
    /// YAML config (`ros:`, `camera:`, `frame_id:`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Play this RealSense .bag instead of a live device (overrides `camera.bag`).
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Loop the bag.
    #[arg(long = "loop")]
    loop_playback: bool,
    /// Before the first frame, wait for this many matched subscribers of colour, depth and
    /// camera info: `COLOR,DEPTH,INFO`, e.g. `4,3,4` (overrides `wait_for_subscribers`).
    #[arg(long, value_parser = parse_subscriber_counts)]
    wait_for_subscribers: Option<SubscriberCounts>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    camera: SourceSettings,
    /// Frame id of every message (depth is aligned to colour, so one frame).
    frame_id: String,
    /// After the bag ends, stay this long (seconds) before exiting, so the nodes downstream
    /// finish the last frames before a launcher stops them.
    linger_after_end_s: f64,
    /// Before the first frame, wait until colour, depth and camera info have this many
    /// matched subscribers each (all 0: start at once). A bag played into nodes still
    /// discovering the driver loses its first frames, or worse, one topic of them (images
    /// without their camera info).
    wait_for_subscribers: SubscriberCounts,
    /// Longest wait for them (seconds); then it plays anyway, with a warning.
    wait_timeout_s: f64,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            ros: RosSettings::default(),
            camera: SourceSettings::default(),
            frame_id: "camera_color_optical_frame".into(),
            linger_after_end_s: 1.0,
            wait_for_subscribers: SubscriberCounts::default(),
            wait_timeout_s: 10.0,
        }
    }
}

/// Matched subscribers wanted per published topic.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct SubscriberCounts {
    color: usize,
    depth: usize,
    camera_info: usize,
}

impl SubscriberCounts {
    fn as_array(self) -> [usize; 3] {
        [self.color, self.depth, self.camera_info]
    }
}

/// `COLOR,DEPTH,INFO` counts from the command line.
fn parse_subscriber_counts(text: &str) -> Result<SubscriberCounts, String> {
    let counts: Vec<usize> = text
        .split(',')
        .map(|n| n.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{text:?}: {e} (want COLOR,DEPTH,INFO, e.g. 4,3,4)"))?;
    match counts[..] {
        [color, depth, camera_info] => Ok(SubscriberCounts {
            color,
            depth,
            camera_info,
        }),
        _ => Err(format!(
            "{text:?}: want three counts COLOR,DEPTH,INFO, e.g. 4,3,4"
        )),
    }
}

/// What the capture thread reports.
enum Event {
    Frames(Box<Capture>, Instant),
    Ended,
    Failed(String),
}

enum Step {
    Event(Event),
    Stop(StopReason),
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

/// Reads frames on its own thread (librealsense blocks) and hands them over; a full channel
/// makes it wait, so a slow publisher slows the reading instead of piling frames up.
fn spawn_capture(settings: SourceSettings) -> smol::channel::Receiver<Event> {
    let (sender, receiver) = smol::channel::bounded(2);
    std::thread::spawn(move || {
        let mut source = match RealSenseSource::open(settings) {
            Ok(source) => source,
            Err(e) => {
                let _ = sender.send_blocking(Event::Failed(e.to_string()));
                return;
            }
        };
        loop {
            let event = match source.next_capture() {
                Ok(Some(capture)) => Event::Frames(Box::new(capture), Instant::now()),
                Ok(None) => Event::Ended,
                Err(e) => Event::Failed(e.to_string()),
            };
            let last = !matches!(event, Event::Frames(..));
            if sender.send_blocking(event).is_err() || last {
                return;
            }
        }
    });
    receiver
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let mut config: NodeConfig = load_config(cli.config.as_deref())?;
    if let Some(bag) = cli.bag {
        config.camera.bag = Some(bag);
    }
    config.camera.loop_playback |= cli.loop_playback;
    if let Some(count) = cli.wait_for_subscribers {
        config.wait_for_subscribers = count;
    }
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let color_out = node.publisher(COLOR_IMAGE)?;
    let depth_out = node.publisher(DEPTH_IMAGE)?;
    let info_out = node.publisher(CAMERA_INFO)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    let source = config
        .camera
        .bag
        .as_ref()
        .map_or_else(|| "live device".to_owned(), |b| b.display().to_string());
    let wanted = config.wait_for_subscribers.as_array();
    if wanted.iter().any(|&n| n > 0) {
        let deadline =
            Instant::now() + Duration::from_secs_f64(config.wait_timeout_s.clamp(0.0, 600.0));
        let counts = || {
            [
                node.subscription_count(&color_out),
                node.subscription_count(&depth_out),
                node.subscription_count(&info_out),
            ]
        };
        while counts().iter().zip(&wanted).any(|(have, want)| have < want) {
            if let Some(reason) = shutdown.requested() {
                return Ok(reason);
            }
            if Instant::now() >= deadline {
                tracing::warn!(
                    counts = ?counts(),
                    ?wanted,
                    "subscribers (colour, depth, camera info) did not match in time; starting anyway"
                );
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        tracing::info!(counts = ?counts(), "matched subscribers (colour, depth, camera info)");
    }
    tracing::info!(%source, "starting capture");
    let events = spawn_capture(config.camera.clone());
    let header = |stamp_ns: i64| Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: config.frame_id.clone(),
    };

    let stop = smol::block_on(async {
        loop {
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                match events.recv().await {
                    Ok(event) => Step::Event(event),
                    Err(_) => Step::Event(Event::Failed("capture thread ended".into())),
                }
            });
            let (capture, read_at) = match step.await {
                Step::Stop(reason) => return Ok(reason),
                Step::Event(Event::Ended) => {
                    tracing::info!(%source, "end of the recording");
                    let linger = std::time::Duration::from_secs_f64(
                        config.linger_after_end_s.clamp(0.0, 60.0),
                    );
                    let stopped = smol::future::or(async { Some(shutdown.wait().await) }, async {
                        smol::Timer::after(linger).await;
                        None
                    });
                    return Ok(stopped.await.unwrap_or(StopReason::InputsClosed));
                }
                Step::Event(Event::Failed(message)) => {
                    return Err(anyhow::anyhow!("{message}"));
                }
                Step::Event(Event::Frames(capture, read_at)) => (*capture, read_at),
            };
            health.received += 1;
            if let Some(color) = capture.color {
                let h = header(color.stamp_ns);
                let info = camera_info(h.clone(), &color.model);
                match color_image(h, color.model.width, color.model.height, color.pixels) {
                    Ok(image) => {
                        // Camera info first: consumers of the image may need it.
                        let sent = match info_out.async_publish(info).await {
                            Ok(()) => color_out
                                .async_publish(image)
                                .await
                                .map_err(|e| format!("{e:?}")),
                            Err(e) => Err(format!("{e:?}")),
                        };
                        match sent {
                            Ok(()) => health.published += 1,
                            Err(e) => {
                                health.errors += 1;
                                tracing::warn!("publishing colour failed: {e}");
                            }
                        }
                    }
                    Err(e) => {
                        health.errors += 1;
                        tracing::error!("frame {}: {e}", color.frame_number);
                    }
                }
            }
            if let Some(depth) = capture.depth {
                let h = header(depth.stamp_ns);
                match depth_image(h, depth.model.width, depth.model.height, &depth.pixels) {
                    Ok(image) => match depth_out.async_publish(image).await {
                        Ok(()) => health.published += 1,
                        Err(e) => {
                            health.errors += 1;
                            tracing::warn!("publishing depth failed: {e:?}");
                        }
                    },
                    Err(e) => {
                        health.errors += 1;
                        tracing::error!("frame {}: {e}", depth.frame_number);
                    }
                }
            }
            health.record_latency(read_at.elapsed());
            health.maybe_log();
        }
    });
    health.finish();
    stop
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscriber_counts_parse_as_colour_depth_info() {
        let counts = parse_subscriber_counts("4, 3,4").expect("three counts");
        assert_eq!(counts.as_array(), [4, 3, 4]);
        let error = parse_subscriber_counts("4,3").expect_err("two counts");
        assert!(error.contains("\"4,3\""), "{error}");
        assert!(parse_subscriber_counts("4,x,4").is_err());
    }
}
