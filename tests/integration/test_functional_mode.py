"""Mode functional end to end: views + instruction -> perception -> reasoner -> grounding ->
mapper -> scorer, on a simulated validation scene (ground truth only scores the answer)."""

from __future__ import annotations

import httpx
import numpy as np
import pytest

from adavlg.client import AdavlgError, GraspClient
from sim_harness.cameras import render
from sim_harness.language import contact_part
from sim_harness.loop import target_body, views_from_frames
from sim_harness.objects import ObjectSpec
from sim_harness.scenes import SceneGenerator, load_scene_world
from tests.conftest import Stack


@pytest.fixture(scope="module")
def mug_and_hammer():
    generator = SceneGenerator("validation")
    scene = generator.generate("loose", 20_001, objects=[
        ObjectSpec("mug", 10_005, "validation"), ObjectSpec("hammer", 10_006, "validation")])
    world = load_scene_world(scene)
    frames = [render(world.client_id, c) for c in scene.cameras]
    yield world, views_from_frames(frames)
    world.close()


def _contact(result) -> np.ndarray:
    c = result.grasps[0].source.contact_point_m
    return np.array([c.x, c.y, c.z])


@pytest.mark.parametrize("hand", ["inspire", "allegro"])
def test_pouring_from_the_mug_grasps_its_handle_or_says_why_not(stack: Stack, mug_and_hammer,
                                                                hand: str) -> None:
    world, views = mug_and_hammer
    with GraspClient(stack.http_url, stack.grpc_target("gateway"), timeout_s=120) as client:
        result = client.plan(views, hand, instruction="grasp the mug to pour water")
    assert (result.target_object, result.functional_part) == ("mug", "handle")
    assert [s["name"] for s in result.reasoning][:5] == [
        "task_intent", "target_object", "functional_part", "grasp_requirements", "grasp_types"]
    assert len(result) > 0 and result.target_instance_id > 0
    body = target_body(world, _contact(result))
    assert world.objects[body].spec.kind == "mug"
    fell_back = [s["answer"] for s in result.reasoning if s["name"] == "grounding"]
    if not fell_back:  # a functional plan: the inferred type, on the handle
        assert result.grasp_types[0] == result.inferred_grasp_types[0] == "Ring"
        assert contact_part(world, body, _contact(result)) == "handle"
    else:
        assert "no executable grasp" in fell_back[0]
    assert {"reasoner", "grounding", "perception"} <= set(result.stage_ms)


def test_the_hammer_is_handed_over_by_its_head(stack: Stack, mug_and_hammer) -> None:
    world, views = mug_and_hammer
    with GraspClient(stack.http_url, stack.grpc_target("gateway"), timeout_s=120) as client:
        result = client.plan(views, "inspire", instruction="hand me the hammer")
    assert result.target_object == "hammer"
    assert len(result) > 0
    body = target_body(world, _contact(result))
    assert world.objects[body].spec.kind == "hammer"


def test_functional_without_an_instruction_is_422_naming_it(stack: Stack) -> None:
    resp = httpx.post(f"{stack.http_url}/v1/grasps", json={
        "hand": "parallel", "mode": "functional", "views": []}, timeout=30)
    assert resp.status_code == 422
    fields = [v["field"] for v in resp.json()["errors"]]
    assert fields and fields[0] in ("views", "instruction")


def test_an_empty_instruction_is_refused_by_the_sdk_before_sending(stack: Stack,
                                                                   mug_and_hammer) -> None:
    _, views = mug_and_hammer
    with GraspClient(stack.http_url, stack.grpc_target("gateway")) as client, \
            pytest.raises((ValueError, AdavlgError), match="instruction"):
        client.plan(views, "dh3", instruction="  ")
