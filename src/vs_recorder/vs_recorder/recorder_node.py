"""`recorder_node`: topics into a rosbag2 bag (MCAP storage, written with rosbags).

Messages are stored as received (serialized CDR, no conversion), each once: a message equal to
the previous one on a stamped per-frame topic (RESENT_TOPICS) is a frame the lockstep sim sent
again, or a node's repeated answer to it, and is counted, not stored; log times are the
recorder's receive times (the middleware's, when DDS received each message); topic names are
resolved in the recorder's namespace (relative names: a recorder in /left records
/left/tracker/centroid). The topics of the project's table (vs_common.topics) are subscribed at
start with their known type, so nothing is missed while the graph discovers itself; any other
topic is subscribed once a publisher offers it (its type from the graph, a QoS compatible with
every publisher). Each topic's connection holds the QoS its publishers offer (a latched topic
replays latched); metadata.yaml names the ROS distribution (ROS_DISTRO).

The recorder keeps out of the loop's way and keeps up with it: it lowers its own CPU priority
(`niceness`: the threads it starts; DDS's receive threads keep theirs, and their sockets are
widened to vs_common.transport.RECEIVE_BUFFER so nothing is dropped while they wait); no
executor calls back per message: a writer thread takes what each subscription's DDS queue
holds (vs_recorder.intake) and writes it, flushing the file every FLUSH_PERIOD: a recorder
killed (SIGKILL) loses at most the messages of its last FLUSH_PERIOD, and `vs bag repair BAG`
makes the rest readable. The bag is closed (summary and metadata written) on Ctrl-C, SIGTERM
or after `duration`, once the writer has taken what was still queued (at most DRAIN_S more).

The closing line counts, per frame topic, the stamps missing between those recorded, and per
topic the messages the recorder lost (gaps in the publisher's sequence numbers:
vs_recorder.loss), and names the requested topics nobody offered; the bag's metadata holds the
losses (custom_data vs_bags.reader.LOST_KEY: JSON, topic to count, for the topics whose count
is known). A write that fails (a full disk, a file size limit) stops the recording: one line
says why, the bag is closed with what reached the disk, and the node stays up, its
/diagnostics status an error, until it is stopped.
"""

from __future__ import annotations

import errno
import json
import os
import struct
import threading
import time
from pathlib import Path
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from std_msgs.msg import Empty

from vs_bags.reader import LOST_KEY
from vs_bags.repair import RepairError, close_in_place, unclosed
from vs_bags.typestore import typestore
from vs_bags.writer import flush
from vs_common import topics as T
from vs_common.diagnostics import StampGaps, StatusPublisher
from vs_common.node import VsNode, run, timer_clock
from vs_common.parameters import Parameter, ParameterSchema, StartupError
from vs_common.qos import deep, profile
from vs_common.transport import widen_receive_buffers

from .intake import Intake
from .loss import SequenceGaps

# the topics recorded by default (relative: resolved in the recorder's namespace), the
# ground truth (left out of live recordings) and the topics with one message per frame
RECORDED = (
    T.ENCODER,
    T.CENTROID,
    T.COMMAND,
    T.REFERENCE_ACTIVE,
    T.REFERENCE,
    T.APPLIED,
    T.ACTUATOR_STATE,
    T.IDENT_REFERENCE,
    T.IDENT_PLAN,
    T.TRUE_POSITION,
    T.EXPOSURE_MEAN,
    T.CAMERA_INFO,
    T.EXCITATION,
    T.DESIGN_MODEL,
    T.MODEL_OFFER,
)
KNOWN_TOPICS = {t.name: t for t in (*RECORDED, T.IMAGE)}
DEFAULT_TOPICS = [t.name for t in RECORDED] + [T.DIAGNOSTICS]
TRUTH_TOPICS = tuple(t.name for t in RECORDED if t.truth)
FRAME_TOPICS = tuple(t.name for t in T.TOPICS if t.per_frame)
# a lockstep frame resent (its command lost) comes again on these, byte for byte
RESENT_TOPICS = (*FRAME_TOPICS, T.CAMERA_INFO.name, T.APPLIED.name)
DIAGNOSTICS_TYPE = "diagnostic_msgs/msg/DiagnosticArray"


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


def compatible_qos(offered: list[QoSProfile]) -> QoSProfile:
    """A subscription QoS that matches every publisher: best effort if any offers only that,
    transient local if all of them do (what `ros2 bag record` does)."""
    best_effort = any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered)
    latched = bool(offered) and all(
        q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=10,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def bag_qos(q: QoSProfile) -> Qos:
    """An rclpy QoS profile as rosbags writes it into the bag's metadata."""
    never = QosTime(sec=0, nsec=0)
    return Qos(
        history=QosHistory(int(q.history)),
        depth=int(q.depth),
        reliability=QosReliability(int(q.reliability)),
        durability=QosDurability(int(q.durability)),
        deadline=never,
        lifespan=never,
        liveliness=QosLiveliness(int(q.liveliness)),
        liveliness_lease_duration=never,
        avoid_ros_namespace_conventions=False,
    )


def set_distribution(bag: Path, distro: str) -> None:
    """metadata.yaml's ros_distro: the distribution the graph ran (rosbags writes 'rosbags')."""
    meta = bag / "metadata.yaml"
    if meta.is_file():
        text = meta.read_text()
        meta.write_text(text.replace("ros_distro: rosbags", f"ros_distro: {distro}"))


READY_TOPIC = T.RECORDER_READY.name
# Messages each subscription's DDS queue (the only queue) holds while the writer falls behind
# (a stalled process, a slow disk): 2 s of a 1000 frames/s loop; beyond, the oldest go and are
# counted as lost. The publishers' QoS is matched (best effort stays best effort); only the
# depth of this side's queue changes. Images: 100 (6.5 MB at 256x256).
DEPTH = 2000
IMAGE_DEPTH = 100
# The writer thread writes rosbags' pending chunk and flushes the file this often (s): what a
# kill loses. rosbags alone holds up to 1 MiB in memory until its chunk fills or the bag closes.
FLUSH_PERIOD = 1.0
# The writer thread looks for new messages this often (s) when it found none, takes at most
# TAKE_LIMIT per look, and at the close goes on taking until none is left, for at most DRAIN_S.
POLL_PERIOD = 0.005
TAKE_LIMIT = 2000
DRAIN_S = 3.0
WRITE_FAILURES = {
    errno.ENOSPC: "the disk is full",
    errno.EFBIG: "the file size limit was hit",
    errno.EDQUOT: "the disk quota is exceeded",
}


PARAMETERS = ParameterSchema(
    Parameter("bag", "", "output bag folder (must not exist)"),
    Parameter("topics", DEFAULT_TOPICS, "topics to record"),
    Parameter("duration", 0.0, "stop after s (0: never)", 0.0, 1e7),
    Parameter(
        "niceness",
        10,
        "added to this process's nice value at start (lower CPU priority than the loop; no"
        " effect under real-time priority)",
        0,
        19,
    ),
    Parameter(
        "ready_when_matched",
        [""],
        "topics whose publishers must be matched before the recorder announces itself ready"
        f" (a subscription on {READY_TOPIC})",
    ),
)


class RecorderNode(VsNode):
    """Writes what it receives to an MCAP bag (rosbag2), log times = receive times."""

    PARAMETERS = PARAMETERS

    def __init__(self) -> None:
        super().__init__("recorder")
        v = PARAMETERS.declare(self)
        bag = v.text("bag")
        topics = v.sequence("topics")
        self.duration = v.number("duration")
        niceness = v.integer("niceness")
        if niceness:
            os.nice(niceness)
        self.required = [t for t in v.sequence("ready_when_matched") if t]
        if not bag:
            raise StartupError("parameter 'bag' is required (the output folder)")
        if unclosed(bag):
            raise StartupError(
                f"bag {bag} exists and was never closed (its recorder killed?):"
                f" `vs bag repair {bag}` rebuilds it; record to a new name"
            )
        if Path(bag).exists():
            raise StartupError(f"bag {bag} already exists: choose a new name")
        self.typestore = typestore()
        self.bag = Path(bag)
        self.writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.counts: dict[str, int] = {}
        self.intake = Intake(self)
        # its DDS sockets hold 0.5 s of the loop's messages, not 35 ms, while it is held up
        self.buffers = widen_receive_buffers()
        self.stopping = threading.Event()
        self.behind_s = 0.0  # the last message's receive time to its write
        self.cpu_at_first: float | None = None  # process CPU time (s) at the first frame
        self.writer_thread = threading.Thread(target=self.write_loop, name="writer", daemon=True)
        self.connections: dict[str, Connection] = {}  # added at each topic's first message
        self.types: dict[str, str] = {}
        self.subscriptions_by_topic: dict[str, Subscription] = {}
        self.pending: list[str] = []  # not in the table: subscribed once the graph has them
        self.names = {t: self.resolve_topic_name(t) for t in topics}  # as the bag holds them
        # the table's relative name of each topic, however the user spelled it
        table = {self.resolve_topic_name(t.name): t.name for t in T.TOPICS}
        relative = {t: table.get(self.names[t], T.relative(t)) for t in topics}
        self.gaps = {t: StampGaps() for t in topics if relative[t] in FRAME_TOPICS}
        # the last message stored of each RESENT_TOPICS topic, and the copies left out
        self.previous: dict[str, bytes] = {t: b"" for t in topics if relative[t] in RESENT_TOPICS}
        self.resent = dict.fromkeys(self.previous, 0)
        self.sequences = {t: SequenceGaps() for t in topics}
        # the table's topics as this node resolves them (a namespace, any spelling)
        known_as = {self.resolve_topic_name(t.name): t for t in KNOWN_TOPICS.values()}
        for topic in topics:
            self.counts[topic] = 0
            known = known_as.get(self.names[topic])
            if topic == T.DIAGNOSTICS:
                self.subscribe(topic, DIAGNOSTICS_TYPE, profile("reliable"))
            elif known is not None:
                self.subscribe(topic, known.msgtype, profile(known.qos))
            else:
                self.pending.append(topic)
        if self.pending:
            self.create_timer(0.1, self.find_pending, clock=timer_clock(self))
        self.required = self.recorded_as(self.required)
        self.ready: Subscription | None = None
        if self.required:
            self.ready_timer = self.create_timer(
                0.02, self.check_ready, clock=timer_clock(self)
            )
        self.started = time.monotonic()
        self.closed = False
        self.failed = ""  # why writing stopped (a full disk), once it has
        self.writer_thread.start()
        self.status = StatusPublisher(self, self.diagnostics)
        if self.duration > 0:
            self.create_timer(0.05, self.check_duration, clock=timer_clock(self))
        self.get_logger().info(
            f"recording {len(topics)} topics to {bag}; receive buffers"
            f" {', '.join(str(b) for b in sorted(set(self.buffers)))} bytes"
        )

    def recorded_as(self, names: list[str]) -> list[str]:
        """Each of `names` as the recorded topic it resolves to (relative, absolute and
        namespaced spellings compared the ROS way); StartupError for one not recorded."""
        by_resolved = {self.resolve_topic_name(t): t for t in self.subscriptions_by_topic}
        out = []
        for name in names:
            key = by_resolved.get(self.resolve_topic_name(name))
            if key is None:
                raise StartupError(
                    f"ready_when_matched names {name}, which is not recorded (recorded: "
                    + ", ".join(sorted(by_resolved))
                    + ")"
                )
            out.append(key)
        return out

    def check_ready(self) -> None:
        """Announce readiness once every required topic's publisher is matched: a lockstep sim
        waits for it, so no frame goes out before the recorder can hear the whole loop."""
        if self.ready is not None:
            return
        if all(self.subscriptions_by_topic[t].get_publisher_count() > 0 for t in self.required):
            # said before it is announced: whoever sees the announcement finds the line logged
            self.get_logger().info(f"matched the publishers of {', '.join(self.required)}")
            self.ready = self.create_subscription(Empty, READY_TOPIC, lambda _m: None, 1)
            self.destroy_timer(self.ready_timer)

    def diagnostics(self) -> tuple[str, str, dict[str, object]]:
        """Level, message and values of this node's /diagnostics status."""
        values: dict[str, object] = {f"messages {self.names[t]}": n for t, n in self.counts.items()}
        values.update({f"missing {self.names[t]}": g.missing for t, g in self.gaps.items()})
        values.update({f"resent {self.names[t]}": n for t, n in self.resent.items() if n})
        values.update({f"lost {self.names[t]}": n for t, n in self.losses().items()})
        values["behind_s"] = f"{self.behind_s:.3f}"
        if self.pending:
            values["never_offered"] = ", ".join(self.names[t] for t in self.pending)
        if self.failed:
            return "error", self.failed, values
        return "ok", f"recording to {self.bag}", values

    def own_diagnostics(self, data: bytes) -> bool:
        """A /diagnostics message from a node in this recorder's namespace (all of them in
        the root namespace): /diagnostics is absolute, shared by every instrument."""
        ns = self.get_namespace().rstrip("/")
        if not ns:
            return True
        try:
            msg: Any = self.typestore.deserialize_cdr(data, DIAGNOSTICS_TYPE)
        except Exception:  # noqa: BLE001 - not ours to judge: keep it
            return True
        return any(st.name.startswith(ns + "/") for st in msg.status)

    def subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> None:
        """Record `topic` (its serialized messages, as received)."""
        self.types[topic] = msgtype
        self.subscriptions_by_topic[topic] = self.intake.add(
            topic,
            self.names[topic],
            message_class(msgtype),
            deep(qos, IMAGE_DEPTH if msgtype.endswith("/Image") else DEPTH),
        )

    def find_pending(self) -> None:
        """Subscribe to requested topics outside the table once a publisher offers them:
        their type from the graph, their QoS compatible with every publisher's."""
        if not self.pending:
            return
        types = dict(self.get_topic_names_and_types())
        for topic in list(self.pending):
            name = self.names[topic]
            if not types.get(name):
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue
            msgtype = types[name][0]
            try:
                message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.report("warn", f"cannot record {name}: type {msgtype} is not installed")
                continue
            self.pending.remove(topic)
            self.subscribe(topic, msgtype, compatible_qos([i.qos_profile for i in infos]))
            self.get_logger().info(f"recording {name} ({msgtype}), found on the graph")

    def write_loop(self) -> None:
        """Take and write what the subscriptions queued, flushing every FLUSH_PERIOD, until
        `stopping` is set and nothing is left (at most DRAIN_S more), or a write fails."""
        due = time.monotonic() + FLUSH_PERIOD
        drain_until = None
        try:
            while True:
                stopping = self.stopping.is_set()
                if stopping and drain_until is None:
                    drain_until = time.monotonic() + DRAIN_S
                taken = self.intake.take(TAKE_LIMIT)
                for item in taken:
                    self.store(*item)
                if taken:
                    self.behind_s = time.time() - taken[-1][1] * 1e-9
                if time.monotonic() >= due:
                    flush(self.writer)
                    due = time.monotonic() + FLUSH_PERIOD
                if drain_until is not None and (not taken or time.monotonic() > drain_until):
                    return
                if not taken:
                    self.stopping.wait(POLL_PERIOD)
        except OSError as exc:
            self.stop_writing(exc)

    def stop_writing(self, exc: OSError) -> None:
        """A write failed: stop recording, close the bag with what reached the disk (cut after
        its last complete chunk), and say so in one line."""
        why = WRITE_FAILURES.get(exc.errno or 0, exc.strerror or str(exc))
        self.failed = f"recording stopped: {why} (writing {self.bag})"
        storage: Any = self.writer.storage
        self.writer.storage = None  # closed here, not again by destroy_node
        try:
            if storage is not None:
                storage.bio.close()  # what it still buffers cannot be written either
        except OSError:
            pass
        try:
            kept = close_in_place(self.bag).messages
        except RepairError as err:
            self.failed += f"; the bag is left unclosed ({err}): run `vs bag repair {self.bag}`"
        else:
            set_distribution(self.bag, os.environ.get("ROS_DISTRO", "jazzy"))
            lost = sum(self.counts.values()) - sum(kept.values())
            for t in self.counts:
                self.counts[t] = kept.get(self.names[t], 0)
            self.failed += (
                f"; the bag is closed with the {sum(kept.values())} messages on disk"
                f" ({lost} written since the last flush are lost)"
            )
        self.get_logger().error(self.failed)

    def store(self, topic: str, received: int, data: bytes, seq: int | None = None) -> None:
        """Write one received message, `seq` its publication sequence number (a resent frame
        is counted, not stored; another instrument's /diagnostics is left out)."""
        if topic == T.DIAGNOSTICS and not self.own_diagnostics(data):
            return  # another instrument's status on the stack's shared topic
        self.sequences[topic].add(seq)
        if self.cpu_at_first is None and topic in self.gaps:
            self.cpu_at_first = time.process_time()
        if topic in self.previous:
            if data == self.previous[topic]:
                self.resent[topic] += 1
                return
            self.previous[topic] = data
        conn = self.connections.get(topic)
        if conn is None:  # the first message: the publishers' QoS into the metadata
            conn = self.connections[topic] = self.writer.add_connection(
                self.names[topic],
                self.types[topic],
                typestore=self.typestore,
                offered_qos_profiles=self.offered_qos(topic),
            )
        self.writer.write(conn, received, data)
        self.counts[topic] += 1
        if topic in self.gaps:
            try:
                self.gaps[topic].add(header_stamp(data))
            except struct.error:
                pass  # shorter than a header: recorded, not counted

    def offered_qos(self, topic: str) -> list:
        """The QoS each publisher of `topic` offers, as rosbag2 metadata holds it (a latched
        topic replays latched)."""
        try:
            infos = self.get_publishers_info_by_topic(self.names[topic])
        except Exception:  # noqa: BLE001 - the graph may be going away
            return []
        return [bag_qos(i.qos_profile) for i in infos]

    def losses(self) -> dict[str, int]:
        """Messages lost per topic (received ones only, their count known: one publisher)."""
        out = {}
        for t, s in self.sequences.items():
            if s.received and s.lost is not None:
                out[t] = s.lost
        return out

    def check_duration(self) -> None:
        if time.monotonic() - self.started > self.duration:
            self.finish(0)

    def destroy_node(self) -> None:
        if not self.closed:
            self.closed = True
            self.stopping.set()
            self.writer_thread.join()
            self.intake.destroy()
            lost = self.losses()
            if not self.failed:
                try:
                    self.writer.set_custom_data(
                        LOST_KEY, json.dumps({self.names[t]: n for t, n in lost.items()})
                    )
                    self.writer.close()
                except OSError as exc:  # the disk filled as the summary was written
                    self.stop_writing(exc)
                else:
                    set_distribution(self.bag, os.environ.get("ROS_DISTRO", "jazzy"))
            summary = ", ".join(
                f"{t} {n}"
                + (f" ({self.gaps[t].missing} missing)" if t in self.gaps else "")
                + (f" ({self.resent[t]} resent, stored once)" if self.resent.get(t) else "")
                + (f" ({lost[t]} lost by the recorder)" if lost.get(t) else "")
                for t, n in self.counts.items()
                if n
            )
            never = [self.names[t] for t in self.pending]
            if never:
                summary += f"; never offered: {', '.join(never)}"
            stored = sum(self.counts.values())
            if stored and self.cpu_at_first is not None:
                cpu = time.process_time() - self.cpu_at_first
                summary += (
                    f"; {cpu:.2f} s of CPU from the first frame on,"
                    f" {cpu / stored * 1e6:.1f} us per message"
                )
            self.get_logger().info(f"bag closed: {summary or 'no messages'}")
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script `recorder_node`."""
    return run(RecorderNode, args, name="recorder_node")


if __name__ == "__main__":
    raise SystemExit(main())
