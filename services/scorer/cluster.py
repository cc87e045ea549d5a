"""Checks before `scorer gen-data` hands its shards to a Ray cluster (``--address``).

A trial is a pure function of its arguments and of the code and hand files that run it. A
node at another commit, or without a user hand the driver has, would write shards that look
like the others and are not: every node must hold the same ``trial_fingerprint`` before a
shard is sent. Ray retries an address that does not answer for about two minutes, and its
token authentication (on by default for ``ray start`` since Ray 2.5x) fails with a long
traceback; both become one line naming ``--address``.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import socket
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
CODE_PACKAGES = ("services", "sim_harness")  # everything a trial imports from this project
CONNECT_TIMEOUT_S = 5.0
FINGERPRINT_TIMEOUT_S = 120.0


class ClusterError(RuntimeError):
    """The cluster at ``--address`` cannot run these trials as this machine would."""


def _tree_sha256(root: Path, files: Sequence[Path]) -> str:
    h = hashlib.sha256()
    for path in sorted(files):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def trial_fingerprint(hands: Sequence[str]) -> dict[str, str]:
    """What decides a trial on this machine: the project's source files, each hand's
    directory (URDF, spec, tables, meshes) and the simulator's version."""
    from services.hands.registry import hand_dir

    code = [p for pkg in CODE_PACKAGES for p in (ROOT / pkg).rglob("*")
            if p.is_file() and "__pycache__" not in p.parts]
    fingerprint = {"code": _tree_sha256(ROOT, code),
                   "pybullet": importlib.metadata.version("pybullet")}
    for hand in hands:
        try:
            d = hand_dir(hand)
        except KeyError:
            fingerprint[f"hand {hand}"] = "missing"
            continue
        fingerprint[f"hand {hand}"] = _tree_sha256(d, [p for p in d.rglob("*") if p.is_file()])
    return fingerprint


def fingerprint_mismatches(local: dict[str, str],
                           nodes: dict[str, dict[str, str] | str]) -> list[str]:
    """One line per node that differs from ``local``: the entries that differ, or the error
    the node gave instead of a fingerprint (a string)."""
    lines = []
    for node, fp in sorted(nodes.items()):
        if isinstance(fp, str):
            lines.append(f"node {node}: {fp}")
            continue
        differ = [k for k in local if fp.get(k) != local[k]]
        if differ:
            lines.append(f"node {node}: differs in {', '.join(differ)}")
    return lines


def check_reachable(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """A ``host:port`` address accepts TCP connections within ``timeout_s``, or ClusterError.
    Other forms Ray takes (``auto``, ``ray://…``) are left to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or "/" in address or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ClusterError(f"--address {address}: no Ray head answers there ({exc})") from exc


def connect(address: str) -> None:
    """``ray.init`` on a running cluster, its failures as one-line ClusterErrors."""
    import ray

    check_reachable(address)
    try:
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True)
    except ConnectionError as exc:
        cause: BaseException = exc
        while cause.__cause__ is not None:
            cause = cause.__cause__
        text = str(cause)
        if ("InvalidAuthToken" in text or "AuthenticationError" in text) \
                and os.environ.get("RAY_AUTH_MODE") != "token":
            raise ClusterError(
                f"--address {address}: the cluster asks for token authentication; set "
                "RAY_AUTH_MODE=token and give its token (RAY_AUTH_TOKEN, RAY_AUTH_TOKEN_PATH "
                "or ~/.ray/auth_token)") from exc
        lines = [line.strip() for line in text.splitlines() if line.strip()]
        reason = lines[-1][:300] if lines else type(cause).__name__
        raise ClusterError(f"--address {address}: cannot join the Ray cluster ({reason})") from exc


def check_nodes(hands: Sequence[str]) -> int:
    """Every alive node with CPUs holds this machine's ``trial_fingerprint``; returns how
    many nodes were checked, or raises ClusterError listing the ones that do not."""
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    local = trial_fingerprint(hands)
    remote = ray.remote(num_cpus=0)(trial_fingerprint)
    nodes = [n for n in ray.nodes() if n.get("Alive") and n.get("Resources", {}).get("CPU")]
    if not nodes:
        raise ClusterError("the cluster has no alive node with CPUs")
    refs: dict[str, Any] = {
        n["NodeManagerAddress"] + f" ({n['NodeID'][:8]})": remote.options(
            scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False),
        ).remote(list(hands)) for n in nodes}
    found: dict[str, dict[str, str] | str] = {}
    for node, ref in refs.items():
        try:
            found[node] = ray.get(ref, timeout=FINGERPRINT_TIMEOUT_S)
        except Exception as exc:  # any failure on the node is its answer
            found[node] = f"cannot run adavlg's trial code ({str(exc).splitlines()[0]})"
    bad = fingerprint_mismatches(local, found)
    if bad:
        raise ClusterError("nodes that would not run these trials as this machine does "
                           "(install this commit of adavlg and the same hands on every "
                           "node): " + "; ".join(bad))
    return len(nodes)
