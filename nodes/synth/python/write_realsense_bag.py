"""Writes a RealSense .bag with librealsense's own recorder around a software device.

Called by `manigraph synth` (nodes/synth/src/writer.rs): argv[1] is the output path,
argv[2] a JSON header {width, height, fps, fx, fy, cx, cy, frames}. Standard input then
carries, per frame: the capture stamp (int64 little-endian, ns), the colour image (rgb8)
and the depth image (uint16 little-endian, mm), row-major. Depth is already aligned to
colour (same intrinsics, identity extrinsics).

librealsense's recorder stamps bag messages with the wall clock at arrival and playback
replays that timing, so frames are fed at the camera rate (a bag written faster would play
back faster and drop frames).
"""
import gc
import json
import struct
import sys
import time

import numpy as np
import pyrealsense2 as rs


def read_exact(stream, size):
    data = stream.read(size)
    if len(data) != size:
        raise EOFError(f"standard input ended after {len(data)} of {size} bytes")
    return data


def stream_profile(sensor, kind, uid, fmt, bpp, header, intrinsics):
    stream = rs.video_stream()
    stream.type = kind
    stream.index = 0
    stream.uid = uid
    stream.width = header["width"]
    stream.height = header["height"]
    stream.fps = int(round(header["fps"]))
    stream.bpp = bpp
    stream.fmt = fmt
    stream.intrinsics = intrinsics
    return sensor.add_video_stream(stream)


def write(path, header, source):
    width, height = header["width"], header["height"]
    device = rs.software_device()
    depth_sensor = device.add_sensor("Stereo Module")
    color_sensor = device.add_sensor("RGB Camera")
    intrinsics = rs.intrinsics()
    intrinsics.width, intrinsics.height = width, height
    intrinsics.fx, intrinsics.fy = header["fx"], header["fy"]
    intrinsics.ppx, intrinsics.ppy = header["cx"], header["cy"]
    intrinsics.model = rs.distortion.none
    intrinsics.coeffs = [0.0] * 5
    depth_profile = stream_profile(
        depth_sensor, rs.stream.depth, 0, rs.format.z16, 2, header, intrinsics)
    color_profile = stream_profile(
        color_sensor, rs.stream.color, 1, rs.format.rgb8, 3, header, intrinsics)
    depth_sensor.add_read_only_option(rs.option.depth_units, 0.001)
    identity = rs.extrinsics()
    identity.rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    identity.translation = [0.0, 0.0, 0.0]
    depth_profile.register_extrinsics_to(color_profile, identity)
    device.create_matcher(rs.matchers.default)
    recorder = rs.recorder(path, device, True)
    depth_sensor.open(depth_profile)
    color_sensor.open(color_profile)
    queue = rs.frame_queue(64)
    depth_sensor.start(queue)
    color_sensor.start(queue)
    color_size, depth_size = width * height * 3, width * height * 2
    start = time.monotonic()
    for index in range(header["frames"]):
        delay = start + index / header["fps"] - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        (stamp_ns,) = struct.unpack("<q", read_exact(source, 8))
        color = np.frombuffer(read_exact(source, color_size), np.uint8).reshape(height, width, 3)
        depth = np.frombuffer(read_exact(source, depth_size), "<u2").reshape(height, width)
        for sensor, profile, pixels, bpp in (
            (depth_sensor, depth_profile, np.ascontiguousarray(depth), 2),
            (color_sensor, color_profile, np.ascontiguousarray(color), 3),
        ):
            frame = rs.software_video_frame()
            frame.pixels = pixels
            frame.stride = width * bpp
            frame.bpp = bpp
            frame.timestamp = stamp_ns / 1e6
            frame.domain = rs.timestamp_domain.hardware_clock
            frame.frame_number = index
            frame.profile = profile.as_video_stream_profile()
            if bpp == 2:
                frame.depth_units = 0.001
            sensor.on_video_frame(frame)
        while queue.poll_for_frame():
            pass
    for sensor in (depth_sensor, color_sensor):
        sensor.stop()
        sensor.close()
    # The bag is indexed only when the recorder is destroyed: drop every reference.
    del recorder, depth_sensor, color_sensor, device, depth_profile, color_profile, queue
    gc.collect()


def main():
    path, header = sys.argv[1], json.loads(sys.argv[2])
    write(path, header, sys.stdin.buffer)


if __name__ == "__main__":
    main()
