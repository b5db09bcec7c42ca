"""`recorder_node`: the loop topics into a rosbag2 bag (MCAP storage, written with rosbags).

Messages are stored as received (serialized CDR, no conversion); log times are the recorder's
receive times. Each topic is subscribed at start with its known type, so nothing is missed while
the graph discovers itself. The recorder keeps out of the loop's way: it lowers its own CPU
priority (`niceness`) and the callbacks only queue what arrives, a writer thread writes it. The
bag is closed (summary and metadata written) on Ctrl-C, SIGTERM or after `duration`; the
closing line counts, per frame topic, the stamps missing between those recorded.
"""

from __future__ import annotations

import os
import queue
import struct
import threading
import time
from pathlib import Path

from rclpy.qos import HistoryPolicy, QoSProfile
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Empty

from vs_common.diagnostics import StampGaps
from vs_common.node import StartupError, VsNode, declare, run
from vs_common.qos import profile

# topic -> (type, QoS profile name of the subscription)
KNOWN_TOPICS = {
    "/actuator/encoder": ("sensor_msgs/msg/JointState", "sensor_data"),
    "/tracker/centroid": ("geometry_msgs/msg/PointStamped", "sensor_data"),
    "/control/command": ("sensor_msgs/msg/JointState", "sensor_data"),
    "/control/reference_active": ("geometry_msgs/msg/PointStamped", "latched"),
    "/control/reference": ("geometry_msgs/msg/PointStamped", "latched"),
    "/actuator/applied": ("sensor_msgs/msg/JointState", "sensor_data"),
    "/ident/reference": ("sensor_msgs/msg/JointState", "sensor_data"),
    "/sim/true_position": ("sensor_msgs/msg/JointState", "reliable"),
    "/sim/exposure_mean": ("geometry_msgs/msg/PointStamped", "reliable"),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", "reliable"),
    "/camera/image_raw": ("sensor_msgs/msg/Image", "reliable"),
}
DEFAULT_TOPICS = [t for t in KNOWN_TOPICS if t != "/camera/image_raw"]
TRUTH_TOPICS = ("/sim/true_position", "/sim/exposure_mean")  # the sim's ground truth
# one message per frame: gaps between their stamps are frames missing from the bag
FRAME_TOPICS = ("/actuator/encoder", "/tracker/centroid", "/control/command", "/camera/image_raw")


def header_stamp(data: bytes) -> float:
    """header.stamp (s) of a serialized message that starts with a std_msgs/Header: after
    the 4-byte CDR encapsulation, int32 sec and uint32 nanosec in its byte order."""
    order = "<" if len(data) > 1 and data[1] & 1 else ">"
    sec, nsec = struct.unpack_from(order + "iI", data, 4)
    return sec + nsec * 1e-9


def message_class(msgtype: str) -> type:
    """The rclpy message class of 'pkg/msg/Name'."""
    import importlib

    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


READY_TOPIC = "/vs/recorder_ready"
# Messages the recorder's queue holds per topic while it falls behind (a stalled process, a
# slow disk): 4 s of a 500 frames/s loop. The publishers' QoS is matched (best effort stays
# best effort); only the depth of this side's queue changes. Images: 100 (6.5 MB at 256x256).
DEPTH = 2000
IMAGE_DEPTH = 100


def deep(qos: QoSProfile, depth: int) -> QoSProfile:
    """`qos` with a keep-last queue of at least `depth` messages (a copy)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(qos.depth, depth),
        reliability=qos.reliability,
        durability=qos.durability,
    )


class RecorderNode(VsNode):
    """Writes what it receives."""

    def __init__(self) -> None:
        super().__init__("recorder")
        bag = str(declare(self, "bag", "", "output bag folder (must not exist)"))
        topics = list(declare(self, "topics", DEFAULT_TOPICS, "topics to record"))
        self.duration = float(declare(self, "duration", 0.0, "stop after s (0: never)", 0.0, 1e7))
        niceness = int(
            declare(
                self,
                "niceness",
                10,
                "added to this process's nice value at start (lower CPU priority than the loop)",
                0,
                19,
                read_only=True,
            )
        )
        if niceness:
            os.nice(niceness)
        self.required = [
            t
            for t in declare(
                self,
                "ready_when_matched",
                [""],
                "topics whose publishers must be matched before the recorder announces "
                f"itself ready (a subscription on {READY_TOPIC})",
            )
            if t
        ]
        if not bag:
            raise StartupError("parameter 'bag' is required (the output folder)")
        if Path(bag).exists():
            raise StartupError(f"bag {bag} already exists: choose a new name")
        unknown = [t for t in topics if t not in KNOWN_TOPICS]
        if unknown:
            raise StartupError(
                f"cannot record {unknown[0]}: unknown type (known: {', '.join(KNOWN_TOPICS)})"
            )
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.counts: dict[str, int] = {}
        self.gaps = {t: StampGaps() for t in topics if t in FRAME_TOPICS}
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()  # (topic, receive ns, data)
        self.writer_thread = threading.Thread(target=self.write_loop, name="writer", daemon=True)
        self.connections = {}
        self.subscriptions_by_topic: dict[str, object] = {}
        for topic in topics:
            msgtype, qos = KNOWN_TOPICS[topic]
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype, typestore=self.typestore
            )
            self.counts[topic] = 0
            self.subscriptions_by_topic[topic] = self.create_subscription(
                message_class(msgtype),
                topic,
                lambda data, t=topic: self.on_message(t, data),
                deep(profile(qos), IMAGE_DEPTH if msgtype.endswith("/Image") else DEPTH),
                raw=True,
            )
        missing = [t for t in self.required if t not in self.subscriptions_by_topic]
        if missing:
            raise StartupError(f"ready_when_matched names {missing[0]}, which is not recorded")
        self.ready = None
        if self.required:
            self.ready_timer = self.create_timer(0.02, self.check_ready)
        self.started = time.monotonic()
        self.closed = False
        self.writer_thread.start()
        if self.duration > 0:
            self.create_timer(0.05, self.check_duration)
        self.get_logger().info(f"recording {len(topics)} topics to {bag}")

    def check_ready(self) -> None:
        """Announce readiness once every required topic's publisher is matched: a lockstep sim
        waits for it, so no frame goes out before the recorder can hear the whole loop."""
        if self.ready is not None:
            return
        if all(self.subscriptions_by_topic[t].get_publisher_count() > 0 for t in self.required):
            self.ready = self.create_subscription(Empty, READY_TOPIC, lambda _m: None, 1)
            self.destroy_timer(self.ready_timer)
            self.get_logger().info(f"matched the publishers of {', '.join(self.required)}")

    def on_message(self, topic: str, data: bytes) -> None:
        if not self.closed:
            self.inbox.put((topic, time.time_ns(), data))

    def write_loop(self) -> None:
        """Write what the callbacks queued, until a None arrives."""
        while (item := self.inbox.get()) is not None:
            topic, received, data = item
            self.writer.write(self.connections[topic], received, data)
            self.counts[topic] += 1
            if topic in self.gaps:
                try:
                    self.gaps[topic].add(header_stamp(data))
                except struct.error:
                    pass  # shorter than a header: recorded, not counted

    def check_duration(self) -> None:
        if time.monotonic() - self.started > self.duration:
            self.finish(0)

    def destroy_node(self) -> None:
        if not self.closed:
            self.closed = True
            self.inbox.put(None)
            self.writer_thread.join()
            self.writer.close()
            summary = ", ".join(
                f"{t} {n}" + (f" ({self.gaps[t].missing} missing)" if t in self.gaps else "")
                for t, n in self.counts.items()
                if n
            )
            self.get_logger().info(f"bag closed: {summary or 'no messages'}")
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script `recorder_node`."""
    return run(RecorderNode, args, name="recorder_node")


if __name__ == "__main__":
    raise SystemExit(main())
