"""The DDS transport every node of the project uses by default: UDPv4 on the loopback only.

Measured here (`python -m bench.stalls`, README "Stalls in the DDS layer"): with the
shared-memory transport rmw_fastrtps adds under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a
synchronous publish() waits out Fast DDS's shared-memory port health checks (333 ms sleeps
under a lock every send of the process takes) and, after a peer dies, holds for 1 to 2.3 s; with
the profile `fastdds_udp_loopback.xml` (every locator UDPv4 127.0.0.1, so the shared-memory
transport carries nothing and opens no port) none of 230 peer joins stalled a publisher by more
than 50 ms, at the same floor latency (p50 about 1 ms at 500 Hz).
"""

from __future__ import annotations

import os
from pathlib import Path

PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"  # the name Fast DDS 2.x reads
UDP_LOOPBACK_PROFILE = Path(__file__).with_name("fastdds_udp_loopback.xml")


def default_transport(env: dict[str, str] | os._Environ) -> str | None:
    """Set the UDP-loopback profile in `env` when the graph stays on this host and nobody chose
    a profile; returns the profile set, or None when `env` is left as it is.

    Left alone: a profiles file already named (an empty value too: Fast DDS's own default), a
    discovery range other than LOCALHOST (a multi-host rig needs its network interfaces), or
    an RMW other than Fast DDS.
    """
    if PROFILES_ENV in env:
        return None
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST") != "LOCALHOST":
        return None
    if env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return None
    if not UDP_LOOPBACK_PROFILE.is_file():
        return None
    env[PROFILES_ENV] = str(UDP_LOOPBACK_PROFILE)
    return env[PROFILES_ENV]


RECEIVE_BUFFER = 4194304  # bytes: the profile's listenSocketBufferSize


def widen_receive_buffers(nbytes: int = RECEIVE_BUFFER) -> list[int]:
    """Set SO_RCVBUF to `nbytes` (the kernel caps it at net.core.rmem_max) on every UDP socket
    this process has open: the DDS participant's listening sockets. Returns the buffer sizes
    the kernel reports after (it doubles the value it accepts), one per socket.

    Why here and not in the profile: with LOCALHOST rmw_fastrtps replaces the transports by its
    own UDPv4 one, whose sockets keep the system default (212992 bytes: measured with `ss -uam`,
    `listenSocketBufferSize` of fastdds_udp_loopback.xml applies to none of them), about 170 of
    the loop's small datagrams: a receive thread held 35 ms at 1000 frames/s overflows it.
    """
    import socket

    sizes = []
    for name in os.listdir("/proc/self/fd"):
        try:
            if not os.readlink(f"/proc/self/fd/{name}").startswith("socket:"):
                continue
            s = socket.socket(fileno=os.dup(int(name)))
        except OSError:
            continue  # closed meanwhile
        try:
            is_udp = s.getsockopt(socket.SOL_SOCKET, socket.SO_TYPE) == socket.SOCK_DGRAM
            if is_udp and s.getsockopt(socket.SOL_SOCKET, socket.SO_DOMAIN) in (
                socket.AF_INET,
                socket.AF_INET6,
            ):
                if s.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) < 2 * nbytes:
                    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, nbytes)
                sizes.append(s.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))
        except OSError:
            pass
        finally:
            s.close()  # the duplicate only: the participant's socket stays open
    return sizes
