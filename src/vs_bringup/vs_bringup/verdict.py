"""The launcher's verdict on a recorded servo run: did the loop run, and did the bag keep it.

Two failures, said apart. The loop did not run: the frame source made fewer than LOOP_RAN of
the frames the duration and rate promise, or no command was sent. The recorder lost messages:
the loop made its frames but the bag misses some (the frames the source says it published
that are not in the bag; the messages of other topics the recorder counted as lost from the
publishers' sequence numbers, vs_recorder.loss). A loss above RECORDER_TOLERANCE of the frames
fails the run (the bag is not the run); a smaller one is said and the run passes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

LOOP_RAN = 0.9  # of the frames promised: fewer made and the loop did not run
RECORDER_TOLERANCE = 0.001  # of the frames made: a bag missing more fails the run


@dataclass(frozen=True)
class Recording:
    """What a recorded run's bag and its source say. `in_bag`: the frame topic's messages in
    the bag; `published`: the frames the source says it published (the sim's last status;
    None: unknown, then the bag's frames plus those the recorder counted as lost);
    `lost`: messages lost per topic as the recorder counted them (the frame topic's under
    `frame_topic`, the commands' under `command_topic`)."""

    expected: int  # frames the duration and rate promise (0: no duration)
    in_bag: int
    commands: int
    published: int | None = None
    lost: dict[str, int] = field(default_factory=dict)
    frame_topic: str = "/actuator/encoder"
    command_topic: str = "/control/command"

    def made(self) -> int:
        """The frames the loop made."""
        if self.published is not None:
            return max(self.published, self.in_bag)
        return self.in_bag + self.lost.get(self.frame_topic, 0)


def verdict(r: Recording) -> tuple[int, list[str]]:
    """(exit status 0 or 1, the lines to print) for a recorded run."""
    made = r.made()
    commands_sent = r.commands + r.lost.get(r.command_topic, 0)
    if commands_sent == 0 or (r.expected and made < LOOP_RAN * r.expected):
        return 1, [
            f"the loop did not run: {made} of {r.expected} frames made and {commands_sent}"
            f" commands sent ({r.in_bag} frames and {r.commands} commands recorded)"
        ]
    missing = max(made - r.in_bag, 0)
    others = {t: n for t, n in r.lost.items() if n and t != r.frame_topic}
    if not missing and not others:
        return 0, []
    worst = max([missing, *others.values()])
    share = 100.0 * missing / made if made else 0.0
    line = f"the recorder lost {missing} of {made} frames ({share:.2f} %)"
    if others:
        line += " and " + ", ".join(f"{n} on {t}" for t, n in sorted(others.items()))
    line += ": the loop ran, the bag misses them"
    failed = made > 0 and worst > RECORDER_TOLERANCE * made
    if failed:
        line += f" (more than {100 * RECORDER_TOLERANCE:g} %)"
    return int(failed), [line]
