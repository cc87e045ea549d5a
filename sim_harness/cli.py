"""`adavlg sim scene` and `adavlg sim execute`: the harness from the command line."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from adavlg.v1 import types_pb2

if TYPE_CHECKING:  # the simulator loads (and prints its banner) only for a sim command
    from sim_harness.execution import GraspCommand
    from sim_harness.scenes import Scene


def cmd_scene(args: argparse.Namespace) -> int:
    """Scene JSON, per camera a PNG colour image, a ``.npy`` metric depth and camera JSON."""
    from PIL import Image

    from sim_harness.cameras import render
    from sim_harness.scenes import generate_scene, load_scene_world
    from sim_harness.splits import SplitError, check_scene_seed

    try:  # before any directory is made or physics is run
        check_scene_seed(args.split, args.seed)
    except SplitError as exc:
        raise SystemExit(f"--seed: {exc}") from None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise SystemExit(f"--out {out}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SystemExit(f"--out {out}: {exc.strerror or exc}") from None
    scene = generate_scene(args.split, args.level, args.seed)
    scene.save(out / "scene.json")
    world = load_scene_world(scene)
    try:
        cameras = []
        for cam in scene.cameras:
            frame = render(world.client_id, cam)
            Image.fromarray(frame.rgb).save(out / f"{cam.name}_color.png")
            np.save(out / f"{cam.name}_depth.npy", frame.depth_m)  # float32 m, 0 = no depth
            cameras.append(cam.to_dict())
        (out / "cameras.json").write_text(json.dumps(
            {"convention": "OpenCV camera axes (x right, y down, z forward); T_world_camera "
                           "4x4; depth in metres along the optical axis, 0 = missing",
             "cameras": cameras}, indent=2) + "\n")
    finally:
        world.close()
    kinds = ", ".join(o.spec.kind for o in scene.objects)
    print(f"{args.split} scene '{args.level}' seed {args.seed}: {len(scene.objects)} objects "
          f"({kinds}) -> {out}")
    return 0


class GraspFileError(ValueError):
    """A ``--grasp`` file that holds no usable grasp; the message says why."""


def load_grasp(path: Path) -> tuple[str, GraspCommand, np.ndarray]:
    """A grasp file: one ``HandGrasp`` as JSON (as POST /v1/grasps returns it) or protobuf
    JSON of ``adavlg.v1.HandGrasp``. Returns the hand, the command and the grasp's contact.
    Raises ``GraspFileError`` (unreadable, not JSON, no grasp, a field missing or
    malformed)."""
    from google.protobuf import json_format

    from sim_harness.execution import GraspCommand

    try:
        data: Any = json.loads(path.read_text())
    except OSError as exc:
        raise GraspFileError(exc.strerror or str(exc)) from None
    except ValueError as exc:
        raise GraspFileError(f"not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise GraspFileError(f"expected a JSON object (a grasp or a POST /v1/grasps answer), "
                             f"got {type(data).__name__}")
    if "grasps" in data:  # a whole PlanGraspOut / response: take the best grasp
        if not isinstance(data["grasps"], list) or not data["grasps"]:
            why = data.get("empty_reason") or data.get("emptyReason") or "not given"
            raise GraspFileError(f"the answer has no grasps (empty_reason: {why})")
        data = data["grasps"][0]
        if not isinstance(data, dict):
            raise GraspFileError("grasps[0] is not a JSON object")
    try:
        g = _hand_grasp(data, json_format)
    except KeyError as exc:
        raise GraspFileError(f"missing field {exc}") from None
    except (TypeError, ValueError, AttributeError, json_format.ParseError) as exc:
        raise GraspFileError(f"malformed grasp: {exc}") from None
    if not g.hand:
        raise GraspFileError("the grasp names no hand")
    try:
        command = GraspCommand.from_proto(g)
    except ValueError as exc:  # codecs' InvalidArgumentError names the pose field
        raise GraspFileError(str(exc)) from None
    c = g.source.contact_point_m
    return g.hand, command, np.array([c.x, c.y, c.z])


def _hand_grasp(data: dict[str, Any], json_format: Any) -> types_pb2.HandGrasp:
    if "T_world_base" in data:  # gateway HTTP schema
        g = types_pb2.HandGrasp(hand=data["hand"], grasp_type=data["grasp_type"],
                                joint_names=data["joint_names"],
                                joint_positions=data["joint_positions"],
                                preshape_joint_positions=data["preshape_joint_positions"])
        for field in ("base_pose", "pregrasp_pose"):
            pose = data[field]
            x, y, z, w = pose["orientation_xyzw"]
            getattr(g, field).CopyFrom(types_pb2.Pose(
                position_m=types_pb2.Vec3(**dict(zip("xyz", pose["position_m"], strict=True))),
                orientation=types_pb2.Quaternion(x=x, y=y, z=z, w=w)))
        cx, cy, cz = data["source"]["contact_point_m"]
        g.source.contact_point_m.CopyFrom(types_pb2.Vec3(x=cx, y=cy, z=cz))
        return g
    return json_format.ParseDict(data, types_pb2.HandGrasp())


def load_scene_or_exit(path: str, flag: str = "--scene") -> Scene:
    """The saved scene at ``path``, or one line naming ``flag`` and why it cannot be used."""
    from sim_harness.scenes import Scene

    try:
        return Scene.load(path)
    except OSError as exc:
        raise SystemExit(f"{flag} {path}: {exc.strerror or exc}") from None
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise SystemExit(f"{flag} {path}: not a scene written by `adavlg sim scene` "
                         f"({type(exc).__name__}: {exc})") from None


def cmd_execute(args: argparse.Namespace) -> int:
    from adavlg.client import AdavlgError, GatewayUnreachableError, GraspClient
    from services.runtime.config import gateway_http_url, service_addr
    from sim_harness.execution import HandAsset, execute_grasp
    from sim_harness.loop import target_body
    from sim_harness.scenes import load_scene_world

    scene = load_scene_or_exit(args.scene)
    try:
        hand, command, contact = load_grasp(Path(args.grasp))
    except GraspFileError as exc:
        raise SystemExit(f"--grasp {args.grasp}: {exc}") from None
    try:
        with GraspClient(gateway_http_url(), service_addr("gateway")) as client:
            asset = HandAsset.from_api(client.get_hand(hand))
    except GatewayUnreachableError as exc:
        raise SystemExit(f"sim execute: {exc} (is the stack up? `adavlg up`; "
                         "ADAVLG_GATEWAY_URL and ADAVLG_GATEWAY_ADDR set its addresses)") from None
    except AdavlgError as exc:
        if exc.status == 404:
            raise SystemExit(f"--grasp {args.grasp}: hand {hand!r}: {exc.detail}") from None
        raise SystemExit(f"sim execute: gateway answered {exc}") from None
    world = load_scene_world(scene)
    try:
        if args.target is not None and args.target not in world.object_ids:
            raise SystemExit(f"--target: {args.target} is not an object of this scene; its "
                             f"object body ids: {', '.join(map(str, world.object_ids))}")
        body = args.target if args.target is not None else target_body(world, contact)
        obstacles = [world.table_id, world.plane_id, *(b for b in world.object_ids if b != body)]
        result = execute_grasp(world.client_id, asset, command, body, obstacles)
    finally:
        world.close()
    print(json.dumps({"hand": hand, "grasp_type": command.grasp_type, "target_body": body,
                      "outcome": result.outcome, "lift_height_m": result.lift_height_m,
                      "displacement_m": result.displacement_m,
                      "rotation_deg": result.rotation_deg}, indent=2))
    return 0 if result.success else 1


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="harness: make scenes, execute grasps")
    ss = p.add_subparsers(dest="sim_command", required=True)
    s = ss.add_parser("scene", help="generate a scene and render its cameras")
    s.add_argument("--split", required=True, choices=["train", "validation", "heldout"])
    s.add_argument("--level", required=True, choices=["dense", "random", "loose"])
    s.add_argument("--seed", type=int, required=True)
    s.add_argument("--out", required=True)
    s.set_defaults(func=cmd_scene)
    e = ss.add_parser("execute", help="execute a grasp (JSON) in a saved scene")
    e.add_argument("--scene", required=True)
    e.add_argument("--grasp", required=True, help="HandGrasp JSON or a POST /v1/grasps answer")
    e.add_argument("--target", type=int, default=None,
                   help="target body id (default: the object nearest the grasp)")
    e.set_defaults(func=cmd_execute)
