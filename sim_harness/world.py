"""PyBullet worlds: a ground plane, a box table, objects; one physics client per `World`.

Frame convention (DexGraspNet's): world z up, metres, the table top is the plane z = 0 centred on
the world origin by default (`TableSpec.top_z_m` moves it); the table is a solid box reaching
down to the ground plane at z = top_z_m − height_m.

Every PyBullet call passes `physicsClientId`, so any number of worlds can live in one process.
A world is deterministic: the same sequence of calls on a fresh world gives bit-identical
states (`deterministicOverlappingPairs` removes the one source of order dependence).
"""

from __future__ import annotations

import contextlib
from dataclasses import asdict, dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import pybullet as p
import pybullet_data
import trimesh
from numpy.typing import ArrayLike

from sim_harness.cameras import Camera, DepthNoise, Frame, render
from sim_harness.objects import (
    ROLLING_FRICTION,
    SPINNING_FRICTION,
    ObjectAsset,
    ObjectSpec,
    build_asset,
)
from sim_harness.transforms import pose_to_matrix, transform_points


@dataclass(frozen=True)
class TableSpec:
    size_x_m: float = 0.8
    size_y_m: float = 0.8
    height_m: float = 0.6
    top_z_m: float = 0.0
    lateral_friction: float = 0.5
    rgba: tuple[float, float, float, float] = (0.72, 0.62, 0.5, 1.0)

    def contains_xy(self, xy_m: ArrayLike) -> np.ndarray:
        xy = np.asarray(xy_m, dtype=np.float64)
        return (np.abs(xy[..., 0]) <= self.size_x_m / 2) & (np.abs(xy[..., 1]) <= self.size_y_m / 2)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TableSpec:
        return cls(**{**data, "rgba": tuple(data["rgba"])})


@dataclass(frozen=True)
class Pose:
    position_m: np.ndarray  # [3], world frame
    orientation_xyzw: np.ndarray  # [4]

    @property
    def matrix(self) -> np.ndarray:
        return pose_to_matrix(self.position_m, self.orientation_xyzw)


@dataclass(frozen=True)
class LoadedObject:
    body_id: int
    asset: ObjectAsset
    link_part_index: dict[int, int]  # PyBullet link index (-1 = base) → index into part_names

    @property
    def spec(self) -> ObjectSpec:
        return self.asset.spec

    @property
    def part_names(self) -> tuple[str, ...]:
        return self.asset.part_names


class World:
    """A PyBullet client with plane, table and objects. Use as a context manager or `close()`."""

    def __init__(
        self,
        seed: int = 0,
        table: TableSpec = TableSpec(),
        *,
        gui: bool = False,
        time_step_s: float = 1.0 / 240.0,
        gravity_m_s2: float = 9.81,
    ) -> None:
        self.seed = seed
        self.table = table
        self.time_step_s = time_step_s
        self.rng = np.random.default_rng(seed)
        self.client_id = p.connect(p.GUI if gui else p.DIRECT)
        if self.client_id < 0:
            raise RuntimeError("could not connect to PyBullet")
        self._closed = False
        self.objects: dict[int, LoadedObject] = {}
        cid = self.client_id
        p.setPhysicsEngineParameter(
            fixedTimeStep=time_step_s, deterministicOverlappingPairs=1, physicsClientId=cid
        )
        p.setGravity(0.0, 0.0, -gravity_m_s2, physicsClientId=cid)
        ground_z = table.top_z_m - table.height_m
        self.plane_id = p.loadURDF(
            str(Path(pybullet_data.getDataPath()) / "plane.urdf"),
            basePosition=[0.0, 0.0, ground_z],
            physicsClientId=cid,
        )
        half = [table.size_x_m / 2, table.size_y_m / 2, table.height_m / 2]
        self.table_id = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=p.createCollisionShape(
                p.GEOM_BOX, halfExtents=half, physicsClientId=cid
            ),
            baseVisualShapeIndex=p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=list(table.rgba), physicsClientId=cid
            ),
            basePosition=[0.0, 0.0, table.top_z_m - table.height_m / 2],
            physicsClientId=cid,
        )
        p.changeDynamics(
            self.table_id, -1, lateralFriction=table.lateral_friction, physicsClientId=cid
        )

    # --- objects -------------------------------------------------------------------------
    def add_object(
        self,
        obj: ObjectSpec | ObjectAsset,
        position_m: ArrayLike,
        orientation_xyzw: ArrayLike = (0.0, 0.0, 0.0, 1.0),
    ) -> int:
        """Load an object with its object frame at the given world pose; returns its body id."""
        asset = obj if isinstance(obj, ObjectAsset) else build_asset(obj)
        spec, cid = asset.spec, self.client_id
        body = p.loadURDF(
            str(asset.urdf_path),
            basePosition=list(map(float, position_m)),
            baseOrientation=list(map(float, orientation_xyzw)),
            physicsClientId=cid,
        )
        link_part_index = {-1: 0}
        for joint in range(p.getNumJoints(body, physicsClientId=cid)):
            link_name = p.getJointInfo(body, joint, physicsClientId=cid)[12].decode()
            link_part_index[joint] = asset.part_names.index(link_name)
        mass_scale = 1.0 if spec.mass_kg is None else spec.mass_kg / asset.mass_kg
        for link in link_part_index:
            info = p.getDynamicsInfo(body, link, physicsClientId=cid)
            p.changeDynamics(
                body,
                link,
                lateralFriction=spec.lateral_friction,
                rollingFriction=ROLLING_FRICTION,
                spinningFriction=SPINNING_FRICTION,
                mass=info[0] * mass_scale,
                localInertiaDiagonal=[v * mass_scale for v in info[2]],
                physicsClientId=cid,
            )
        self.objects[body] = LoadedObject(body, asset, link_part_index)
        return body

    def remove_object(self, body_id: int) -> None:
        self.objects.pop(body_id)
        p.removeBody(body_id, physicsClientId=self.client_id)

    @property
    def object_ids(self) -> list[int]:
        return list(self.objects)

    def pose(self, body_id: int) -> Pose:
        """World pose of the object frame (see `objects` module doc)."""
        position, orientation = p.getBasePositionAndOrientation(
            body_id, physicsClientId=self.client_id
        )
        return Pose(np.array(position), np.array(orientation))

    def poses(self) -> dict[int, Pose]:
        return {body: self.pose(body) for body in self.objects}

    def T_world_object(self, body_id: int) -> np.ndarray:
        return self.pose(body_id).matrix

    def set_pose(self, body_id: int, position_m: ArrayLike, orientation_xyzw: ArrayLike) -> None:
        """Teleport an object and zero its velocity."""
        cid = self.client_id
        p.resetBasePositionAndOrientation(
            body_id,
            list(map(float, position_m)),
            list(map(float, orientation_xyzw)),
            physicsClientId=cid,
        )
        p.resetBaseVelocity(body_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=cid)

    def aabb(self, body_id: int) -> tuple[np.ndarray, np.ndarray]:
        """Tight world AABB (min, max) of an object's surface.

        From the mesh vertices at the current pose: PyBullet's `getAABB` boxes the rotated
        local AABB, which overstates a tilted object's extent by centimetres.
        """
        mesh, _ = self.objects[body_id].asset.labelled_mesh()
        vertices = transform_points(self.T_world_object(body_id), mesh.vertices)
        return vertices.min(axis=0), vertices.max(axis=0)

    def velocities(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear (m/s) and angular (rad/s) speed of every object, in `object_ids` order."""
        v = [p.getBaseVelocity(body, physicsClientId=self.client_id) for body in self.objects]
        if not v:
            return np.zeros(0), np.zeros(0)
        arr = np.array(v)
        return np.linalg.norm(arr[:, 0], axis=1), np.linalg.norm(arr[:, 1], axis=1)

    # --- physics ---------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client_id)

    def settle(
        self,
        max_steps: int = 2400,
        *,
        linear_tol_m_s: float = 0.005,
        angular_tol_rad_s: float = 0.05,
        check_every: int = 10,
        min_steps: int = 20,
    ) -> int:
        """Step until every object is below both speed tolerances; returns the steps taken.

        Checked every `check_every` steps (reading velocities is the slow part), and never before
        `min_steps` so objects dropped at rest get the chance to start falling.
        """
        steps = 0
        while steps < max_steps:
            chunk = min(check_every, max_steps - steps)
            self.step(chunk)
            steps += chunk
            if steps < min_steps:
                continue
            linear, angular = self.velocities()
            if linear.size == 0 or (
                linear.max() < linear_tol_m_s and angular.max() < angular_tol_rad_s
            ):
                break
        return steps

    # --- sensing ---------------------------------------------------------------------------
    def render(
        self,
        camera: Camera,
        *,
        noise: DepthNoise | None = None,
        rng: np.random.Generator | None = None,
    ) -> Frame:
        return render(self.client_id, camera, noise=noise, rng=rng)

    def part_labels(self, frame: Frame) -> np.ndarray:
        """Per-pixel index into the hit object's `part_names`; -1 on table, plane, background."""
        labels = np.full(frame.body_id.shape, -1, dtype=np.int32)
        for body, loaded in self.objects.items():
            on_body = frame.body_id == body
            for link, part in loaded.link_part_index.items():
                labels[on_body & (frame.link_index == link)] = part
        return labels

    def object_mesh_world(self, body_id: int) -> tuple[trimesh.Trimesh, np.ndarray]:
        """Ground-truth rendered surface (trimesh, world frame) and per-vertex part index."""
        mesh, labels = self.objects[body_id].asset.labelled_mesh()
        return mesh.copy().apply_transform(self.T_world_object(body_id)), labels

    # --- lifetime --------------------------------------------------------------------------
    def close(self) -> None:
        if not self._closed:
            p.disconnect(physicsClientId=self.client_id)
            self._closed = True

    def __enter__(self) -> World:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        # Best effort: a forgotten world must not keep a physics client alive forever.
        with contextlib.suppress(Exception):
            self.close()
