"""Single-object trial-and-error with the paper's perturbation protocol (decision-model data).

The hand closes on the object (approach, close, squeeze), lifts it 5 cm off the table, then a
0.5 N force pushes the object along each of the six axis directions in turn. Label 1 iff the
object's displacement relative to the hand stays under 5 cm and its rotation under 30 degrees
through all six (paper §"Data Collection and Annotation"; friction 0.5 at the contacts).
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
    approach_and_close,
    interpolate_poses,
)

PERTURBATION_N = 0.5
MAX_TRANSLATION_M = 0.05
MAX_ROTATION_DEG = 30.0


@dataclass
class TrialOutcome:
    label: int  # 1 = stable under every perturbation
    translation_m: float  # worst object displacement relative to the hand
    rotation_deg: float  # worst object rotation relative to the hand
    collided: bool  # the open hand penetrated the table/object at the start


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
    p.setTimeStep(opts.time_step_s, physicsClientId=cid)
    hand = LoadedHand(cid, asset, command, opts)
    try:
        if hand.penetrating([*obstacles, obj], opts.collision_tolerance_m):
            return TrialOutcome(0, 0.0, 0.0, True)

        def steps(seconds: float) -> int:
            return max(round(seconds / opts.time_step_s), 1)

        q_squeeze = approach_and_close(hand, command, opts)
        T_up = command.T_world_base.copy()
        T_up[2, 3] += 0.05  # off the table, so the table cannot hold the object
        for T in interpolate_poses(command.T_world_base, T_up, steps(0.4)):
            hand.drive(T, q_squeeze)
            p.stepSimulation(physicsClientId=cid)
        ref = _object_in_hand(cid, hand.body, obj)
        worst_t = worst_r = 0.0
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
                rel = np.linalg.inv(ref) @ _object_in_hand(cid, hand.body, obj)
                worst_t = max(worst_t, float(np.linalg.norm(rel[:3, 3])))
                cos = np.clip((np.trace(rel[:3, :3]) - 1) / 2, -1.0, 1.0)
                worst_r = max(worst_r, float(np.degrees(np.arccos(cos))))
        label = int(worst_t < MAX_TRANSLATION_M and worst_r < MAX_ROTATION_DEG)
        return TrialOutcome(label, worst_t, worst_r, False)
    finally:
        hand.remove()
