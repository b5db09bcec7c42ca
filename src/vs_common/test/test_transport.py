"""The process's UDP sockets widened (the DDS participant's listening sockets)."""

import socket

from vs_common.transport import widen_receive_buffers


def rmem_max() -> int:
    with open("/proc/sys/net/core/rmem_max") as f:
        return int(f.read())


def test_every_udp_socket_of_the_process_gets_the_buffer_and_others_are_left_alone():
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tcp = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        udp.bind(("127.0.0.1", 0))
        tcp_before = tcp.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        want = 1 << 20
        sizes = widen_receive_buffers(want)
        # the kernel doubles what it accepts, capped at net.core.rmem_max
        expected = 2 * min(want, rmem_max())
        assert udp.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) == expected
        assert expected in sizes
        assert tcp.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) == tcp_before
        udp.sendto(b"still open", udp.getsockname())  # the socket itself was not closed
        assert udp.recv(64) == b"still open"
    finally:
        udp.close()
        tcp.close()
