"""Checks before gen-data sends shards to a Ray cluster: reachability, same trial code."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from services.scorer.cluster import (
    ClusterError,
    check_reachable,
    fingerprint_mismatches,
    trial_fingerprint,
)
from tests.helpers import free_ports


def _fake_hand(root: Path, name: str, note: str = "") -> None:
    d = root / name
    d.mkdir(parents=True)
    (d / "hand.urdf").write_text("<robot name='x'/>")
    (d / "spec.yaml").write_text(f"name: {name}\n")
    if note:
        (d / "notes.txt").write_text(note)


def test_a_node_whose_hand_files_differ_is_named_with_the_hand(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(tmp_path / "a"))
    _fake_hand(tmp_path / "a", "twin")
    local = trial_fingerprint(["twin", "parallel"])
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(tmp_path / "b"))
    _fake_hand(tmp_path / "b", "twin", note="one more file")
    node = trial_fingerprint(["twin", "parallel"])
    assert node["code"] == local["code"] and node["hand parallel"] == local["hand parallel"]
    assert node["hand twin"] != local["hand twin"]
    assert fingerprint_mismatches(local, {"10.0.0.7": node, "10.0.0.8": dict(local)}) == [
        "node 10.0.0.7: differs in hand twin"]


def test_a_hand_the_node_lacks_and_a_node_that_failed_are_both_reported(
        tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(tmp_path))
    assert trial_fingerprint(["nosuchhand"])["hand nosuchhand"] == "missing"
    local = {"code": "c1", "pybullet": "3.2.7", "hand dh3": "h"}
    lines = fingerprint_mismatches(local, {
        "b": {"code": "c2", "pybullet": "3.2.6", "hand dh3": "h"},
        "a": "cannot run adavlg's trial code (ModuleNotFoundError: services)"})
    assert lines == ["node a: cannot run adavlg's trial code (ModuleNotFoundError: services)",
                     "node b: differs in code, pybullet"]


def test_an_address_nobody_listens_on_fails_at_once_naming_it() -> None:
    (port,) = free_ports(1)
    with pytest.raises(ClusterError, match=rf"--address 127.0.0.1:{port}: no Ray head"):
        check_reachable(f"127.0.0.1:{port}", timeout_s=2)


def test_a_listening_address_and_the_forms_ray_resolves_itself_pass() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        check_reachable(f"127.0.0.1:{s.getsockname()[1]}")
    for address in ("auto", "ray://head:10001"):
        check_reachable(address)
