"""Loopback ports for a run's processes, chosen where the kernel never hands out ephemeral ports.

The launcher picks the ports first and the processes bind them later. A port taken from the
kernel's ephemeral range (what binding port 0 gives) can meanwhile go to any socket that binds
port 0 or connects - the gateway's 64 vehicle sockets, a Zenoh session - and the plant's bind then
fails. Below that range the kernel assigns nothing by itself, so a port free when chosen stays free
unless a program asks for that very number.
"""

from __future__ import annotations

import random
import socket
from pathlib import Path

EPHEMERAL_RANGE = Path("/proc/sys/net/ipv4/ip_local_port_range")
DEFAULT_EPHEMERAL_LOW = 32768  # Linux's default, when the range cannot be read
LOWEST = 10000  # clear of the well-known and most registered service ports


def ephemeral_low() -> int:
    """The lowest port of the kernel's ephemeral range (Linux: ip_local_port_range)."""
    try:
        return int(EPHEMERAL_RANGE.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return DEFAULT_EPHEMERAL_LOW


def free_ports(kind: int, count: int) -> list[int]:
    """``count`` distinct ports free on 127.0.0.1 for ``kind`` (SOCK_STREAM or SOCK_DGRAM), below
    the ephemeral range (random order); from the kernel (port 0) when that range starts too low.

    Each candidate is bound to check it, and all stay bound until every port is chosen.
    """
    low = ephemeral_low()
    candidates = list(range(LOWEST, low)) if low - LOWEST >= 4 * count else []
    random.shuffle(candidates)
    socks: list[socket.socket] = []
    try:
        for port in candidates:
            if len(socks) == count:
                break
            sock = socket.socket(socket.AF_INET, kind)
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:
                sock.close()
                continue
            socks.append(sock)
        while len(socks) < count:  # no room below the ephemeral range
            sock = socket.socket(socket.AF_INET, kind)
            sock.bind(("127.0.0.1", 0))
            socks.append(sock)
        return [int(s.getsockname()[1]) for s in socks]
    finally:
        for s in socks:
            s.close()


def free_port(kind: int) -> int:
    """One free port on 127.0.0.1 (see :func:`free_ports`)."""
    return free_ports(kind, 1)[0]
