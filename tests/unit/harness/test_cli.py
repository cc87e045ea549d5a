"""`adavlg sim scene|execute` and `python -m sim_harness`: a bad flag, a bad file or a gateway
that is down is one line naming the flag (or the address), before any physics is run."""

from __future__ import annotations

import json
import socket
from pathlib import Path
from typing import Any

import pytest
from google.protobuf import json_format

from adavlg.client import AdavlgError, GraspClient
from adavlg.v1 import types_pb2
from services.cli import main
from sim_harness import __main__ as harness_main
from sim_harness.cli import GraspFileError, load_grasp
from sim_harness.scenes import generate_scene

SCENE_ARGS = ["sim", "scene", "--split", "heldout", "--level", "loose"]


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _grasp(hand: str = "parallel") -> dict[str, Any]:
    g = types_pb2.HandGrasp(hand=hand, grasp_type="Prismatic_2_Finger")
    for pose in (g.base_pose, g.pregrasp_pose):
        pose.orientation.w = 1.0
    g.source.contact_point_m.z = 0.8
    return json_format.MessageToDict(g)


@pytest.fixture(scope="module")
def scene_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("scene") / "scene.json"
    generate_scene("heldout", "loose", 1000003).save(path)
    return path


def test_scene_seed_outside_the_split_is_one_line_and_makes_no_directory(tmp_path: Path) -> None:
    # Used to be a SplitError traceback, after --out had been created.
    out = tmp_path / "out"
    with pytest.raises(SystemExit, match="--seed: scene seed 1 is not allowed for split "
                                         "'heldout'"):
        main([*SCENE_ARGS, "--seed", "1", "--out", str(out)])
    assert not out.exists()


def test_scene_out_that_is_a_file_is_one_line(tmp_path: Path) -> None:
    # Used to be a FileExistsError / NotADirectoryError traceback.
    afile = tmp_path / "afile"
    afile.write_text("x")
    with pytest.raises(SystemExit, match=r"--out .*afile: exists and is not a directory"):
        main([*SCENE_ARGS, "--seed", "1000003", "--out", str(afile)])
    with pytest.raises(SystemExit, match=r"--out .*afile/sub: Not a directory"):
        main([*SCENE_ARGS, "--seed", "1000003", "--out", str(afile / "sub")])


@pytest.mark.parametrize("content, message", [
    (None, "--scene .*none.json: No such file or directory"),
    ("nope", "--scene .*: not a scene written by `adavlg sim scene` .*JSONDecodeError"),
    ('{"convention": "OpenCV", "cameras": []}', "--scene .*: not a scene written by"),
    ("[1, 2]", "--scene .*: not a scene written by"),
])
def test_execute_names_a_scene_file_it_cannot_use(
        tmp_path: Path, content: str | None, message: str) -> None:
    # Used to be a FileNotFoundError / JSONDecodeError / ValueError traceback.
    path = tmp_path / "none.json"
    if content is not None:
        path.write_text(content)
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps(_grasp()))
    with pytest.raises(SystemExit, match=message):
        main(["sim", "execute", "--scene", str(path), "--grasp", str(grasp)])


def _bad_quaternion() -> dict[str, Any]:
    g = _grasp()
    g["basePose"]["orientation"] = {"w": 0.0}
    return g


@pytest.mark.parametrize("content, message", [
    (None, "No such file or directory"),
    ("not json", "not JSON: "),
    ("[1]", "expected a JSON object .* got list"),
    ({"grasps": [], "empty_reason": "no objects on the table"},
     r"the answer has no grasps \(empty_reason: no objects on the table\)"),
    ({"T_world_base": 1}, "missing field 'hand'"),
    ({"hand": "parallel", "no_such_field": 1}, "malformed grasp: .*no_such_field"),
    ({"graspType": "x"}, "the grasp names no hand"),
    (_bad_quaternion(), "base_pose.orientation: quaternion norm 0.000000 is not 1"),
])
def test_load_grasp_says_why_a_file_holds_no_grasp(
        tmp_path: Path, content: Any, message: str) -> None:
    # Used to be: IndexError (empty answer), KeyError, AttributeError on a list, ParseError,
    # or codecs' InvalidArgumentError raised as a traceback from GraspCommand.from_proto.
    path = tmp_path / "grasp.json"
    if content is not None:
        path.write_text(content if isinstance(content, str) else json.dumps(content))
    with pytest.raises(GraspFileError, match=message):
        load_grasp(path)


def test_execute_names_the_grasp_flag(scene_path: Path, tmp_path: Path) -> None:
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps({"grasps": []}))
    with pytest.raises(SystemExit, match=r"--grasp .*g.json: the answer has no grasps"):
        main(["sim", "execute", "--scene", str(scene_path), "--grasp", str(grasp)])


def test_execute_against_a_gateway_that_is_down_names_its_address(
        scene_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Used to be an httpx.ConnectError traceback.
    url = f"http://127.0.0.1:{_closed_port()}"
    monkeypatch.setenv("ADAVLG_GATEWAY_URL", url)
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps(_grasp()))
    with pytest.raises(SystemExit, match=f"sim execute: UNAVAILABLE: gateway HTTP {url}/v1/"
                                         "hands/parallel unreachable.*is the stack up"):
        main(["sim", "execute", "--scene", str(scene_path), "--grasp", str(grasp)])


def _hands(monkeypatch: pytest.MonkeyPatch, answer: Any) -> None:
    def get_hand(self: GraspClient, name: str) -> dict[str, Any]:
        if isinstance(answer, Exception):
            raise answer
        return answer

    monkeypatch.setattr(GraspClient, "get_hand", get_hand)


def test_execute_of_a_grasp_for_a_hand_the_gateway_lacks_names_the_hand(
        scene_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Used to be an AdavlgError traceback.
    _hands(monkeypatch, AdavlgError(404, "unknown hand 'nohand'; known: allegro", "r1"))
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps(_grasp("nohand")))
    with pytest.raises(SystemExit, match=r"--grasp .*: hand 'nohand': unknown hand 'nohand'"):
        main(["sim", "execute", "--scene", str(scene_path), "--grasp", str(grasp)])


def test_execute_target_that_is_not_an_object_is_one_line(
        scene_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Used to run the grasp against body 999 (a pybullet error deep in execution).
    from services.hands.registry import load_hand

    hand = load_hand("parallel")
    _hands(monkeypatch, {"name": "parallel", "urdf": hand.urdf_text,
                         "spec_yaml": hand.spec_text})
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps(_grasp()))
    with pytest.raises(SystemExit, match="--target: 999 is not an object of this scene; its "
                                         "object body ids: "):
        main(["sim", "execute", "--scene", str(scene_path), "--grasp", str(grasp),
              "--target", "999"])


def test_harness_entry_against_a_gateway_that_is_down_names_it(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    # Used to print "harness: gateway not ready, down: []".
    url = f"http://127.0.0.1:{_closed_port()}"
    monkeypatch.setenv("ADAVLG_GATEWAY_URL", url)
    assert harness_main.main(ready_timeout_s=0.3) == 1
    err = capsys.readouterr().err
    assert f"harness: gateway {url} not ready after 0.3 s: " in err and url in err.split(": ", 1)[1]
    assert "down: []" not in err
