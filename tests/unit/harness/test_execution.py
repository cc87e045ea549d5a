"""Grasp execution in PyBullet: a known top-down grasp on a box succeeds for every built-in
hand; the same grasp in the air has no contact; a grasp through the table collides."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data
import pytest

from services.hands.registry import load_hand
from services.mapper.core import CGRs, MapperConstraints, map_grasps
from sim_harness.execution import (
    ExecutionOptions,
    GraspCommand,
    HandAsset,
    LoadedHand,
    execute_grasp,
    urdf_file,
)

# A pad-opposition type per hand that suits a top-down grasp of a 5 cm box.
TOP_DOWN_TYPE = {"parallel": "Prismatic_2_Finger", "dh3": "pose3",
                 "allegro": "Prismatic_2_Finger", "inspire": "Prismatic_2_Finger"}
BOX_HALF_M = (0.025, 0.03, 0.04)


@pytest.fixture
def world() -> Iterator[tuple[int, int, int]]:
    cid = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=cid)
    plane = p.loadURDF(f"{pybullet_data.getDataPath()}/plane.urdf", physicsClientId=cid)
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=BOX_HALF_M, physicsClientId=cid)
    box = p.createMultiBody(0.2, col, basePosition=[0, 0, BOX_HALF_M[2]], physicsClientId=cid)
    p.changeDynamics(box, -1, lateralFriction=1.0, physicsClientId=cid)
    for _ in range(20):
        p.stepSimulation(physicsClientId=cid)
    yield cid, plane, box
    p.disconnect(cid)


def top_down_command(hand_name: str) -> tuple[HandAsset, GraspCommand]:
    """Map one analytic CGR (contact on the box's -x face, 2 cm below its top, closing +x,
    approaching straight down) with the hand's own lookup table."""
    hand = load_hand(hand_name)
    w = 2 * BOX_HALF_M[0]
    cgr = CGRs(np.array([[-BOX_HALF_M[0], 0.0, 2 * BOX_HALF_M[2] - 0.02]]),
               np.array([[0.0, 0.0, -1.0]]), np.array([[1.0, 0.0, 0.0]]), np.array([w]),
               np.array([1.0]))
    grasp_type = TOP_DOWN_TYPE[hand_name]
    mapped = map_grasps(cgr, hand, table=0.0,
                        constraints=MapperConstraints(allowed_grasp_types=[grasp_type]))
    assert len(mapped), f"{hand_name}: no collision-free top-down candidate"
    k = int(np.argmax(mapped.depth_m))  # the deepest feasible depth holds best
    asset = HandAsset.from_api({"name": hand_name, "urdf": hand.urdf_text,
                                "spec_yaml": hand.spec_text})
    command = GraspCommand(grasp_type, hand.joint_names, mapped.q_full[k], mapped.q_preshape[k],
                           mapped.T_world_base[k], mapped.T_world_pregrasp[k])
    return asset, command


def shifted(command: GraspCommand, dz_m: float) -> GraspCommand:
    T, T_pre = command.T_world_base.copy(), command.T_world_pregrasp.copy()
    T[2, 3] += dz_m
    T_pre[2, 3] += dz_m
    return GraspCommand(command.grasp_type, command.joint_names, command.q_grasp,
                        command.q_preshape, T, T_pre)


@pytest.mark.parametrize("hand_name", sorted(TOP_DOWN_TYPE))
def test_top_down_box_grasp(world: tuple[int, int, int], hand_name: str) -> None:
    cid, plane, box = world
    asset, command = top_down_command(hand_name)
    result = execute_grasp(cid, asset, command, box, [plane])
    assert result.outcome == "success", result
    assert result.lift_height_m >= 0.10

    p.resetBasePositionAndOrientation(box, [0, 0, BOX_HALF_M[2]], [0, 0, 0, 1],
                                      physicsClientId=cid)
    in_air = execute_grasp(cid, asset, shifted(command, 0.10), box, [plane])
    assert in_air.outcome == "no_contact", in_air

    through_table = execute_grasp(cid, asset, shifted(command, -0.12), box, [plane])
    assert through_table.outcome == "initial_collision", through_table
    assert plane in through_table.collision_with


def test_soft_hand_contacts_reach_every_link_and_default_to_rigid(
        world: tuple[int, int, int]) -> None:
    cid, _, _ = world
    asset, command = top_down_command("dh3")

    def contact_dynamics(opts: ExecutionOptions) -> set[tuple[float, float]]:
        hand = LoadedHand(cid, asset, command, opts)
        links = range(-1, p.getNumJoints(hand.body, physicsClientId=cid))
        out = {p.getDynamicsInfo(hand.body, link, physicsClientId=cid)[8:10] for link in links}
        p.removeBody(hand.body, physicsClientId=cid)
        return out

    assert contact_dynamics(ExecutionOptions()) == {(-1.0, -1.0)}  # rigid, PyBullet's own
    soft = ExecutionOptions(hand_contact_stiffness_n_per_m=3e4,
                            hand_contact_damping_n_s_per_m=100.0)
    assert contact_dynamics(soft) == {(100.0, 3e4)}  # (damping, stiffness) on every link


def test_contact_options_refuse_what_pybullet_would_misread() -> None:
    with pytest.raises(ValueError, match="hand_contact_stiffness_n_per_m"):
        ExecutionOptions(hand_contact_stiffness_n_per_m=0.0)
    with pytest.raises(ValueError, match="hand_contact_damping_n_s_per_m"):
        ExecutionOptions(hand_contact_damping_n_s_per_m=100.0)  # damping of a rigid contact


def test_coupling_source_keeps_each_dh3_finger_rigid_only_when_asked(
        world: tuple[int, int, int]) -> None:
    cid, _, _ = world
    asset, command = top_down_command("dh3")

    def sources(mode: str) -> dict[str, tuple[str, float, bool]]:
        hand = LoadedHand(cid, asset, command, ExecutionOptions(coupling_source=mode))
        name = {j: p.getJointInfo(hand.body, j, physicsClientId=cid)[1].decode()
                for j in range(p.getNumJoints(hand.body, physicsClientId=cid))}
        p.removeBody(hand.body, physicsClientId=cid)
        return {name[f]: (name[s], r, col is not None) for f, s, r, _, col in hand.couplings}

    protocol = sources("leader")  # the spec's leader, measured: every recorded label
    assert protocol["f2_tip_joint"] == ("f1_joint", -1.0, False)
    assert protocol["f2_joint"] == ("f1_joint", 1.0, False)
    rigid = sources("own_finger")  # each tip follows its own finger, as the URDF's mimic
    assert rigid["f2_tip_joint"] == ("f2_joint", -1.0, False)
    assert rigid["f3_tip_joint"] == ("f3_joint", -1.0, False)
    assert rigid["f1_tip_joint"] == ("f1_joint", -1.0, False)
    assert rigid["f2_joint"] == ("f1_joint", 1.0, False)
    independent = sources("own_finger_independent")
    assert independent["f2_joint"] == ("f1_joint", 1.0, True)  # f1's command, not its angle
    assert independent["f2_tip_joint"] == ("f2_joint", -1.0, False)
    with pytest.raises(ValueError, match="coupling_source"):
        ExecutionOptions(coupling_source="nearest")  # type: ignore[arg-type]


def test_hand_urdf_files_are_shared_by_content(tmp_path: Path) -> None:
    """Loading a hand again (every trial, every run) reuses one file instead of leaving a new
    temporary directory behind; a changed URDF gets its own file, and nothing half-written
    is ever left in the cache."""
    text = load_hand("dh3").urdf_text
    first = urdf_file("dh3", text, tmp_path)
    again = urdf_file("dh3", text, tmp_path)
    changed = urdf_file("dh3", text.replace("<robot", "<!-- edited -->\n<robot", 1), tmp_path)
    assert first == again and first.read_text() == text
    assert changed != first and "edited" in changed.read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([first.name, changed.name])
    asset = HandAsset("dh3", text, [])
    assert asset.urdf_path().read_text() == text
    assert HandAsset("dh3", text, []).urdf_path() == asset.urdf_path()
