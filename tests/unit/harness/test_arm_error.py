"""`bench clutter --arm-error-mm/--arm-error-deg`: the executed pose misses the planned one by
exactly that much, the approach moves with the hand, and such trials are kept apart."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sim_harness import loop
from sim_harness.execution import GraspCommand


def _command(rng: np.random.Generator) -> GraspCommand:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = rng.uniform(-0.2, 0.2, 3)
    back = np.eye(4)
    back[2, 3] = -0.10  # pre-grasp 10 cm back along the hand's approach axis
    return GraspCommand("Large_Diameter", ["j"], np.zeros(1), np.zeros(1), T, T @ back)


def test_the_executed_pose_misses_by_exactly_the_error_and_carries_the_approach() -> None:
    for k in range(10):
        cmd = _command(np.random.default_rng(k))
        moved = loop.with_arm_error(cmd, 0.003, 2.0, loop.arm_error_rng("dh3", 1_000_000 + k))
        shift = moved.T_world_base[:3, 3] - cmd.T_world_base[:3, 3]
        assert np.linalg.norm(shift) == pytest.approx(0.003)
        turn = Rotation.from_matrix(moved.T_world_base[:3, :3] @ cmd.T_world_base[:3, :3].T)
        assert np.degrees(turn.magnitude()) == pytest.approx(2.0)
        # the pre-grasp stays where it was relative to the hand: the approach is unchanged
        np.testing.assert_allclose(np.linalg.inv(moved.T_world_base) @ moved.T_world_pregrasp,
                                   np.linalg.inv(cmd.T_world_base) @ cmd.T_world_pregrasp,
                                   atol=1e-12)
        np.testing.assert_array_equal(moved.q_grasp, cmd.q_grasp)


def test_each_hand_and_scene_draws_its_own_error_and_repeats_it() -> None:
    cmd = _command(np.random.default_rng(0))

    def base(hand: str, seed: int) -> np.ndarray:
        return loop.with_arm_error(cmd, 0.002, 2.0, loop.arm_error_rng(hand, seed)).T_world_base

    np.testing.assert_array_equal(base("dh3", 7), base("dh3", 7))
    assert not np.allclose(base("dh3", 7), base("dh3", 8))
    assert not np.allclose(base("dh3", 7), base("allegro", 7))
    np.testing.assert_array_equal(
        loop.with_arm_error(cmd, 0.0, 0.0, loop.arm_error_rng("dh3", 7)).T_world_base,
        cmd.T_world_base)


def test_trials_with_another_arm_error_are_not_reused_on_resume(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[float, float]] = []

    def trial(client: Any, asset: Any, scene: Any, **kw: Any) -> loop.TrialRecord:
        calls.append(kw["arm_error"])
        return loop.TrialRecord("parallel", "validation", "loose", scene, "cluttered", "success")

    class _Client:
        def get_hand(self, name: str) -> dict[str, Any]:
            return {"name": name}

    monkeypatch.setattr(loop.HandAsset, "from_api", classmethod(
        lambda cls, info: cls(info["name"], "<robot/>", [])))
    monkeypatch.setattr(loop, "generate_scene", lambda split, level, seed: seed)
    monkeypatch.setattr(loop, "run_trial", trial)
    records = tmp_path / "trials.jsonl"

    def run(error: list[float]) -> None:
        loop.run_clutter_bench(_Client(), "parallel", "validation", "loose", 2, 20_000,
                               records_path=records, settings={"arm_error_m_deg": error})

    run([0.0, 0.0])
    run([0.002, 2.0])  # new trials, not the error-free ones again
    run([0.002, 2.0])  # resumed: nothing runs
    run([0.0, 0.0])
    assert calls == [(0.0, 0.0)] * 2 + [(0.002, 2.0)] * 2
    kept = [json.loads(line)["settings"]["arm_error_m_deg"]
            for line in records.read_text().splitlines()]
    assert kept == [[0.0, 0.0]] * 2 + [[0.002, 2.0]] * 2
