"""SITL autopilots for ``vehicles.backend = "ardupilot-sitl"`` / ``"px4-sitl"``: one instance per vehicle.

Each instance gets its own working directory under the run directory (``sitl/vehicle_<id>``: the
firmware writes its eeprom, parameters and logs there), system id = the agent id, its home at the
agent's ``x0`` in the swarm frame (:mod:`swarm.frames`) and its MAVLink port on loopback:

- ArduCopter SITL, instance I: ``tcp:127.0.0.1:5760+10I`` (SERIAL0). Started from its own bash shell
  (a bare background start has been seen to die at the first TCP connection), with the firmware's
  ``copter.parm`` beside the binary and our own defaults after it: ``AHRS_EKF_TYPE 10`` (the
  simulator's own state as the estimate: ready about 2.5 s after connect instead of ~40 s for the EKF
  to converge on the simulated GPS) and ``ARMING_CHECK 0``, then ``vehicles.params``.
- PX4 SITL with its built-in SIH simulator, instance I = id - 1 (PX4's startup script sets the system
  id to I + 1 after any parameter given to it): ``udpin:127.0.0.1:14540+I`` (PX4 sends its offboard
  link there from port 14580+I). ``vehicles.params`` become ``PX4_PARAM_<NAME>`` at boot.
  The ``px4-*`` module commands PX4's startup script runs must be links to the ``px4`` binary: the
  instance directory gets its own ``bin/`` of links to the given binary (the binary is not copied).

ArduPilot's instance numbers start at the lowest block whose ports are all free.
"""

from __future__ import annotations

import os
import shutil
import socket
from dataclasses import dataclass, field
from pathlib import Path

from swarm.assembly import agents_in_order
from swarm.frames import geo_of
from swarm.scenario import Scenario

ARDUCOPTER_ENV, PX4_ENV = "ARDUCOPTER", "PX4_SITL"
ARDUPILOT_DEFAULTS = {"AHRS_EKF_TYPE": 10.0, "ARMING_CHECK": 0.0}
PX4_MODEL = "sihsim_quadx"
HOW_TO_GET = {
    ARDUCOPTER_ENV: "build ArduCopter SITL as ArduPilot documents it (./waf configure --board sitl && ./waf copter; "
                    "https://ardupilot.org/dev/docs/setting-up-sitl-on-linux.html) and set ARDUCOPTER to "
                    "build/sitl/bin/arducopter, with Tools/autotest/default_params/copter.parm copied beside it",
    PX4_ENV: "build PX4 SITL as PX4 documents it (make px4_sitl_default; https://docs.px4.io/main/en/sim_sih/) and "
             "set PX4_SITL to the folder that holds bin/px4 and etc/ (build/px4_sitl_default)",
}


class SitlError(RuntimeError):
    """A SITL autopilot cannot be found or started; the message says how to get one."""


@dataclass(frozen=True)
class SitlInstance:
    """One SITL process to start: its command, working directory and environment, and the link to it."""

    name: str
    argv: list[str]
    cwd: Path
    link: str
    env: dict[str, str] = field(default_factory=dict)


def sitl_binary(variable: str, given: str | None) -> Path:
    """The SITL of ``vehicles.binary`` or else of the environment variable ``variable``.

    Raises
    ------
    SitlError
        Neither names an existing file or folder; says how to get one.
    """
    text = given or os.environ.get(variable)
    if not text:
        raise SitlError(f"no SITL: set vehicles.binary or {variable}. To get one, {HOW_TO_GET[variable]}")
    path = Path(text).expanduser()
    if not path.exists():
        raise SitlError(f"{variable} / vehicles.binary = {text}: no such file. To get one, {HOW_TO_GET[variable]}")
    return path.resolve()


def _ports_free(tcp: list[int], udp: list[int]) -> bool:
    for kind, ports in ((socket.SOCK_STREAM, tcp), (socket.SOCK_DGRAM, udp)):
        for port in ports:
            with socket.socket(socket.AF_INET, kind) as sock:
                try:
                    sock.bind(("127.0.0.1", port))
                except OSError:
                    return False
    return True


def _first_free_block(count: int, ports_of, highest: int) -> int:
    """The lowest instance number I such that instances I .. I + count - 1 have every port free."""
    for base in range(highest - count + 2):
        if all(_ports_free(*ports_of(i)) for i in range(base, base + count)):
            return base
    raise SitlError(f"no block of {count} SITL instances with free ports on 127.0.0.1 (instances 0-{highest})")


def _homes(s: Scenario) -> list[str]:
    """``lat,lon,alt,heading`` of each agent's x0 in the swarm frame, in id order."""
    origin = s.vehicles.origin.point()
    out = []
    for a in agents_in_order(s):
        home = geo_of(origin, [*a.x0, 0.0])
        out.append(f"{home.lat:.8f},{home.lon:.8f},{home.alt:.2f},0")
    return out


def ardupilot_instances(s: Scenario, run_dir: Path) -> list[SitlInstance]:
    """One ArduCopter SITL per vehicle of the scenario (binary from vehicles.binary or ARDUCOPTER)."""
    binary = sitl_binary(ARDUCOPTER_ENV, s.vehicles.binary)
    defaults = binary.parent / "copter.parm"
    if not defaults.exists():
        raise SitlError(f"{defaults}: ArduCopter SITL needs its copter.parm (Tools/autotest/default_params) beside the "
                        f"binary")
    agents = agents_in_order(s)
    base = _first_free_block(len(agents), lambda i: ([5760 + 10 * i, 5762 + 10 * i, 5763 + 10 * i],
                                                      [5501 + 10 * i]), 200)
    out = []
    for k, (a, home) in enumerate(zip(agents, _homes(s))):
        cwd = run_dir / "sitl" / f"vehicle_{a.id}"
        cwd.mkdir(parents=True, exist_ok=True)
        params = cwd / "swarm.parm"
        params.write_text("".join(f"{name} {value:g}\n" for name, value in {**ARDUPILOT_DEFAULTS, **s.vehicles.params}.items()))
        instance = base + k
        command = (f"cd '{cwd}' && exec '{binary}' --model + --speedup 1 --defaults '{defaults}','{params}' "
                   f"-I{instance} --sysid {a.id} --home {home}")
        out.append(SitlInstance(f"sitl {a.id}", ["bash", "-c", command], cwd, f"tcp:127.0.0.1:{5760 + 10 * instance}"))
    return out


def _px4_bin(root: Path, cwd: Path) -> Path:
    """``cwd/bin``: a link to the px4 binary under ``root`` and one ``px4-<module>`` link to it for every
    module command beside it (how PX4's build lays them out); returns the px4 link."""
    real = root / "bin" / "px4" if root.is_dir() else root
    if not real.is_file():
        raise SitlError(f"{real}: no px4 binary (PX4_SITL names the folder with bin/px4 and etc/). To get one, "
                        f"{HOW_TO_GET[PX4_ENV]}")
    bindir = cwd / "bin"
    if bindir.exists():
        shutil.rmtree(bindir)
    bindir.mkdir(parents=True)
    (bindir / "px4").symlink_to(real)
    for entry in real.parent.iterdir():
        if entry.name.startswith("px4-"):
            (bindir / entry.name).symlink_to(entry if entry.suffix == ".sh" else Path("px4"))
    return bindir / "px4"


def px4_instances(s: Scenario, run_dir: Path) -> list[SitlInstance]:
    """One PX4 SITL (SIH) per vehicle of the scenario (folder from vehicles.binary or PX4_SITL)."""
    root = sitl_binary(PX4_ENV, s.vehicles.binary)
    etc = (root if root.is_dir() else root.parent.parent) / "etc"
    if not (etc / "init.d-posix" / "rcS").exists():
        raise SitlError(f"{etc}: no PX4 ROMFS (etc/init.d-posix/rcS) beside bin/px4")
    out = []
    for a, home in zip(agents_in_order(s), _homes(s)):
        instance = a.id - 1
        if not _ports_free([], [14540 + instance, 14580 + instance, 18570 + instance, 19450 + instance]):
            raise SitlError(f"PX4 SITL instance {instance} (vehicle {a.id}): its UDP ports 14540+{instance} / "
                            f"14580+{instance} are taken on 127.0.0.1 (another PX4 SITL running?)")
        cwd = run_dir / "sitl" / f"vehicle_{a.id}"
        cwd.mkdir(parents=True, exist_ok=True)
        px4 = _px4_bin(root, cwd)
        lat, lon, alt, _ = home.split(",")
        env = {"PX4_SIM_MODEL": PX4_MODEL, "PX4_HOME_LAT": lat, "PX4_HOME_LON": lon, "PX4_HOME_ALT": alt,
               **{f"PX4_PARAM_{name}": f"{value:g}" for name, value in s.vehicles.params.items()}}
        out.append(SitlInstance(f"sitl {a.id}", [str(px4), "-d", "-i", str(instance), "-w", str(cwd), str(etc)], cwd,
                                f"udpin:127.0.0.1:{14540 + instance}", env))
    return out


def sitl_instances(s: Scenario, run_dir: Path) -> list[SitlInstance]:
    """The SITL instances of the scenario's backend (none for the other backends)."""
    if s.vehicles.backend == "ardupilot-sitl":
        return ardupilot_instances(s, run_dir)
    if s.vehicles.backend == "px4-sitl":
        return px4_instances(s, run_dir)
    return []
