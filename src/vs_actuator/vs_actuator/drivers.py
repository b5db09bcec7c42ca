"""Drivers behind one small interface: `apply(drive, at)` and `close()`.

`at` is the instant (s, the node's clock) the drive is to take effect. A driver whose board keeps
time itself (`timed`) receives each drive ahead of its instant; for the others the actuator node
holds the drive and calls `apply` at its instant.

- `null`: keeps the last drive (dry runs, tests);
- `sim`: hands the drive to a callback (the node publishes it on /sim/drive for vs_sim, stamped
  with its instant: the simulated board applies it then, or on arrival when it comes later);
- `serial`: a line protocol to a motor board over a serial port:
      host -> board:  "W <seconds>\\n" (once, at open: the board's own watchdog; the board
                                     must zero its drive when no line came for that long)
                      "V <drive>\\n"   (drive as a decimal float, command units)
                      "S\\n"           (stop: zero drive, sent on estop, watchdog and close)
      board -> host:  "OK\\n" after each line (read if `expect_ack`), anything else is an error.
  115200 baud, 8N1, raw mode. The board's watchdog is the backstop of the actuator node's:
  it holds when the host process dies or stalls (a Python process can be held for hundreds of
  ms by a blocking call in its DDS layer; see the README).
"""

from __future__ import annotations

import os
import termios
from collections.abc import Callable


class DriverError(Exception):
    """The driver cannot reach the motor."""


class Driver:
    """Base: the drive actually sent last."""

    last: float = 0.0
    timed: bool = False  # the board applies each drive at its instant itself

    def apply(self, drive: float, at: float) -> None:
        """Send the drive (to take effect at `at`, s)."""
        self.last = drive

    def stop(self) -> None:
        """Zero drive, as directly as the hardware allows."""
        self.apply(0.0, 0.0)

    def close(self) -> None:
        """Stop and release."""
        self.stop()


class NullDriver(Driver):
    """Remembers, sends nothing."""


class SimDriver(Driver):
    """Forwards to a callback (publishing /sim/drive); the simulated board keeps time."""

    timed = True

    def __init__(self, send: Callable[[float, float], None], now: Callable[[], float]) -> None:
        self.send = send
        self.now = now

    def stop(self) -> None:
        self.apply(0.0, self.now())

    def apply(self, drive: float, at: float) -> None:
        self.last = drive
        self.send(drive, at)


class SerialDriver(Driver):
    """The line protocol above on a tty."""

    def __init__(
        self,
        port: str,
        expect_ack: bool = False,
        timeout: float = 0.05,
        board_watchdog: float = 0.0,
    ) -> None:
        try:
            self.fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
        except OSError as exc:
            raise DriverError(f"cannot open serial port {port}: {exc.strerror}") from None
        attrs = termios.tcgetattr(self.fd)
        attrs[0] = 0  # iflag: raw
        attrs[1] = 0  # oflag
        attrs[2] = termios.CS8 | termios.CREAD | termios.CLOCAL
        attrs[3] = 0  # lflag: no echo, non-canonical
        attrs[4] = attrs[5] = termios.B115200
        attrs[6][termios.VMIN] = 0
        attrs[6][termios.VTIME] = max(1, int(timeout * 10))
        termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        self.expect_ack = expect_ack
        if board_watchdog > 0.0:
            try:
                self._send(f"W {board_watchdog:.6g}\n")
            except DriverError as exc:
                os.close(self.fd)
                raise DriverError(
                    f"{exc} (a board without its own watchdog: set board_watchdog_periods to 0)"
                ) from None

    def _send(self, line: str) -> None:
        try:
            os.write(self.fd, line.encode("ascii"))
            if self.expect_ack:
                reply = b""
                while not reply.endswith(b"\n"):
                    chunk = os.read(self.fd, 16)
                    if not chunk:
                        raise DriverError(f"motor board did not acknowledge {line.strip()!r}")
                    reply += chunk
                if reply.strip() != b"OK":
                    raise DriverError(f"motor board answered {reply.strip()!r}")
        except OSError as exc:
            raise DriverError(f"serial write failed: {exc.strerror}") from None

    def apply(self, drive: float, at: float) -> None:
        self._send(f"V {drive:.6g}\n")
        self.last = drive

    def stop(self) -> None:
        self._send("S\n")
        self.last = 0.0

    def close(self) -> None:
        try:
            self.stop()
        finally:
            os.close(self.fd)
