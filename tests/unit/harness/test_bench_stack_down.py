"""A gateway (or a backend it needs) that is down stops a benchmark with its error: it is
no trial, so it must not be recorded as a ``no_candidate`` failure that a resumed run would
reuse. A request the gateway refuses stays a failed trial, as before."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from adavlg.client import AdavlgError, GatewayUnreachableError
from sim_harness import calibrate, loop

DOWN = [GatewayUnreachableError("UNAVAILABLE", "gateway gRPC 127.0.0.1:1 unreachable: refused"),
        AdavlgError("UNAVAILABLE", "perception unavailable", "r1"),
        AdavlgError(503, "backends not serving: mapper", "r2")]


class _Client:
    def __init__(self, exc: AdavlgError) -> None:
        self.exc = exc

    def get_hand(self, name: str) -> dict[str, Any]:
        return {"name": name, "grasp_types": [{"name": "Large_Diameter"}]}

    def plan(self, *args: object, **kwargs: object) -> None:
        raise self.exc


@pytest.fixture(autouse=True)
def _no_physics(monkeypatch: pytest.MonkeyPatch) -> None:
    class _World:
        client_id = 0

        def close(self) -> None:
            pass

    class _Scene:
        cameras = ()

    for module in (loop, calibrate):
        monkeypatch.setattr(module.HandAsset, "from_api", classmethod(
            lambda cls, info: cls(info["name"], "<robot/>", [])))
        monkeypatch.setattr(module, "generate_scene", lambda *a, **k: _Scene())
        monkeypatch.setattr(module, "load_scene_world", lambda scene: _World())
        monkeypatch.setattr(module, "render", lambda *a: None)
    monkeypatch.setattr(loop, "run_trial",
                        lambda client, asset, scene, **kw: client.plan())


@pytest.mark.parametrize("exc", DOWN, ids=["unreachable", "grpc-unavailable", "http-503"])
def test_clutter_bench_raises_when_the_stack_is_down_and_records_nothing(
        exc: AdavlgError, tmp_path: Path) -> None:
    # Used to write one "no_candidate" trial per scene (success 0%) and reuse them on resume.
    records = tmp_path / "trials.jsonl"
    with pytest.raises(AdavlgError) as err:
        loop.run_clutter_bench(_Client(exc), "parallel", "validation", "loose", 3, 0,
                               records_path=records)
    assert err.value is exc
    assert not records.exists()


def test_clutter_bench_still_records_a_refused_plan_as_a_failed_trial(tmp_path: Path) -> None:
    records = tmp_path / "trials.jsonl"
    refused = AdavlgError("INVALID_ARGUMENT", "views[0].depth: required", "r3")
    _, recs = loop.run_clutter_bench(_Client(refused), "parallel", "validation", "loose",
                                     2, 0, records_path=records)
    assert [r.outcome for r in recs] == ["no_candidate", "no_candidate"]
    assert [json.loads(line)["request_id"] for line in records.read_text().splitlines()] == [
        "r3", "r3"]


@pytest.mark.parametrize("exc", DOWN, ids=["unreachable", "grpc-unavailable", "http-503"])
def test_type_prior_calibration_raises_when_the_stack_is_down(exc: AdavlgError) -> None:
    # Used to skip every type and return all-zero counts (every prior 0.5).
    with pytest.raises(AdavlgError) as err:
        calibrate.calibrate_hand(_Client(exc), "parallel", scenes=2, seed=0)
    assert err.value is exc


def test_type_prior_calibration_still_skips_a_refused_plan() -> None:
    refused = AdavlgError("INVALID_ARGUMENT", "grasp_types: unknown", "r4")
    counts = calibrate.calibrate_hand(_Client(refused), "parallel", scenes=1, seed=0)
    assert counts == {"Large_Diameter": {"trials": 0, "successes": 0}}
