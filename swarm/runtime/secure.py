"""A secured swarm: Zenoh user/password authentication and access control generated from the scenario.

Every process has its own user and a random password; the router knows them all (a dictionary
file) and denies by default. What each user may do follows from the swarm's graph:

===========  ===================================================================================
user         may
===========  ===================================================================================
agent-<i>    publish its state, command and stats; read its graph neighbours' states (and query
             them, when it rejoins), its vehicle's telemetry and the live faults; answer queries on
             its own state; declare its liveliness token; ask for the live faults so far (a restart)
gateway      publish every vehicle's telemetry and status and its own stats; read every agent's
             command and the live faults (and ask for them); declare its token and watch the agents'
launcher     read everything of the swarm (the recording); answer ``swarm fault``, publish the live
             faults and answer for them (``swarm run`` itself)
monitor      read everything of the swarm, and nothing else
operator     ask for a fault (``swarm fault``)
===========  ===================================================================================

Zenoh enforces access control in the router, on the messages of its clients: peers reach each other
directly and would bypass it, so every process of a secured swarm is a client of the router and
none listens. A message a client may not send is dropped by the router (the sender is not told);
:mod:`swarm.runtime.denials` turns the router's record of each into an alarm. Every rule is
checked where Zenoh checks it: a publication is a ``put`` the router takes in (``ingress``) and
forwards (``egress``) to each subscriber whose ``declare_subscriber`` it took in; a publisher only
sends once it has been told of a subscriber (``declare_subscriber`` egress to it).
"""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm.graph import Graph
from swarm.wire import (alive_key, command_key, fault_request_key, gateway_stats_key, live_fault_key,
                        state_key, stats_key, status_key, telemetry_key)

OBSERVERS = ("launcher", "monitor", "operator")


def agent_user(agent_id: int) -> str:
    return f"agent-{agent_id}"


def _rule(rule_id: str, messages: list[str], flow: str, keys: list[str]) -> dict[str, Any]:
    return {"id": rule_id, "messages": messages, "flows": [flow], "permission": "allow", "key_exprs": sorted(set(keys))}


def _publishes(user: str, keys: list[str]) -> list[dict[str, Any]]:
    return [_rule(f"{user}-put", ["put"], "ingress", keys)]


def _reads(user: str, keys: list[str]) -> list[dict[str, Any]]:
    return [_rule(f"{user}-sub", ["declare_subscriber"], "ingress", keys), _rule(f"{user}-recv", ["put"], "egress", keys)]


def _answers(user: str, keys: list[str]) -> list[dict[str, Any]]:
    return [_rule(f"{user}-qable", ["declare_queryable", "reply"], "ingress", keys),
            _rule(f"{user}-asked", ["query"], "egress", keys)]


def _asks(user: str, keys: list[str]) -> list[dict[str, Any]]:
    return [_rule(f"{user}-get", ["query"], "ingress", keys), _rule(f"{user}-answered", ["reply"], "egress", keys)]


def _learns_subscribers(user: str, swarm: str) -> list[dict[str, Any]]:
    """That someone subscribes, which its publishers need to know (the keys are the scenario's anyway)."""
    return [_rule(f"{user}-matching", ["declare_subscriber"], "egress", [f"swarm/{swarm}/**"])]


def access_rules(swarm: str, graph: Graph) -> dict[str, list[dict[str, Any]]]:
    """Each user's rules (Zenoh ``access_control`` rules, all ``allow``) for the swarm on ``graph``."""
    everything = [f"swarm/{swarm}/**"]
    users: dict[str, list[dict[str, Any]]] = {}
    for i in graph.agent_ids:
        user = agent_user(i)
        neighbours = [state_key(swarm, j) for j in graph.neighbours(i)]
        users[user] = [*_publishes(user, [state_key(swarm, i), command_key(swarm, i), stats_key(swarm, i)]),
                       *_reads(user, [*neighbours, telemetry_key(swarm, i), live_fault_key(swarm)]),
                       *_answers(user, [state_key(swarm, i)]),
                       *_asks(user, [*neighbours, live_fault_key(swarm)]),
                       _rule(f"{user}-token", ["liveliness_token"], "ingress", [alive_key(swarm, "agent", i)]),
                       *_learns_subscribers(user, swarm)]
    agents_alive = [alive_key(swarm, "agent", "*")]
    users["gateway"] = [
        *_publishes("gateway", [*(k for i in graph.agent_ids for k in (telemetry_key(swarm, i), status_key(swarm, i))),
                                gateway_stats_key(swarm)]),
        *_reads("gateway", [command_key(swarm, "*"), live_fault_key(swarm)]),
        *_asks("gateway", [live_fault_key(swarm)]),
        _rule("gateway-token", ["liveliness_token"], "ingress", [alive_key(swarm, "gateway", 0)]),
        _rule("gateway-watch", ["declare_liveliness_subscriber", "liveliness_query"], "ingress", agents_alive),
        _rule("gateway-tokens", ["liveliness_token"], "egress", agents_alive),
        *_learns_subscribers("gateway", swarm)]
    users["launcher"] = [*_reads("launcher", everything),
                         *_answers("launcher", [fault_request_key(swarm), live_fault_key(swarm)]),
                         *_publishes("launcher", [live_fault_key(swarm)]), *_learns_subscribers("launcher", swarm)]
    users["monitor"] = _reads("monitor", everything)
    users["operator"] = _asks("operator", [fault_request_key(swarm)])
    return users


def access_control(swarm: str, graph: Graph) -> dict[str, Any]:
    """The router's ``access_control`` section: deny by default, each user its rules."""
    users = access_rules(swarm, graph)
    return {"enabled": True, "default_permission": "deny",
            "rules": [rule for rules in users.values() for rule in rules],
            "subjects": [{"id": f"subject-{user}", "usernames": [user]} for user in users],
            "policies": [{"id": f"policy-{user}", "subjects": [f"subject-{user}"], "rules": [r["id"] for r in rules]}
                         for user, rules in users.items()]}


def _write_private(path: Path, text: str) -> None:
    """Write ``text`` to a new file only its owner can read."""
    path.unlink(missing_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)


@dataclass(frozen=True)
class SecureFiles:
    """The files of a secured swarm in ``folder``: the router's config and each user's session config."""

    folder: Path

    @property
    def router(self) -> Path:
        return self.folder / "router.json5"

    def of(self, user: str) -> Path:
        """The session config of ``user`` (its credentials: readable by its owner only)."""
        return self.folder / f"{user}.json5"


def write_secure_files(folder: Path, swarm: str, graph: Graph, router: str) -> SecureFiles:
    """Generate fresh passwords and write the router's config (authentication and access control)
    and one client config per user (``router`` is the endpoint the router listens on and the clients
    connect to). Returns where they are."""
    folder.mkdir(parents=True, exist_ok=True)
    files = SecureFiles(folder)
    users = [*(agent_user(i) for i in graph.agent_ids), "gateway", *OBSERVERS]
    passwords = {user: secrets.token_urlsafe(24) for user in users}
    dictionary = folder / "users.txt"
    _write_private(dictionary, "".join(f"{user}:{password}\n" for user, password in passwords.items()))
    router_config = {"mode": "router", "listen": {"endpoints": [router]}, "scouting": {"multicast": {"enabled": False}},
                     "transport": {"auth": {"usrpwd": {"dictionary_file": str(dictionary.resolve())}}},
                     "access_control": access_control(swarm, graph)}
    _write_private(files.router, json.dumps(router_config, indent=1) + "\n")
    for user, password in passwords.items():
        client = {"mode": "client", "connect": {"endpoints": [router]}, "scouting": {"multicast": {"enabled": False}},
                  "transport": {"auth": {"usrpwd": {"user": user, "password": password}}}}
        _write_private(files.of(user), json.dumps(client, indent=1) + "\n")
    return files
