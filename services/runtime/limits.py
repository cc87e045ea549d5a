"""Size limits shared by the services, so that each refuses up front what a later one could
not serve (a client hears about its own field, not about a backend's internal one)."""

from __future__ import annotations

import numpy as np

from adavlg.codecs import InvalidArgumentError

# Largest per-axis extent (m) of a scene a request may describe: perception's workspace, the
# mapper's object and scene clouds. A tabletop arm reaches ~0.85 m (Franka, UR5), so what it
# can act on fits in ~1.7 m; the mapper's dense distance field grows with the cube of the
# extent (a 2 m cube at 6 mm voxels is ~41 M cells, ~330 MB).
MAX_SCENE_EXTENT_M = 2.0


def check_scene_extent(extent_m: np.ndarray, field: str, hint: str = "") -> None:
    """Refuse a per-axis extent [3] (m) beyond ``MAX_SCENE_EXTENT_M``, naming ``field``."""
    if np.max(extent_m) > MAX_SCENE_EXTENT_M:
        raise InvalidArgumentError.single(
            field, f"spans {np.array2string(np.asarray(extent_m), precision=3)} m (x, y, z); "
            f"each axis must be <= {MAX_SCENE_EXTENT_M} m{hint}")
