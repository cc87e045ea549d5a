"""Seeded clutter scenes: objects dropped above the table, settled by physics, saved as JSON.

A scene is a pure function of (split, level, seed) and the generator settings, all of which are
recorded in the JSON. Splits are binding (`splits`): a generator is bound to one split, refuses
objects of another, and scene seeds must be ≥ 1,000,000 exactly for held-out scenes.

JSON floats are Python reprs, so save → load → save is byte-identical; loading a scene puts each
object at its saved final pose (positions exact, orientations up to PyBullet's internal
quaternion→matrix round trip, ~1e-16).
"""

from __future__ import annotations

import json
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim_harness.cameras import Camera, RigSpec, make_rig
from sim_harness.objects import ObjectSpec, objects_for_split
from sim_harness.splits import SplitError, check_scene_seed, check_split
from sim_harness.transforms import random_quaternion_xyzw
from sim_harness.world import TableSpec, World

SCENE_FORMAT = "adavlg.scene/1"
# Object counts per clutter level (inclusive), as DexGraspNet 2.0's benchmark splits.
CLUTTER_LEVELS: dict[str, tuple[int, int]] = {"dense": (8, 11), "random": (1, 10), "loose": (1, 2)}


@dataclass(frozen=True)
class GeneratorSettings:
    workspace_half_m: float = 0.15  # drop positions uniform in ±this around the table centre
    drop_gap_m: float = 0.01  # clearance above everything already in the scene
    drop_steps: int = 48  # physics steps between two drops
    settle_steps: int = 2400
    redrop_rounds: int = 3  # objects that leave the table are dropped again this often
    kinds: tuple[str, ...] | None = None
    procedural_fraction: float = 0.5
    time_step_s: float = 1.0 / 240.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GeneratorSettings:
        kinds = data.get("kinds")
        return cls(**{**data, "kinds": None if kinds is None else tuple(kinds)})


@dataclass(frozen=True)
class PlacedObject:
    spec: ObjectSpec
    position_m: tuple[float, float, float]  # object frame in the world
    orientation_xyzw: tuple[float, float, float, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "spec": self.spec.to_dict(),
            "position_m": list(self.position_m),
            "orientation_xyzw": list(self.orientation_xyzw),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlacedObject:
        return cls(
            ObjectSpec.from_dict(data["spec"]),
            tuple(data["position_m"]),
            tuple(data["orientation_xyzw"]),
        )


@dataclass(frozen=True)
class Scene:
    split: str
    level: str
    seed: int
    table: TableSpec
    objects: tuple[PlacedObject, ...]
    cameras: tuple[Camera, ...] = field(repr=False)
    settings: GeneratorSettings = GeneratorSettings()

    def __post_init__(self) -> None:
        check_split(self.split)
        check_scene_seed(self.split, self.seed)
        for placed in self.objects:
            if placed.spec.split != self.split:
                raise SplitError(
                    f"{placed.spec.name} is a {placed.spec.split} object in a {self.split} scene"
                )

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": SCENE_FORMAT,
            "split": self.split,
            "level": self.level,
            "seed": self.seed,
            "table": self.table.to_dict(),
            "objects": [o.to_dict() for o in self.objects],
            "cameras": [c.to_dict() for c in self.cameras],
            "settings": self.settings.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scene:
        if data.get("format") != SCENE_FORMAT:
            raise ValueError(f"not an {SCENE_FORMAT} document: format={data.get('format')!r}")
        return cls(
            split=data["split"],
            level=data["level"],
            seed=int(data["seed"]),
            table=TableSpec.from_dict(data["table"]),
            objects=tuple(PlacedObject.from_dict(o) for o in data["objects"]),
            cameras=tuple(Camera.from_dict(c) for c in data["cameras"]),
            settings=GeneratorSettings.from_dict(data["settings"]),
        )

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_json(cls, text: str) -> Scene:
        return cls.from_dict(json.loads(text))

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(self.to_json())
        return path

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        return cls.from_json(Path(path).read_text())


def scene_rng(split: str, level: str, seed: int) -> np.random.Generator:
    return np.random.default_rng(
        np.random.SeedSequence([seed, zlib.crc32(split.encode()), zlib.crc32(level.encode())])
    )


class SceneGenerator:
    """Makes scenes of one split; every object it touches must belong to that split."""

    def __init__(
        self,
        split: str,
        *,
        table: TableSpec | None = None,
        rig: RigSpec | None = None,
        settings: GeneratorSettings | None = None,
    ) -> None:
        self.split = check_split(split)
        self.table = TableSpec() if table is None else table
        self.rig = RigSpec() if rig is None else rig
        self.settings = GeneratorSettings() if settings is None else settings

    def object(self, kind: str, seed: int, **overrides: Any) -> ObjectSpec:
        """An object of this generator's split (raises `SplitError` for any other)."""
        return ObjectSpec(kind, seed, self.split, **overrides)

    def generate(self, level: str, seed: int, objects: list[ObjectSpec] | None = None) -> Scene:
        scene, world = self.build(level, seed, objects)
        world.close()
        return scene

    def build(
        self, level: str, seed: int, objects: list[ObjectSpec] | None = None
    ) -> tuple[Scene, World]:
        """Generate a scene and keep its settled world (the caller closes it)."""
        if level not in CLUTTER_LEVELS:
            raise ValueError(
                f"unknown clutter level {level!r}; expected one of {list(CLUTTER_LEVELS)}"
            )
        check_scene_seed(self.split, seed)
        lo, hi = CLUTTER_LEVELS[level]
        rng = scene_rng(self.split, level, seed)
        if objects is None:
            kinds = self.settings.kinds
            objects = objects_for_split(
                self.split,
                rng,
                int(rng.integers(lo, hi + 1)),
                kinds=kinds,
                procedural_fraction=self.settings.procedural_fraction,
            )
        for spec in objects:
            if spec.split != self.split:
                raise SplitError(
                    f"a {self.split} generator was given {spec.name} from {spec.split}"
                )
        if not lo <= len(objects) <= hi:
            raise ValueError(f"{level} scenes hold {lo}–{hi} objects, got {len(objects)}")
        world = World(seed, self.table, time_step_s=self.settings.time_step_s)
        try:
            bodies = []
            for spec in objects:
                body = world.add_object(spec, [0.0, 0.0, self.table.top_z_m + 1.0])
                self._drop(world, body, rng)
                bodies.append(body)
                world.step(self.settings.drop_steps)
            world.settle(self.settings.settle_steps)
            for _ in range(self.settings.redrop_rounds):
                off = [b for b in bodies if not self.on_table(world, b)]
                if not off:
                    break
                for body in off:
                    self._drop(world, body, rng)
                world.settle(self.settings.settle_steps)
            for body in [b for b in bodies if not self.on_table(world, b)]:
                world.remove_object(body)  # rolled off despite re-drops: leave it out
            if not lo <= len(world.object_ids) <= hi:
                raise RuntimeError(
                    f"{self.split}/{level}/{seed}: only {len(world.object_ids)} "
                    "objects stayed on the table"
                )
            placed = []
            for body in world.object_ids:
                pose = world.pose(body)
                x, y, z = (float(v) for v in pose.position_m)
                qx, qy, qz, qw = (float(v) for v in pose.orientation_xyzw)
                placed.append(PlacedObject(world.objects[body].spec, (x, y, z), (qx, qy, qz, qw)))
            scene = Scene(
                self.split,
                level,
                seed,
                self.table,
                tuple(placed),
                tuple(make_rig(self.rig, self.table.top_z_m)),
                self.settings,
            )
        except BaseException:
            world.close()
            raise
        return scene, world

    def _drop(self, world: World, body: int, rng: np.random.Generator) -> None:
        """Random orientation and xy, just above everything already in the world."""
        half = self.settings.workspace_half_m
        orientation = random_quaternion_xyzw(rng)
        xy = rng.uniform(-half, half, size=2)
        world.set_pose(body, [xy[0], xy[1], 0.0], orientation)
        lo, _ = world.aabb(body)
        others = [world.aabb(b)[1][2] for b in world.object_ids if b != body]
        floor_z = max([self.table.top_z_m, *others])
        world.set_pose(
            body, [xy[0], xy[1], floor_z + self.settings.drop_gap_m - lo[2]], orientation
        )

    def on_table(self, world: World, body: int) -> bool:
        """Resting on the table top: centre above it and footprint centre within its edges."""
        lo, hi = world.aabb(body)
        centre_xy = 0.5 * (lo[:2] + hi[:2])
        return bool(
            world.pose(body).position_m[2] > self.table.top_z_m
            and lo[2] > self.table.top_z_m - 0.01
            and self.table.contains_xy(centre_xy)
        )


def generate_scene(split: str, level: str, seed: int, **kwargs: Any) -> Scene:
    """`SceneGenerator(split, **kwargs).generate(level, seed)`."""
    return SceneGenerator(split, **kwargs).generate(level, seed)


def load_scene_world(scene: Scene, *, gui: bool = False) -> World:
    """A fresh world with the scene's table and every object at its saved final pose."""
    world = World(scene.seed, scene.table, gui=gui, time_step_s=scene.settings.time_step_s)
    try:
        for placed in scene.objects:
            world.add_object(placed.spec, placed.position_m, placed.orientation_xyzw)
    except BaseException:
        world.close()
        raise
    return world
