"""What a servo run did, measured from its bag: settling time and overshoot of each step,
the largest command, the latency of each hop of the loop (image stamp to the recorder's receipt
of the centroid, the command and the applied drive: p50, p99, max), the frames missing and the
frames without a command, and the timing figures the nodes put on /diagnostics when it was
recorded. Works on any bag with these topics, a user's own included."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vs_bags.reader import BagError, read_series
from vs_common import topics as T
from vs_common.diagnostics import StampGaps

BAND = 0.02  # settling band, fraction of the step


@dataclass
class StepResult:
    """One step of the reference."""

    time: float
    size: float
    settling: float | None
    overshoot_percent: float
    level: float = float("nan")  # the reference after the step, px (NaN: not known)

    def settles(self) -> str:
        """'settles in N ms' or 'does not settle'."""
        if self.settling is None:
            return "does not settle"
        return f"settles in {self.settling * 1e3:.0f} ms"

    def named(self, number: int) -> str:
        """'step N: A -> B px, settles in M ms' (the reference before and after the step;
        without the level, its size: 'step N: +10 px, ...'), for one of several steps."""
        if np.isfinite(self.level):
            what = f"{self.level - self.size:.4g} -> {self.level:.4g} px"
        else:
            what = f"{self.size:+.4g} px"
        return f"step {number}: {what}, {self.settles()}"


@dataclass
class ServoReport:
    """Steps, command range, latency."""

    steps: list[StepResult]
    max_command: float
    latency_ms: tuple[float, float] | None
    frames: int
    commands: int = 0
    hops_ms: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    frames_missing: int = 0  # gaps between the encoder's stamps (dropped by the camera)
    frames_without_command: int = 0  # frames from the first command whose stamp none carries
    status: dict[str, dict[str, str]] = field(default_factory=dict)  # last /diagnostics

    def text(self) -> str:
        lines = [
            f"servo: {self.frames} frames, {self.commands} commands, max |command| "
            f"{self.max_command:.4g}"
        ]
        for s in self.steps:
            lines.append(
                f"  step of {s.size:+.1f} px at {s.time:.3f} s: {s.settles()}, "
                f"overshoot {s.overshoot_percent:.0f} %"
            )
        if self.latency_ms:
            lines.append(
                "  image stamp to the applied drive (as recorded): median "
                f"{self.latency_ms[0]:.2f} ms, p99 {self.latency_ms[1]:.2f} ms"
            )
        if self.hops_ms:
            lines.append("  latency from the image stamp, as recorded (p50 / p99 / max, ms):")
            for hop, (p50, p99, worst) in self.hops_ms.items():
                lines.append(f"    {hop:<9} {p50:8.2f} {p99:8.2f} {worst:8.2f}")
        lines.append(
            f"  frames missing between encoder stamps {self.frames_missing}, recorded frames"
            f" without a command {self.frames_without_command}"
        )
        share = self.command_shares()
        if share:
            lines.append(
                f"  frame instants {share['instants']:.0f}: without a drive at the motor"
                f" {share['without_command_percent']:.2f} %, without one in time for its"
                f" instant {share['without_on_time_command_percent']:.2f} %"
            )
        nodes = self.node_hops_ms()
        if nodes:
            lines.append(
                "  latency from the image stamp, at the nodes (their clocks, the whole run to"
                " their last /diagnostics; p50 / p99 / max, ms):"
            )
            for hop, (p50, p99, worst) in nodes.items():
                lines.append(f"    {hop:<31} {p50:8.2f} {p99:8.2f} {worst:8.2f}")
        for name, values in self.status.items():
            shown = ", ".join(f"{k} {v}" for k, v in values.items() if k in TIMING_KEYS)
            if shown:
                lines.append(f"  {name}: {shown}")
        return "\n".join(lines)

    def node_hops_ms(self) -> dict[str, tuple[float, float, float]]:
        """Each hop as its node measured it (vs_common.diagnostics.LatencyWindow: the whole
        run's p50 and p99, the all-time max, ms), from the last /diagnostics: the centroid
        published (tracker), the command published (controller), the command received
        (actuator). Unlike the recorded hops these do not include the recorder's own delay
        (it runs below the loop, and at overload it is what falls behind)."""
        out = {}
        for hop, node in NODE_HOPS:
            v = next((v for k, v in self.status.items() if k.rsplit("/", 1)[-1] == node), {})
            try:
                out[hop] = (
                    float(v["latency_run_p50_ms"]),
                    float(v["latency_run_p99_ms"]),
                    float(v["latency_max_ever_ms"]),
                )
            except (KeyError, ValueError):
                continue
        return out

    def command_shares(self) -> dict[str, float]:
        """The frame instants of the run and the share of them without a drive reaching the
        motor, and without one in time for its instant, from the simulated board's last
        status (published when the run ends, so its counts are complete; a rig's motor board
        has no such status: then {}). The instants are those from the first drive's to the
        last drive's, each counted once (`drive_instants`, `drive_instants_missing`: start-up
        and the frames in flight at the end are not the loop's); a sim without these counts:
        the frames produced and dropped from the loop closing on, against the drives. The
        actuator's counts are not used here: its last status may be up to half a second
        older than the end."""
        sim = next((v for k, v in self.status.items() if k.rsplit("/", 1)[-1] == "sim"), None)
        if sim is None:
            return {}
        try:
            late = float(sim["drives_late"])
            if "drive_instants" in sim:
                instants = float(sim["drive_instants"])
                drives = instants - float(sim["drive_instants_missing"])
            else:
                instants = float(sim["frames"]) + float(sim["frames_dropped"])
                instants -= float(sim.get("frames_before_loop_closed", 0))
                drives = float(sim["drives"])
        except (TypeError, KeyError, ValueError):
            return {}
        if instants <= 0:
            return {}
        return {
            "instants": instants,
            "without_command_percent": max(0.0, 100.0 * (1 - drives / instants)),
            "without_on_time_command_percent": max(0.0, 100.0 * (1 - (drives - late) / instants)),
        }

    def to_json(self) -> dict[str, object]:
        return {
            "frames": self.frames,
            "commands": self.commands,
            "max_command": self.max_command,
            "steps": [s.__dict__ for s in self.steps],
            "latency_ms": list(self.latency_ms) if self.latency_ms else None,
            "hops_ms": {k: list(v) for k, v in self.hops_ms.items()},
            "frames_missing": self.frames_missing,
            "frames_without_command": self.frames_without_command,
            "status": self.status,
            "node_hops_ms": {k: list(v) for k, v in self.node_hops_ms().items()},
            **self.command_shares(),
        }


NODE_HOPS = (  # (hop, the node that measures it on /diagnostics)
    ("centroid published (tracker)", "tracker"),
    ("command published (controller)", "controller"),
    ("command received (actuator)", "actuator"),
)
# the /diagnostics values the report prints (all are kept in the JSON)
TIMING_KEYS = (
    "frames_dropped",
    "frames_before_loop_closed",
    "drives_late",
    "drives_late_max_ms",
    "images_missing",
    "frames_bridged",
    "commands_on_time",
    "commands_late",
    "commands_late_max_s",
    "actuation_delay_s",
    "watchdog_late_max_s",
)


def statuses(bag: str) -> list[tuple[float, str, dict[str, str]]]:
    """Every /diagnostics status in the bag, in order: (receipt time s, node name, values)."""
    from rosbags.rosbag2 import Reader

    from vs_bags.typestore import typestore

    store = typestore()
    out: list[tuple[float, str, dict[str, str]]] = []
    try:
        with Reader(bag) as reader:
            conns = [c for c in reader.connections if c.topic == T.DIAGNOSTICS]
            for conn, logtime, raw in reader.messages(connections=conns) if conns else ():
                msg: Any = store.deserialize_cdr(raw, conn.msgtype)  # rosbags': fields untyped
                for st in msg.status:
                    out.append((logtime * 1e-9, st.name, {kv.key: kv.value for kv in st.values}))
    except Exception as exc:  # rosbags raises several types for broken bags
        raise BagError(f"cannot read /diagnostics of {bag}: {str(exc).splitlines()[0]}") from None
    return out


def last_status(bag: str) -> dict[str, dict[str, str]]:
    """The last /diagnostics status of each node in the bag ({} without the topic)."""
    return {name: values for _, name, values in statuses(bag)}


def _hop(stamps: np.ndarray, received: np.ndarray, frames: np.ndarray) -> tuple | None:
    """p50/p99/max (ms) of received - stamp for the messages stamped like a frame."""
    if not stamps.size or not frames.size:
        return None
    ok = np.isin(np.round(stamps, 6), np.round(frames, 6))
    d = (received - stamps)[ok]
    if not d.size or not np.all(np.abs(d) < 10.0):  # wall-clock stamps (realtime runs) only
        return None
    p50, p99 = np.percentile(d, [50, 99]) * 1e3
    return float(p50), float(p99), float(d.max() * 1e3)


def servo_report(bag: str, band: float = BAND) -> ServoReport:
    """Measure the run recorded in `bag`; settling within `band` (a fraction of the step)."""
    d = read_series(
        bag,
        {
            T.CENTROID.absolute: "point.x",
            T.REFERENCE_ACTIVE.absolute: "point.x",
            T.COMMAND.absolute: "velocity[0]",
            T.APPLIED.absolute: "velocity[0]",
            T.ENCODER.absolute: "position[0]",
        },
    )
    y, r = d[T.CENTROID.absolute], d[T.REFERENCE_ACTIVE.absolute]
    t = y.stamp
    # the reference in force at each centroid: the latest one stamped at or before it
    ok = np.isfinite(r.value)
    idx = np.searchsorted(r.stamp[ok], t + 1e-9, side="right") - 1
    rv = np.where(idx >= 0, r.value[ok][np.clip(idx, 0, None)], np.nan) if ok.any() else t * np.nan
    steps = []
    changes = [
        i
        for i in range(1, rv.size)
        if np.isfinite(rv[i - 1]) and np.isfinite(rv[i]) and rv[i] != rv[i - 1]
    ]
    for n, i in enumerate(changes):
        end = changes[n + 1] if n + 1 < len(changes) else rv.size
        size = rv[i] - rv[i - 1]
        seg, ts = y.value[i:end], t[i:end]
        out = np.flatnonzero(~(np.abs(seg - rv[i]) <= band * abs(size)))
        settled = None
        if out.size == 0:
            settled = 0.0
        elif out[-1] + 1 < seg.size:
            settled = float(ts[out[-1] + 1] - t[i])
        dev = (seg - rv[i]) * np.sign(size)
        over = max(0.0, float(np.nanmax(dev))) / abs(size) * 100 if np.isfinite(dev).any() else 0.0
        steps.append(StepResult(float(t[i] - t[0]), float(size), settled, over, float(rv[i])))
    u = d[T.COMMAND.absolute].value
    frames = d[T.ENCODER.absolute].stamp if len(d[T.ENCODER.absolute]) else y.stamp
    gaps = StampGaps()
    for x in frames:
        gaps.add(float(x))
    hops = {
        name: h
        for name, topic in (
            ("centroid", T.CENTROID.absolute),
            ("command", T.COMMAND.absolute),
            ("applied", T.APPLIED.absolute),
        )
        if (h := _hop(d[topic].stamp, d[topic].received, frames)) is not None
    }
    lat = hops["applied"][:2] if "applied" in hops else None  # the applied hop's p50, p99
    cmd_stamps = d[T.COMMAND.absolute].stamp
    if cmd_stamps.size:  # from the first command on: the frames before it are start-up
        frames = frames[frames >= cmd_stamps.min() - 1e-6]
    commanded = np.isin(np.round(frames, 6), np.round(cmd_stamps, 6))
    return ServoReport(
        steps,
        float(np.nanmax(np.abs(u))) if u.size else 0.0,
        lat,
        len(y),
        int(u.size),
        hops,
        gaps.missing,
        int(np.count_nonzero(~commanded)),
        last_status(bag),
    )
