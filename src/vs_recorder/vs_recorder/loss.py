"""What the recorder lost of what was published, from the publishers' sequence numbers (no ROS).

DDS numbers each publisher's messages 1, 2, 3, ...; a subscriber that takes 7 after 4 lost 5
and 6 (a datagram dropped, a queue that overflowed while its reader fell behind). A frame the
camera never made has no number: it is the loop's, not the recorder's, and is not counted.
"""

from __future__ import annotations


class SequenceGaps:
    """Messages missing between consecutive sequence numbers of one publisher.

    Counts from the first number received (what was published before the recorder listened is
    not its loss). A number that does not increase (a second publisher on the topic, one
    restarted) makes the count unknown from then on: `lost` is None.
    """

    def __init__(self) -> None:
        self.last = 0
        self.received = 0
        self._lost = 0
        self.known = True

    def add(self, seq: int | None) -> int:
        """Record a message's publication sequence number (None: not known); returns how many
        went missing just before it."""
        self.received += 1
        if seq is None or seq <= 0:
            self.known = False
        if not self.known:
            return 0
        assert seq is not None
        if self.last and seq <= self.last:
            self.known = False
            return 0
        gap = seq - self.last - 1 if self.last else 0
        self._lost += gap
        self.last = seq
        return gap

    @property
    def lost(self) -> int | None:
        """Messages lost between the first and the last received; None when not known."""
        return self._lost if self.known else None
