"""What a servo run did, measured from its bag: settling time and overshoot of each step,
the largest command, and the latency from the image stamp to the drive applied."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vs_analysis.bag import read_series

BAND = 0.02  # settling band, fraction of the step


@dataclass
class StepResult:
    """One step of the reference."""

    time: float
    size: float
    settling: float | None
    overshoot_percent: float


@dataclass
class ServoReport:
    """Steps, command range, latency."""

    steps: list[StepResult]
    max_command: float
    latency_ms: tuple[float, float] | None
    frames: int
    commands: int = 0

    def text(self) -> str:
        lines = [
            f"servo: {self.frames} frames, {self.commands} commands, max |command| "
            f"{self.max_command:.4g}"
        ]
        for s in self.steps:
            settle = f"{s.settling * 1e3:.0f} ms" if s.settling is not None else "did not settle"
            lines.append(
                f"  step of {s.size:+.1f} px at {s.time:.3f} s: settles in {settle}, "
                f"overshoot {s.overshoot_percent:.0f} %"
            )
        if self.latency_ms:
            lines.append(
                "  image stamp to the applied drive (as recorded): median "
                f"{self.latency_ms[0]:.2f} ms, p99 {self.latency_ms[1]:.2f} ms"
            )
        return "\n".join(lines)

    def to_json(self) -> dict[str, object]:
        return {
            "frames": self.frames,
            "commands": self.commands,
            "max_command": self.max_command,
            "steps": [s.__dict__ for s in self.steps],
            "latency_ms": list(self.latency_ms) if self.latency_ms else None,
        }


def servo_report(bag: str) -> ServoReport:
    """Measure the run recorded in `bag`."""
    d = read_series(
        bag,
        {
            "/tracker/centroid": "point.x",
            "/control/reference_active": "point.x",
            "/control/command": "velocity[0]",
            "/actuator/applied": "velocity[0]",
        },
    )
    y, r = d["/tracker/centroid"], d["/control/reference_active"]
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
        out = np.flatnonzero(~(np.abs(seg - rv[i]) <= BAND * abs(size)))
        settled = None
        if out.size == 0:
            settled = 0.0
        elif out[-1] + 1 < seg.size:
            settled = float(ts[out[-1] + 1] - t[i])
        dev = (seg - rv[i]) * np.sign(size)
        over = max(0.0, float(np.nanmax(dev))) / abs(size) * 100 if np.isfinite(dev).any() else 0.0
        steps.append(StepResult(float(t[i] - t[0]), float(size), settled, over))
    u = d["/control/command"].value
    applied = d["/actuator/applied"]
    lat = None
    if len(applied):
        delays = applied.received - applied.stamp
        if np.all(np.abs(delays) < 10.0):  # wall-clock stamps (realtime runs) only
            lat = (float(np.median(delays) * 1e3), float(np.percentile(delays, 99) * 1e3))
    return ServoReport(
        steps, float(np.nanmax(np.abs(u))) if u.size else 0.0, lat, len(y), int(u.size)
    )
