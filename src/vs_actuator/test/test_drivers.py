"""The serial line protocol against a pseudo-terminal standing in for the motor board."""

import os
import pty
import threading

import pytest

from vs_actuator.drivers import DriverError, NullDriver, SerialDriver, SimDriver


def board(master: int, lines: list[str], answer: bytes | None, count: int = 3) -> threading.Thread:
    def serve() -> None:
        buf = b""
        while len(lines) < count:
            try:
                chunk = os.read(master, 64)
            except OSError:  # the host closed its end (EIO on a pty)
                return
            if not chunk:
                return
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                lines.append(line.decode())
                if answer is not None:
                    os.write(master, answer)

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    return t


@pytest.fixture
def tty():
    """A pseudo-terminal: (the board's end, the device path the driver opens)."""
    master, slave = pty.openpty()
    yield master, os.ttyname(slave)
    os.close(master)
    os.close(slave)


def test_serial_protocol_with_acknowledgements(tty):
    master, port = tty
    lines: list[str] = []
    t = board(master, lines, b"OK\n")
    d = SerialDriver(port, expect_ack=True)
    d.apply(1.5, 0.0)
    d.apply(-0.25, 0.0)
    d.close()
    t.join(timeout=2)
    assert lines == ["V 1.5", "V -0.25", "S"]


def test_serial_board_that_refuses_is_a_driver_error(tty):
    master, port = tty
    board(master, [], b"ERR overcurrent\n")
    d = SerialDriver(port, expect_ack=True)
    with pytest.raises(DriverError, match="overcurrent"):
        d.apply(1.0, 0.0)


def test_missing_port_and_other_drivers():
    with pytest.raises(DriverError, match="cannot open serial port"):
        SerialDriver("/dev/nonexistent-tty")
    sent = []
    sim = SimDriver(lambda u, t: sent.append((u, t)), now=lambda: 7.5)
    sim.apply(2.0, 3.0)  # to take effect at 3.0 s: the simulated board keeps the time
    sim.stop()  # a stop takes effect now
    assert sent == [(2.0, 3.0), (0.0, 7.5)] and sim.timed
    n = NullDriver()
    n.apply(4.0, 0.0)
    assert n.last == 4.0


def test_serial_driver_sets_the_boards_own_watchdog_first(tty):
    master, port = tty
    lines: list[str] = []
    t = board(master, lines, b"OK\n", count=3)
    d = SerialDriver(port, expect_ack=True, board_watchdog=0.05)
    d.apply(2.0, 0.0)
    d.close()
    t.join(timeout=2)
    assert lines == ["W 0.05", "V 2", "S"]


def test_board_without_a_watchdog_command_fails_at_open_with_the_fix(tty):
    master, port = tty
    board(master, [], b"ERR unknown command\n")
    with pytest.raises(DriverError, match="unknown command.*board_watchdog_periods to 0"):
        SerialDriver(port, expect_ack=True, board_watchdog=0.1)
