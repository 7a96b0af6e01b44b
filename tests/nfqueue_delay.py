"""``nfqueue_delay.py QUEUE DELAY_MS``: hold every packet of NFQUEUE ``QUEUE`` for ``DELAY_MS``, then
accept it, until SIGTERM (then every held packet is accepted). One thread: the queue's socket and a
heap of deadlines in one select loop. Prints ``ready`` once bound, and ``held N`` (packets) at the end."""

import heapq
import itertools
import select
import signal
import socket
import sys
import time

from netfilterqueue import NetfilterQueue


def main() -> None:
    queue, delay = int(sys.argv[1]), float(sys.argv[2]) / 1e3
    held: list = []
    order = itertools.count()
    stop: list[bool] = []
    count: list[int] = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))

    def on_packet(packet) -> None:
        count.append(1)
        heapq.heappush(held, (time.monotonic() + delay, next(order), packet))

    nfq = NetfilterQueue()
    nfq.bind(queue, on_packet, max_len=20000)
    sock = socket.fromfd(nfq.get_fd(), socket.AF_UNIX, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    print("ready", flush=True)
    try:
        while not stop:
            now = time.monotonic()
            while held and held[0][0] <= now:
                heapq.heappop(held)[2].accept()
            wait = max(0.0, min(held[0][0] - now, 0.05)) if held else 0.05
            if select.select([sock], [], [], wait)[0]:
                nfq.run(block=False)
    finally:
        for _, _, packet in held:
            packet.accept()
        nfq.unbind()
        print(f"held {len(count)}", flush=True)


if __name__ == "__main__":
    main()
