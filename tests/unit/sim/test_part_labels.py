"""Rendered segmentation recovers object AND part; part ids map back to the right names."""

from __future__ import annotations

import numpy as np

from sim_harness.cameras import Camera, Intrinsics, backproject, look_at
from sim_harness.geometry import closest_point_on_mesh
from sim_harness.objects import ObjectSpec
from sim_harness.world import World


def test_mug_body_and_handle_pixels_carry_their_part_names() -> None:
    with World(seed=1) as world:
        body = world.add_object(ObjectSpec("mug", 21, "train"), [0.0, 0.0, 0.06])
        world.settle(240)
        # The handle sits on the mug's +x side: look at it from +x, +y, above.
        camera = Camera(
            "side",
            Intrinsics.from_fov(160, 120, 45.0),
            look_at(np.array([0.35, 0.2, 0.3]), np.array([0.0, 0.0, 0.05])),
        )
        frame = world.render(camera)
        labels = world.part_labels(frame)
        names = world.objects[body].part_names
        on_mug = frame.body_id == body
        seen = {names[i] for i in np.unique(labels[on_mug])}
        assert seen == {"body", "handle"}
        assert np.all(labels[~on_mug] == -1)

        # Each labelled pixel lies on the surface of the part its label names.
        mesh, vertex_part = world.object_mesh_world(body)
        for part, name in enumerate(names):
            mask = on_mug & (labels == part)
            points = backproject(frame.depth_m, camera.intrinsics, camera.T_world_camera, mask)
            part_mesh = mesh.submesh(
                [np.flatnonzero(vertex_part[mesh.faces[:, 0]] == part)], append=True
            )
            distance, _ = closest_point_on_mesh(points, part_mesh)
            assert np.mean(distance < 0.002) >= 0.99, name
