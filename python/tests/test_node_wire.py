"""The deployment node against peers this project did not write: Cyclone DDS publishes the
simulator's frames as ``sensor_msgs/msg/Image`` and reads the node's
``geometry_msgs/msg/Twist`` back, closing the loop over the wire; pymavlink decodes every
MAVLink packet the node sends (ids, checksums, frames, fields) and feeds it ATTITUDE and a
malformed packet."""

import math
import os
import socket
import subprocess
import time
from dataclasses import dataclass

import numpy as np
import pytest

import uav_active_tracking as uat
from conftest import REPO, rust_program

cyclonedds = pytest.importorskip("cyclonedds")
mavutil = pytest.importorskip("pymavlink.mavutil")

from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int32, sequence, uint8, uint32  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.qos import Policy, Qos  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


# ROS 2's IDL of the two messages, as rosidl maps them to DDS.
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header
    height: uint32
    width: uint32
    encoding: str
    is_bigendian: uint8
    step: uint32
    data: sequence[uint8]


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


C_FB, C_YAW = 0.8, 0.1  # eval-25m's command scales (the paper's, Eq. 21)


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def stamp_now() -> Time:
    t = time.time()
    return Time(sec=int(t), nanosec=int((t - int(t)) * 1e9))


def image_msg(frame: np.ndarray, k: int = 2, encoding: str = "bgr8") -> Image:
    """The RGB frame enlarged k times, in `encoding`."""
    big = np.repeat(np.repeat(frame, k, axis=0), k, axis=1)
    if encoding == "bgr8":
        big = big[:, :, ::-1]
    big = np.ascontiguousarray(big)
    h, w, _ = big.shape
    return Image(
        header=Header(stamp=stamp_now(), frame_id="camera"),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=w * 3,
        data=big.tobytes(),
    )


def is_hold(t: Twist) -> bool:
    return (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z) == (0.0,) * 6


def start_node(domain: int, *extra: str) -> subprocess.Popen:
    exe = rust_program("bin", "tracking-node")
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    return subprocess.Popen(
        [str(exe), "ros2", "--trained-on", "eval-25m", "--exit-idle-s", "3", *extra],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


class Wire:
    """Cyclone DDS endpoints of the camera and command topics."""

    def __init__(self, domain: int) -> None:
        self.dp = DomainParticipant(domain)
        qos = Qos(
            Policy.Reliability.Reliable(duration(seconds=1)),
            Policy.History.KeepLast(10),
        )
        self.images = DataWriter(self.dp, Topic(self.dp, "rt/camera/image_raw", Image), qos=qos)
        self.twists = DataReader(self.dp, Topic(self.dp, "rt/cmd_vel", Twist), qos=qos)

    def wait_matched(self, timeout: float = 20.0) -> None:
        end = time.time() + timeout
        while time.time() < end:
            if (
                self.images.get_publication_matched_status().current_count > 0
                and self.twists.get_subscription_matched_status().current_count > 0
            ):
                return
            time.sleep(0.05)
        raise AssertionError("the node's endpoints were not discovered")

    def command(self, msg: Image, timeout: float = 5.0) -> Twist:
        self.images.write(msg)
        end = time.time() + timeout
        while time.time() < end:
            got = self.twists.take(N=1)
            if got:
                return got[0]
            time.sleep(0.0002)
        raise AssertionError("no Twist back")


def test_closed_loop_over_dds_completes_an_eval_25m_episode():
    domain = 37
    node = start_node(domain)
    try:
        wire = Wire(domain)
        wire.wait_matched()
        env = uat.make("eval-25m", seed=5)
        obs, info = env.reset()
        steps, end = 0, None
        while True:
            tw = wire.command(image_msg(obs[-1]))
            assert abs(tw.linear.x) <= C_FB + 1e-9 and abs(tw.angular.z) <= C_YAW + 1e-9
            assert tw.linear.y == tw.linear.z == tw.angular.x == tw.angular.y == 0.0
            action = np.array([tw.linear.x / C_FB, tw.angular.z / C_YAW], dtype=np.float32)
            obs, _, term, trunc, info = env.step(action)
            steps += 1
            if term or trunc:
                end = info["end_reason"]
                break
        out, err = node.communicate(timeout=60)
    finally:
        if node.poll() is None:
            node.kill()
    assert end == "target_finished", (end, steps, err[-2000:])
    assert f"frames={steps}" in out, out
    p99 = float(out.split("latency_p99_ms=")[1].split()[0])
    print(f"eval-25m over DDS: {steps} steps, {out.strip()}")
    assert p99 < 50.0, out


def test_bad_images_are_refused_and_the_node_goes_on():
    domain = 38
    node = start_node(domain, "--max-frames", "2")
    try:
        wire = Wire(domain)
        wire.wait_matched()
        frame = np.zeros((64, 64, 3), dtype=np.uint8)
        bad = image_msg(frame, 1, "rgb8")
        bad.encoding = "mono16"
        wire.images.write(bad)
        short = image_msg(frame, 1, "rgb8")
        short.data = short.data[:100]
        wire.images.write(short)
        time.sleep(0.3)
        # A refused frame gives no command; only the hold the node sends once the stream
        # has been silent for its gap time (0.25 s) may come.
        assert all(is_hold(t) for t in wire.twists.take(N=10))
        first = image_msg(frame, 1, "rgb8")
        tw = wire.command(first)
        # The same stamp again: refused as a duplicate, no command.
        wire.images.write(first)
        time.sleep(0.3)
        assert all(is_hold(t) for t in wire.twists.take(N=10))
        tw = wire.command(image_msg(frame, 1, "rgb8"))
        assert math.isfinite(tw.linear.x)
        out, err = node.communicate(timeout=30)
    finally:
        if node.poll() is None:
            node.kill()
    assert "encoding `mono16` is not read" in err, err
    assert "bytes for 64x64" in err, err
    assert "is not after the previous one" in err, err


def test_mavlink_stream_decodes_in_pymavlink():
    """The node's MAVLink, sent while it flies the simulator from DDS frames, decoded by
    pymavlink: heartbeats, SET_POSITION_TARGET_LOCAL_NED in LOCAL_NED rotated by the yaw
    pymavlink reports as the autopilot, the yaw rate negated; a malformed packet in is
    counted, not fatal."""
    domain = 39
    port = free_udp_port()
    autopilot = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1)
    node = start_node(domain, "--mavlink", f"127.0.0.1:{port}", "--setpoint-hz", "50", "--max-frames", "60")
    yaw = 0.7
    try:
        wire = Wire(domain)
        wire.wait_matched()
        env = uat.make("eval-25m", seed=6)
        obs, _ = env.reset()
        msgs, twists = [], []
        for k in range(60):
            tw = wire.command(image_msg(obs[-1]))
            twists.append(tw)
            obs, *_ = env.step(np.array([tw.linear.x / C_FB, tw.angular.z / C_YAW], dtype=np.float32))
            while (m := autopilot.recv_match(blocking=False)) is not None:
                msgs.append(m)
            if k == 5 and autopilot.address is not None:
                autopilot.mav.attitude_send(0, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)
                autopilot.write(b"\xfd\x05\x00\x00garbage")
            time.sleep(0.02)
        end = time.time() + 2
        while time.time() < end:
            m = autopilot.recv_match(blocking=True, timeout=0.2)
            if m is not None:
                msgs.append(m)
        out, err = node.communicate(timeout=30)
    finally:
        if node.poll() is None:
            node.kill()
    bad = [m for m in msgs if m.get_type() == "BAD_DATA"]
    assert not bad, bad[:3]
    beats = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    sps = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert beats and sps, [m.get_type() for m in msgs[:10]]
    for b in beats:
        assert b.type == mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER
        assert b.autopilot == mavutil.mavlink.MAV_AUTOPILOT_INVALID
        assert b.get_srcComponent() == 191 and b.mavlink_version == 3
    for s in sps:
        assert s.get_msgId() == 84 and s.coordinate_frame == mavutil.mavlink.MAV_FRAME_LOCAL_NED
        assert s.type_mask == 0b0000_0101_1100_0111
        assert (s.target_system, s.target_component) == (1, 1)
        assert s.vz == 0.0 and abs(s.yaw_rate) <= C_YAW + 1e-6
        assert math.hypot(s.vx, s.vy) <= C_FB + 1e-6
    assert "mavlink_rejected=1" in out, out
    moving = [s for s in sps if math.hypot(s.vx, s.vy) > 1e-3]
    assert moving, "no non-zero setpoint after the autopilot's yaw arrived"
    for s in moving:
        # Rotated by the reported yaw: the velocity points along it.
        assert abs(math.atan2(s.vy, s.vx) - yaw) < 1e-4 or abs(math.atan2(-s.vy, -s.vx) - yaw) < 1e-4
    # The yaw rate is the Twist's, negated (NED's z is down).
    yaw_rates = {round(-t.angular.z, 5) for t in twists}
    assert any(round(s.yaw_rate, 5) in yaw_rates for s in sps)
    # Before the yaw came, only holds were sent (local-ned needs it).
    assert "no ATTITUDE from the autopilot yet" in err
    seqs = [m.get_seq() for m in msgs]
    assert all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:]) if b != a), "sequence numbers step by one"
