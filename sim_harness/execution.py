"""Execute a ``HandGrasp`` from the API in PyBullet and judge the outcome.

Protocol (DESIGN.md §6, reference/benchmarks.md, DexGraspNet 2.0's lift test adapted):
floating hand driven by a fixed constraint; (1) pre-grasp: preshape joints, hand 10 cm back
along the approach; (2) approach to the grasp pose with the preshape; (3) close to the grasp
joints; (4) squeeze a little further; (5) lift 20 cm (world +z); (6) hold 1 s. Couplings are
emulated by position-controlling every follower to ``ratio * q_leader + offset`` of the
leader's *measured* position each step (PyBullet ignores ``<mimic>``).

Outcomes: ``success`` (target >= 10 cm above its start after the hold), ``initial_collision``
(the open hand penetrates the table or another object at the pre-grasp or grasp pose),
``no_contact`` (the closed hand never touched the target), ``dropped`` (touched, not held).

The harness uses only what the public API returns: the grasp message and the hand's URDF and
spec from ``GET /v1/hands/{name}``.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
import pybullet as p
import yaml

from adavlg.codecs import matrix_to_quat_xyzw, pose_to_matrix, quat_xyzw_to_matrix
from adavlg.v1 import types_pb2
from services.hands.spec import Coupling  # the spec's own coupling record

Outcome = Literal["success", "initial_collision", "no_contact", "dropped"]


@dataclass
class HandAsset:
    """A hand as the API describes it: URDF text and the couplings of its spec."""

    name: str
    urdf_text: str
    couplings: list[Coupling]
    _urdf_path: Path | None = field(default=None, repr=False)

    @classmethod
    def from_api(cls, hand: dict[str, Any]) -> HandAsset:
        """From the JSON of ``GET /v1/hands/{name}`` (``urdf`` and ``spec_yaml``)."""
        spec = yaml.safe_load(hand["spec_yaml"]) or {}
        couplings = [Coupling(c["follower"], c["leader"], float(c.get("ratio", 1.0)),
                              float(c.get("offset", 0.0))) for c in spec.get("couplings") or []]
        return cls(hand["name"], hand["urdf"], couplings)

    def urdf_path(self) -> Path:
        """A file holding ``urdf_text`` (PyBullet loads URDFs from files only), named by its
        content in one shared directory: every trial, process and run loading the same hand
        reuses one file instead of leaving a directory behind each time."""
        if self._urdf_path is None or not self._urdf_path.exists():
            self._urdf_path = urdf_file(self.name, self.urdf_text)
        return self._urdf_path


# Hand URDFs the harness has written, one file per (name, content).
URDF_CACHE_DIR = Path(tempfile.gettempdir()) / "adavlg-hand-urdfs"


def urdf_file(name: str, urdf_text: str, directory: Path | None = None) -> Path:
    """``directory / <name>-<sha256 of the text>.urdf``, written once; concurrent writers
    each write a private file and rename it into place, so a reader never sees half a file."""
    directory = URDF_CACHE_DIR if directory is None else directory
    data = urdf_text.encode()
    path = directory / f"{name}-{hashlib.sha256(data).hexdigest()[:16]}.urdf"
    if not path.is_file():
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{name}-", suffix=".urdf", dir=directory)
        with os.fdopen(fd, "wb") as out:
            out.write(data)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a shared cache must stay readable
        os.replace(tmp, path)
    return path


@dataclass
class GraspCommand:
    """What the harness executes, decoded from a ``HandGrasp``."""

    grasp_type: str
    joint_names: list[str]
    q_grasp: np.ndarray  # [n] rad / m
    q_preshape: np.ndarray  # [n]
    T_world_base: np.ndarray  # [4, 4]
    T_world_pregrasp: np.ndarray  # [4, 4]

    @classmethod
    def from_proto(cls, g: types_pb2.HandGrasp) -> GraspCommand:
        q = np.array(g.joint_positions, dtype=np.float64)
        pre = (np.array(g.preshape_joint_positions, dtype=np.float64)
               if len(g.preshape_joint_positions) == len(q) else np.zeros_like(q))
        return cls(g.grasp_type, list(g.joint_names), q, pre,
                   pose_to_matrix(g.base_pose, "base_pose"),
                   pose_to_matrix(g.pregrasp_pose, "pregrasp_pose"))


CouplingSource = Literal["leader", "own_finger", "own_finger_independent"]
COUPLING_SOURCES: tuple[str, ...] = get_args(CouplingSource)


@dataclass
class ExecutionOptions:
    time_step_s: float = 1 / 240
    solver_iterations: int = 50  # PyBullet's default (numSolverIterations)
    approach_s: float = 0.6
    close_s: float = 0.6
    squeeze_s: float = 0.3
    squeeze_fraction: float = 1.0  # extra closing beyond the grasp joints, of (grasp - open)
    lift_m: float = 0.20
    lift_s: float = 1.0
    hold_s: float = 1.0
    success_height_m: float = 0.10
    hand_friction: float = 1.0
    # Soft fingertip pads resist twisting about the contact normal (the soft-finger contact
    # model); PyBullet's point contacts need it as spinning friction or every off-centre pinch
    # spins the object about the finger axis.
    hand_spinning_friction: float = 0.05
    # Soft hand contacts (PyBullet's contactStiffness / contactDamping on every hand link);
    # None = PyBullet's rigid contacts, the protocol's. A probe knob (dh3_ceiling.md).
    hand_contact_stiffness_n_per_m: float | None = None
    hand_contact_damping_n_s_per_m: float | None = None
    hand_friction_anchor: bool = False  # PyBullet's frictionAnchor on every hand link
    # What a coupled joint tracks (dh3_ceiling.md section 6). "leader": its spec leader's
    # measured angle (the protocol). "own_finger": a follower whose spec leader is on another
    # finger tracks the nearest joint of its own finger driven by the same leader, keeping
    # each finger's linkage rigid. "own_finger_independent": as "own_finger", and a finger's
    # first such joint tracks the leader's commanded angle, so each finger closes until it
    # is itself blocked. A probe knob.
    coupling_source: CouplingSource = "leader"
    joint_force_nm: float = 5.0  # used where the URDF gives no effort limit
    base_force_n: float = 300.0
    collision_tolerance_m: float = 0.002

    def __post_init__(self) -> None:
        stiffness = self.hand_contact_stiffness_n_per_m
        if stiffness is not None and stiffness <= 0:
            raise ValueError("hand_contact_stiffness_n_per_m must be > 0 (None: rigid)")
        if self.hand_contact_damping_n_s_per_m is not None and (
                stiffness is None or self.hand_contact_damping_n_s_per_m < 0):
            raise ValueError("hand_contact_damping_n_s_per_m needs "
                             "hand_contact_stiffness_n_per_m and must be >= 0")
        if self.coupling_source not in COUPLING_SOURCES:
            raise ValueError(f"coupling_source must be one of {COUPLING_SOURCES}")


def apply_physics(cid: int, opts: ExecutionOptions) -> None:
    """The executor's time step and solver iterations in world ``cid``."""
    p.setTimeStep(opts.time_step_s, physicsClientId=cid)
    p.setPhysicsEngineParameter(numSolverIterations=opts.solver_iterations, physicsClientId=cid)


@dataclass
class ExecutionResult:
    outcome: Outcome
    lift_height_m: float  # target z after the hold minus its start z
    displacement_m: float  # |target position change|
    rotation_deg: float  # target rotation change
    touched_target: bool
    collision_with: list[int] = field(default_factory=list)  # body ids hit at the start

    @property
    def success(self) -> bool:
        return self.outcome == "success"


def _pose(T: np.ndarray) -> tuple[list[float], list[float]]:
    return T[:3, 3].tolist(), matrix_to_quat_xyzw(T[:3, :3]).tolist()


def _rotation_deg(q0: np.ndarray, q1: np.ndarray) -> float:
    R = quat_xyzw_to_matrix(q0).T @ quat_xyzw_to_matrix(q1)
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


class LoadedHand:
    """A hand body in a world, with joint bookkeeping and coupling emulation."""

    def __init__(self, cid: int, asset: HandAsset, command: GraspCommand,
                 opts: ExecutionOptions) -> None:
        self.cid = cid
        pos, orn = _pose(command.T_world_pregrasp)
        self.body = p.loadURDF(str(asset.urdf_path()), pos, orn, useFixedBase=False,
                               flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        # PyBullet's base pose is its inertial (COM) frame; the API's base_pose is the URDF
        # root link frame. Keep T_link_com to convert between them.
        dyn = p.getDynamicsInfo(self.body, -1, physicsClientId=cid)
        self.T_link_com = np.eye(4)
        self.T_link_com[:3, :3] = quat_xyzw_to_matrix(np.array(dyn[4]))
        self.T_link_com[:3, 3] = dyn[3]
        index: dict[str, int] = {}
        self.max_force: dict[int, float] = {}
        for j in range(p.getNumJoints(self.body, physicsClientId=cid)):
            info = p.getJointInfo(self.body, j, physicsClientId=cid)
            if info[2] in (p.JOINT_REVOLUTE, p.JOINT_PRISMATIC):
                index[info[1].decode()] = j
                self.max_force[j] = float(info[10]) if info[10] > 0 else opts.joint_force_nm
        missing = [n for n in command.joint_names if n not in index]
        if missing:
            raise ValueError(f"grasp joints {missing} not in the hand URDF")
        self.joint_ids = [index[n] for n in command.joint_names]
        followers = {c.follower for c in asset.couplings}
        self.leader_cols = [i for i, n in enumerate(command.joint_names) if n not in followers]
        self.couplings = _coupling_sources(
            [c for c in asset.couplings if c.follower in index and c.leader in index], index,
            {j: p.getJointInfo(self.body, j, physicsClientId=cid)[16]
             for j in range(p.getNumJoints(self.body, physicsClientId=cid))},
            self.joint_ids, opts.coupling_source)
        contact: dict[str, float] = {}  # nothing new for PyBullet by default: the protocol
        if opts.hand_contact_stiffness_n_per_m is not None:
            contact = {"contactStiffness": opts.hand_contact_stiffness_n_per_m,
                       "contactDamping": opts.hand_contact_damping_n_s_per_m or 0.0}
        if opts.hand_friction_anchor:
            contact["frictionAnchor"] = 1
        for link in range(-1, p.getNumJoints(self.body, physicsClientId=cid)):
            p.changeDynamics(self.body, link, lateralFriction=opts.hand_friction,
                             spinningFriction=opts.hand_spinning_friction, physicsClientId=cid,
                             **contact)
        self.set_joints(command.q_preshape)
        self.teleport(command.T_world_pregrasp)
        T_com_link = np.linalg.inv(self.T_link_com)
        com_pos, com_orn = _pose(T_com_link)
        # The constraint pins the link frame (offset from the COM) to the commanded pose.
        self.constraint = p.createConstraint(
            self.body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], com_pos, pos,
            parentFrameOrientation=com_orn, childFrameOrientation=orn, physicsClientId=cid)
        self.base_force_n = opts.base_force_n

    def set_joints(self, q: np.ndarray) -> None:
        for j, v in zip(self.joint_ids, q, strict=True):
            p.resetJointState(self.body, j, float(v), physicsClientId=self.cid)

    def teleport(self, T_world_link: np.ndarray) -> None:
        pos, orn = _pose(T_world_link @ self.T_link_com)
        p.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=self.cid)

    def drive(self, T_target: np.ndarray, q_target: np.ndarray) -> None:
        """Command the base and the leader joints; followers track their measured leaders."""
        pos, orn = _pose(T_target)
        p.changeConstraint(self.constraint, pos, jointChildFrameOrientation=orn,
                           maxForce=self.base_force_n, physicsClientId=self.cid)
        for col in self.leader_cols:
            j = self.joint_ids[col]
            p.setJointMotorControl2(self.body, j, p.POSITION_CONTROL, float(q_target[col]),
                                    force=self.max_force[j], physicsClientId=self.cid)
        for follower, source, ratio, offset, command_col in self.couplings:
            q_source = (float(q_target[command_col]) if command_col is not None else
                        p.getJointState(self.body, source, physicsClientId=self.cid)[0])
            p.setJointMotorControl2(self.body, follower, p.POSITION_CONTROL,
                                    ratio * q_source + offset, force=self.max_force[follower],
                                    physicsClientId=self.cid)

    def penetrating(self, bodies: list[int], tolerance_m: float) -> list[int]:
        p.performCollisionDetection(physicsClientId=self.cid)
        hit = []
        for b in bodies:
            pts = p.getClosestPoints(self.body, b, 0.0, physicsClientId=self.cid)
            if any(c[8] < -tolerance_m for c in pts):
                hit.append(b)
        return hit

    def touching(self, body: int) -> bool:
        return bool(p.getContactPoints(self.body, body, physicsClientId=self.cid))

    def remove(self) -> None:
        p.removeConstraint(self.constraint, physicsClientId=self.cid)
        p.removeBody(self.body, physicsClientId=self.cid)


def _coupling_sources(couplings: list[Coupling], index: dict[str, int],
                      parent: dict[int, int], joint_ids: list[int], mode: CouplingSource,
                      ) -> list[tuple[int, int, float, float, int | None]]:
    """Per follower: (joint, source joint, ratio, offset, the command column to track instead
    of the source's measured angle, or None).

    With ``mode`` "leader" the source is the spec leader, measured. Otherwise a follower
    whose leader is not among its ancestors (another finger) is re-expressed on its nearest
    ancestor driven by the same leader: q_f = r_f (q_a - o_a) / r_a + o_f, which equals the
    spec's map whenever q_a follows the leader."""
    def ancestors(j: int) -> list[int]:
        out = []
        while parent.get(j, -1) >= 0:
            j = parent[j]
            out.append(j)
        return out

    by_joint = {index[c.follower]: c for c in couplings}
    out = []
    out: list[tuple[int, int, float, float, int | None]] = []
    for c in couplings:
        f, lead = index[c.follower], index[c.leader]
        up = ancestors(f)
        if mode == "leader" or lead in up:
            out.append((f, lead, c.ratio, c.offset, None))
            continue
        via = next((a for a in up if a in by_joint
                    and by_joint[a].leader == c.leader and by_joint[a].ratio != 0), None)
        if via is None:  # a finger's first coupled joint
            track = mode == "own_finger_independent" and lead in joint_ids
            out.append((f, lead, c.ratio, c.offset, joint_ids.index(lead) if track else None))
        else:
            r = c.ratio / by_joint[via].ratio
            out.append((f, via, r, c.offset - r * by_joint[via].offset, None))
    return out


def smooth_steps(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    s = (1 - np.cos(np.linspace(0, np.pi, n))) / 2  # smooth start and stop
    return a[None] + s[:, None] * (b - a)[None]


def interpolate_poses(T0: np.ndarray, T1: np.ndarray, n: int) -> list[np.ndarray]:
    # Translation interpolated; orientation kept from T1 (approach is a pure translation).
    pos = smooth_steps(T0[:3, 3], T1[:3, 3], n)
    out = []
    for k in range(n):
        T = T1.copy()
        T[:3, 3] = pos[k]
        out.append(T)
    return out


def approach_and_close(hand: LoadedHand, command: GraspCommand, opts: ExecutionOptions,
                       ) -> np.ndarray:
    """Approach open from the pre-grasp, close to the grasp joints, squeeze; returns the
    squeeze joint targets the hand keeps holding."""
    cid = hand.cid

    def steps(seconds: float) -> int:
        return max(round(seconds / opts.time_step_s), 1)

    for T in interpolate_poses(command.T_world_pregrasp, command.T_world_base,
                               steps(opts.approach_s)):
        hand.drive(T, command.q_preshape)
        p.stepSimulation(physicsClientId=cid)
    for q in smooth_steps(command.q_preshape, command.q_grasp, steps(opts.close_s)):
        hand.drive(command.T_world_base, q)
        p.stepSimulation(physicsClientId=cid)
    q_squeeze = command.q_grasp + opts.squeeze_fraction * (command.q_grasp - command.q_preshape)
    for q in smooth_steps(command.q_grasp, q_squeeze, steps(opts.squeeze_s)):
        hand.drive(command.T_world_base, q)
        p.stepSimulation(physicsClientId=cid)
    return q_squeeze


def execute_grasp(cid: int, asset: HandAsset, command: GraspCommand, target_body: int,
                  obstacle_bodies: list[int], options: ExecutionOptions | None = None,
                  after_hold: Callable[[], None] | None = None) -> ExecutionResult:
    """Run the whole protocol in world ``cid``; the hand is removed afterwards.

    ``obstacle_bodies`` are the table/plane and every non-target object: the open hand must
    not penetrate them at the pre-grasp or the grasp pose.
    """
    opts = options or ExecutionOptions()
    apply_physics(cid, opts)
    start_pos, start_orn = (np.array(v) for v in
                            p.getBasePositionAndOrientation(target_body, physicsClientId=cid))
    hand = LoadedHand(cid, asset, command, opts)
    try:
        everything = [*obstacle_bodies, target_body]
        hit = hand.penetrating(everything, opts.collision_tolerance_m)
        if not hit:
            # The open hand at the grasp pose must clear the table and the other objects.
            hand.teleport(command.T_world_base)
            hit = hand.penetrating(obstacle_bodies, opts.collision_tolerance_m)
            hand.teleport(command.T_world_pregrasp)
        if hit:
            return ExecutionResult("initial_collision", 0.0, 0.0, 0.0, False, hit)

        def steps(seconds: float) -> int:
            return max(round(seconds / opts.time_step_s), 1)

        q_squeeze = approach_and_close(hand, command, opts)
        touched = hand.touching(target_body)
        T_lift = command.T_world_base.copy()
        T_lift[2, 3] += opts.lift_m
        for T in interpolate_poses(command.T_world_base, T_lift, steps(opts.lift_s)):
            hand.drive(T, q_squeeze)
            p.stepSimulation(physicsClientId=cid)
        for _ in range(steps(opts.hold_s)):
            hand.drive(T_lift, q_squeeze)
            p.stepSimulation(physicsClientId=cid)
        if after_hold is not None:
            after_hold()  # e.g. render the lifted object while the hand still holds it
        end_pos, end_orn = (np.array(v) for v in
                            p.getBasePositionAndOrientation(target_body, physicsClientId=cid))
        lift = float(end_pos[2] - start_pos[2])
        result = ExecutionResult(
            "success" if lift >= opts.success_height_m else
            ("dropped" if touched else "no_contact"),
            lift, float(np.linalg.norm(end_pos - start_pos)),
            _rotation_deg(start_orn, end_orn), touched)
        return result
    finally:
        hand.remove()
