"""Single-object trial-and-error with the paper's perturbation protocol (decision-model data).

The hand closes on the object (approach, close, squeeze), lifts it 5 cm off the table, then a
0.5 N force pushes the object along each of the six axis directions in turn. Label 1 iff the
object came up with the hand (it rose at least half the lift) and its displacement relative
to the hand, from the closed grasp on, stays under 5 cm and its rotation under 30 degrees
through the lift and all six pushes (paper §"Data Collection and Annotation"; friction 0.5
at the contacts). The paper's trials have no table; ours must lift the object off one first,
and an object the hand leaves on the table is not held, however little 0.5 N moves it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from adavlg.codecs import quat_xyzw_to_matrix
from sim_harness.execution import (
    ExecutionOptions,
    GraspCommand,
    HandAsset,
    LoadedHand,
    apply_physics,
    approach_and_close,
    interpolate_poses,
)

PROTOCOL = "perturbation/2"  # recorded with every label (services.scorer.datagen.TrialRecord)
PERTURBATION_N = 0.5
LIFT_M = 0.05  # off the table, so the table cannot hold the object
MIN_RISE_FRACTION = 0.5  # of LIFT_M: below it, the hand left the object on the table
MAX_TRANSLATION_M = 0.05
MAX_ROTATION_DEG = 30.0


@dataclass
class TrialOutcome:
    label: int  # 1 = stable under every perturbation
    translation_m: float  # worst object displacement relative to the hand
    rotation_deg: float  # worst object rotation relative to the hand
    collided: bool  # the open hand penetrated the table/object at the start
    rise_m: float = float("nan")  # how far the object rose during the lift


def _object_in_hand(cid: int, hand_body: int, obj: int) -> np.ndarray:
    hp, hq = p.getBasePositionAndOrientation(hand_body, physicsClientId=cid)
    op, oq = p.getBasePositionAndOrientation(obj, physicsClientId=cid)
    T_h, T_o = np.eye(4), np.eye(4)
    T_h[:3, :3], T_h[:3, 3] = quat_xyzw_to_matrix(np.array(hq)), hp
    T_o[:3, :3], T_o[:3, 3] = quat_xyzw_to_matrix(np.array(oq)), op
    return np.linalg.inv(T_h) @ T_o


def perturbation_trial(cid: int, asset: HandAsset, command: GraspCommand, obj: int,
                       obstacles: list[int], options: ExecutionOptions | None = None,
                       push_s: float = 0.25) -> TrialOutcome:
    opts = options or ExecutionOptions()
    apply_physics(cid, opts)
    hand = LoadedHand(cid, asset, command, opts)
    try:
        if hand.penetrating([*obstacles, obj], opts.collision_tolerance_m):
            return TrialOutcome(0, 0.0, 0.0, True)

        def steps(seconds: float) -> int:
            return max(round(seconds / opts.time_step_s), 1)

        q_squeeze = approach_and_close(hand, command, opts)
        # The object in the hand as the grasp closed: what lift and pushes must keep.
        ref = _object_in_hand(cid, hand.body, obj)
        z0 = p.getBasePositionAndOrientation(obj, physicsClientId=cid)[0][2]
        T_up = command.T_world_base.copy()
        T_up[2, 3] += LIFT_M
        for T in interpolate_poses(command.T_world_base, T_up, steps(0.4)):
            hand.drive(T, q_squeeze)
            p.stepSimulation(physicsClientId=cid)
        rise = p.getBasePositionAndOrientation(obj, physicsClientId=cid)[0][2] - z0

        def moved() -> tuple[float, float]:
            rel = np.linalg.inv(ref) @ _object_in_hand(cid, hand.body, obj)
            cos = np.clip((np.trace(rel[:3, :3]) - 1) / 2, -1.0, 1.0)
            return float(np.linalg.norm(rel[:3, 3])), float(np.degrees(np.arccos(cos)))

        worst_t, worst_r = moved()
        for axis in range(3):
            for sign in (1.0, -1.0):
                force = np.zeros(3)
                force[axis] = sign * PERTURBATION_N
                for _ in range(steps(push_s)):
                    hand.drive(T_up, q_squeeze)
                    com = p.getBasePositionAndOrientation(obj, physicsClientId=cid)[0]
                    p.applyExternalForce(obj, -1, force.tolist(), com, p.WORLD_FRAME,
                                         physicsClientId=cid)
                    p.stepSimulation(physicsClientId=cid)
                t, r = moved()
                worst_t, worst_r = max(worst_t, t), max(worst_r, r)
        label = int(rise >= MIN_RISE_FRACTION * LIFT_M and worst_t < MAX_TRANSLATION_M
                    and worst_r < MAX_ROTATION_DEG)
        return TrialOutcome(label, worst_t, worst_r, False, float(rise))
    finally:
        hand.remove()
