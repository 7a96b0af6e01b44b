"""An agent's persisted state: the adaptive parameters and reference state a restarted agent resumes from.

``DIR/agent_<id>.state`` is a msgpack map written atomically (a temporary file in the same folder,
then ``os.replace``), so a reader sees the previous state or the new one, never half of one:

    {"format": FORMAT, "version": VERSION, "swarm": str, "agent": int, "scenario": sha256 of the
     validated scenario's JSON, "k": tick, "theta": float64 bytes (m * q), "z": float64 bytes (n)}

A file that is not such a map, is another swarm's, another agent's or another scenario's, or has
parameters of another shape or that are not finite is refused with a :class:`StateFileError` that
says which, and the agent starts fresh.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import msgpack
import numpy as np

from swarm.scenario import Scenario

FORMAT = "zenoh-swarm agent state"
VERSION = 1


class StateFileError(ValueError):
    """A state file that cannot be resumed from."""


@dataclass(frozen=True)
class AgentState:
    """What an agent resumes from.

    Attributes
    ----------
    k : int
        Tick of the state.
    theta : ndarray, shape (m, q)
        The adaptive parameters at the start of tick k + 1.
    z : ndarray, shape (n,)
        The reference state at the start of tick k + 1 (m).
    """

    k: int
    theta: np.ndarray
    z: np.ndarray


def scenario_digest(scenario: Scenario) -> str:
    """sha256 of the validated scenario (every override applied), as hex."""
    return hashlib.sha256(scenario.model_dump_json().encode()).hexdigest()


def state_path(folder: Path, agent: int) -> Path:
    return folder / f"agent_{agent}.state"


def save_state(path: Path, swarm: str, agent: int, digest: str, state: AgentState) -> None:
    """Write ``state`` to ``path`` atomically."""
    payload = msgpack.packb({"format": FORMAT, "version": VERSION, "swarm": swarm, "agent": agent, "scenario": digest,
                             "k": int(state.k), "theta": np.asarray(state.theta, dtype="<f8").tobytes(),
                             "z": np.asarray(state.z, dtype="<f8").tobytes()}, use_bin_type=True)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_bytes(payload)
    os.replace(temporary, path)


def load_state(path: Path, swarm: str, agent: int, digest: str, theta_shape: tuple[int, int], n: int) -> AgentState:
    """The state in ``path`` for agent ``agent`` of ``swarm`` flying the scenario of ``digest``.

    Raises
    ------
    StateFileError
        The file cannot be read or is not one this agent may resume from; the message says why.
    """
    try:
        entry = msgpack.unpackb(path.read_bytes(), raw=False)
    except OSError as err:
        raise StateFileError(f"{path}: cannot be read ({err.strerror})") from None
    except ValueError:  # msgpack's errors
        raise StateFileError(f"{path}: not msgpack (corrupt)") from None
    if not isinstance(entry, dict) or entry.get("format") != FORMAT or entry.get("version") != VERSION:
        raise StateFileError(f"{path}: not a version {VERSION} agent state file")
    for key, expected, what in (("swarm", swarm, "swarm"), ("agent", agent, "agent"),
                                ("scenario", digest, "scenario (another version of it, or other overrides)")):
        if entry.get(key) != expected:
            raise StateFileError(f"{path}: the state of another {what}: {key} {entry.get(key)!r}, not {expected!r}")
    k, theta, z = entry.get("k"), entry.get("theta"), entry.get("z")
    size = theta_shape[0] * theta_shape[1]
    if type(k) is not int or k < 0 or not isinstance(theta, bytes) or len(theta) != 8 * size or \
            not isinstance(z, bytes) or len(z) != 8 * n:
        raise StateFileError(f"{path}: its tick, parameters or reference state have the wrong type or size")
    theta_array = np.frombuffer(theta, dtype="<f8").reshape(theta_shape).copy()
    z_array = np.frombuffer(z, dtype="<f8").copy()
    if not (np.isfinite(theta_array).all() and np.isfinite(z_array).all()):
        raise StateFileError(f"{path}: its parameters or reference state are not finite")
    return AgentState(k, theta_array, z_array)
