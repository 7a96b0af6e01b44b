"""Hosts in network namespaces on one bridge, and the network faults the kernel can make between them.

A hub namespace holds a bridge; each host is a namespace with one veth to it (address
``10.214.0.<k>``, k = 1, 2, ... in the order given). Everything that crosses from one host to
another crosses the bridge, where nftables drops a share of it (:meth:`Lab.loss`) or all of one
host's traffic (:meth:`Lab.blackout`), and where ``iptables -j NFQUEUE`` hands one host's packets to
a user-space queue that holds each for a fixed delay (:meth:`Lab.delay`: this kernel has no netem).
Every namespace, table and queue goes with :meth:`Lab.close`.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

DELAYER = Path(__file__).with_name("nfqueue_delay.py")


class LabUnavailable(RuntimeError):
    """Namespaces or the kernel's filters cannot be had here; the message says why."""


def _run(*argv: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), input=stdin, capture_output=True, text=True, timeout=20)


def lab_problem() -> str | None:
    """Why a :class:`Lab` cannot be made here, or None."""
    if os.geteuid() != 0:
        return "needs root to create network namespaces"
    missing = [tool for tool in ("ip", "nft") if shutil.which(tool) is None]
    return f"needs {' and '.join(missing)} (iproute2, nftables)" if missing else None


def delay_problem() -> str | None:
    """Why :meth:`Lab.delay` cannot work here, or None."""
    if shutil.which("iptables") is None:
        return "needs iptables (its NFQUEUE target)"
    if importlib.util.find_spec("netfilterqueue") is None:
        return "needs the NetfilterQueue package (pip install -e '.[netns]', with libnetfilter-queue-dev)"
    return None


class Lab:
    """Hosts ``names`` on one bridge. Raises :class:`LabUnavailable` when they cannot be made."""

    def __init__(self, names: list[str]):
        problem = lab_problem()
        if problem is not None:
            raise LabUnavailable(problem)
        tag = str(os.getpid())[-5:]
        self.hub = f"zlh{tag}"
        self.hosts = {name: f"zl{k}h{tag}" for k, name in enumerate(names, 1)}
        self.ports = {name: f"p{k}" for k, name in enumerate(names, 1)}
        self.addresses = {name: f"10.214.0.{k}" for k, name in enumerate(names, 1)}
        self.delayers: list[subprocess.Popen] = []
        self.made: list[str] = []
        try:
            self._ip("netns", "add", self.hub)
            self.made.append(self.hub)
            self._ip("-n", self.hub, "link", "add", "br0", "type", "bridge")
            self._ip("-n", self.hub, "link", "set", "br0", "up")
            for name, ns in self.hosts.items():
                self._ip("netns", "add", ns)
                self.made.append(ns)
                port = self.ports[name]
                self._ip("link", "add", "eth0", "netns", ns, "type", "veth", "peer", "name", port, "netns", self.hub)
                self._ip("-n", self.hub, "link", "set", port, "master", "br0")
                self._ip("-n", self.hub, "link", "set", port, "up")
                self._ip("-n", ns, "addr", "add", f"{self.addresses[name]}/24", "dev", "eth0")
                self._ip("-n", ns, "link", "set", "eth0", "up")
                self._ip("-n", ns, "link", "set", "lo", "up")
        except LabUnavailable:
            self.close()
            raise

    def _ip(self, *argv: str) -> None:
        done = _run("ip", *argv)
        if done.returncode != 0:
            raise LabUnavailable(f"ip {' '.join(argv)}: {done.stderr.strip()}")

    def _nft(self, script: str) -> None:
        done = _run("ip", "netns", "exec", self.hub, "nft", "-f", "-", stdin=script)
        if done.returncode != 0:
            raise LabUnavailable(f"nft: {done.stderr.strip()}")

    def prefix(self, name: str) -> tuple[str, ...]:
        """The command prefix that runs a program on host ``name``."""
        return ("ip", "netns", "exec", self.hosts[name])

    def loss(self, percent: int, name: str | None = None) -> None:
        """Drop ``percent`` % of the IP packets to and from host ``name`` (None: of every packet that
        crosses the bridge), each drawn on its own (ARP spared)."""
        ports = [self.ports[name]] if name is not None else []
        matches = [f'iifname "{p}" ' for p in ports] + [f'oifname "{p}" ' for p in ports] or [""]
        rules = "".join(f"  meta protocol ip {m}numgen random mod 100 < {percent} counter drop\n" for m in matches)
        self._nft("table bridge loss {\n chain through {\n  type filter hook forward priority 0; policy accept;\n"
                  f"{rules} }}\n}}\n")

    def blackout(self, name: str) -> None:
        """Drop, silently, everything to and from host ``name`` until :meth:`restore`."""
        port = self.ports[name]
        self._nft(f"table bridge blackout_{port} {{\n chain through {{\n  type filter hook forward priority -10; "
                  f"policy accept;\n  iifname \"{port}\" counter drop\n  oifname \"{port}\" counter drop\n }}\n}}\n")

    def restore(self, name: str) -> int:
        """End the blackout of host ``name``; how many packets it dropped."""
        table = f"blackout_{self.ports[name]}"
        dropped = self.dropped().get(table, 0)
        done = _run("ip", "netns", "exec", self.hub, "nft", "delete", "table", "bridge", table)
        if done.returncode != 0:
            raise LabUnavailable(f"nft delete: {done.stderr.strip()}")
        return dropped

    def dropped(self) -> dict[str, int]:
        """Packets dropped so far by each rule table (``loss``, ``blackout_<port>``)."""
        listing = _run("ip", "netns", "exec", self.hub, "nft", "list", "ruleset").stdout
        out: dict[str, int] = {}
        table = ""
        for line in listing.splitlines():
            words = line.split()
            if words[:2] == ["table", "bridge"]:
                table = words[2]
            elif "packets" in words:
                out[table] = out.get(table, 0) + int(words[words.index("packets") + 1])
        return out

    def delay(self, name: str, delay_ms: float, to: list[str], queue: int = 0) -> None:
        """Hold every packet host ``name`` sends to the hosts ``to`` for ``delay_ms`` before the bridge
        forwards it."""
        problem = delay_problem()
        if problem is not None:
            raise LabUnavailable(problem)
        delayer = subprocess.Popen([*("ip", "netns", "exec", self.hub), sys.executable, str(DELAYER), str(queue),
                                    str(delay_ms)], stdout=subprocess.PIPE, text=True)
        self.delayers.append(delayer)
        if delayer.stdout is None or delayer.stdout.readline().strip() != "ready":
            raise LabUnavailable("the NFQUEUE delayer did not start")
        for other in to:
            done = _run("ip", "netns", "exec", self.hub, "iptables", "-A", "FORWARD", "-m", "physdev", "--physdev-in",
                        self.ports[name], "-d", self.addresses[other], "-j", "NFQUEUE", "--queue-num", str(queue),
                        "--queue-bypass")
            if done.returncode != 0:
                raise LabUnavailable(f"iptables NFQUEUE: {done.stderr.strip()}")

    def stop_delays(self) -> list[int]:
        """End every delay; how many packets each held."""
        held = []
        for delayer in self.delayers:
            delayer.terminate()
            try:
                out, _ = delayer.communicate(timeout=5)
            except subprocess.TimeoutExpired:
                delayer.kill()
                out, _ = delayer.communicate()
            held.append(int(out.split()[-1]) if out.strip().startswith("held") else 0)
        self.delayers.clear()
        return held

    def close(self) -> None:
        self.stop_delays()
        for ns in reversed(self.made):  # a namespace takes its links, tables and rules with it
            _run("ip", "netns", "del", ns)
        self.made.clear()
        time.sleep(0.1)
