"""TrackerService.Track driven in-process: what a stream must start with, what is refused
(naming the field), the answer at t = 0, and latest-frame-wins under a slow frame."""

from __future__ import annotations

import asyncio
import itertools
import threading
from collections.abc import AsyncIterator, Iterator

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from adavlg.client import camera_view
from adavlg.codecs import InvalidArgumentError, matrix_to_pose, poses_to_matrices, to_ndarray
from adavlg.v1 import tracker_pb2 as pb
from adavlg.v1 import types_pb2
from services.perception.features import Backbone
from services.tracker.core import se3
from services.tracker.server import TrackerServicer


class _Context:
    """Track never touches its context; anything it would call fails loudly."""


@pytest.fixture(scope="module")
def servicer() -> Iterator[TrackerServicer]:
    threads = torch.get_num_threads()
    s = TrackerServicer()
    asyncio.run(s.load())
    torch.set_num_threads(threads)  # load() pins the process to one thread: undo for others
    yield s


def _grasps() -> list[types_pb2.HandGrasp]:
    rng = np.random.default_rng(3)
    out = []
    for k in range(3):
        T = se3(Rotation.from_rotvec(rng.normal(size=3)).as_matrix(),
                np.array([0.02 * k, 0.01, 0.1]))
        g = types_pb2.HandGrasp(hand="parallel", grasp_type="Pinch", width_m=0.03 + 0.01 * k,
                                base_pose=matrix_to_pose(T), score=0.9 - 0.1 * k,
                                joint_names=["finger"], joint_positions=[0.01 * k])
        g.source.instance_id = 2
        if k != 1:  # one grasp without a pre-grasp: its answer has none either
            T_pre = T.copy()
            T_pre[:3, 3] -= 0.1 * T[:3, 2]
            g.pregrasp_pose.CopyFrom(matrix_to_pose(T_pre))
        out.append(g)
    return out


def _init(n_points: int = 60, dim: int | None = None, descriptors: bool = True) -> pb.TrackInit:
    rng = np.random.default_rng(0)
    pts = (np.array([0.0, 0.0, 0.05]) + rng.uniform(-0.02, 0.02, (n_points, 3)))
    init = pb.TrackInit(grasps=_grasps())
    init.target.points_m.CopyFrom(to_ndarray(pts, np.float32))
    if descriptors:
        d = rng.normal(size=(n_points, dim or 32))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        init.target.descriptors.CopyFrom(to_ndarray(d, np.float32))
    return init


def _views() -> list[types_pb2.CameraView]:
    """An empty table (z = 0) seen from 0.7 m straight above."""
    h, w = 96, 128
    K = np.array([[120.0, 0.0, w / 2], [0.0, 120.0, h / 2], [0.0, 0.0, 1.0]])
    T = se3(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 0.7]))
    rgb = np.random.default_rng(1).integers(0, 255, (h, w, 3), dtype=np.uint8)
    return [camera_view(np.full((h, w), 0.7, np.float32), K, T, rgb=rgb)]


def _frame(seq: int) -> pb.TrackRequest:
    return pb.TrackRequest(frame=pb.TrackFrame(seq=seq, views=_views()))


async def _iterate(messages: list[pb.TrackRequest]) -> AsyncIterator[pb.TrackRequest]:
    for m in messages:
        yield m


async def _collect(servicer: TrackerServicer, messages: list[pb.TrackRequest],
                   answers: list[pb.TrackResponse]) -> None:
    async for r in servicer.Track(_iterate(messages), _Context()):
        answers.append(r)


def _refusal(servicer: TrackerServicer, messages: list[pb.TrackRequest],
             ) -> tuple[InvalidArgumentError, list[pb.TrackResponse]]:
    answers: list[pb.TrackResponse] = []
    with pytest.raises(InvalidArgumentError) as err:
        asyncio.run(_collect(servicer, messages, answers))
    return err.value, answers


def test_a_stream_must_start_with_init(servicer: TrackerServicer) -> None:
    err, answers = _refusal(servicer, [_frame(1), pb.TrackRequest(init=_init())])
    assert [v.field for v in err.violations] == ["init"]
    assert answers == []
    err, _ = _refusal(servicer, [])  # an empty stream too
    assert [v.field for v in err.violations] == ["init"]
    err, _ = _refusal(servicer, [pb.TrackRequest()])  # neither init nor frame
    assert [v.field for v in err.violations] == ["init"]


def test_a_target_of_five_points_is_refused(servicer: TrackerServicer) -> None:
    err, answers = _refusal(servicer, [pb.TrackRequest(init=_init(5))])
    assert [v.field for v in err.violations] == ["init.target.points_m"]
    assert "5" in err.violations[0].description and answers == []
    no_target = pb.TrackInit(scene_id="abc", grasps=_grasps())
    err, _ = _refusal(servicer, [pb.TrackRequest(init=no_target)])
    assert [v.field for v in err.violations] == ["init.target.points_m"]


def test_descriptors_of_the_wrong_width_are_refused(servicer: TrackerServicer) -> None:
    assert servicer.backbone is not None
    for dim in (servicer.backbone.dim + 1, 3):
        err, answers = _refusal(servicer, [pb.TrackRequest(init=_init(dim=dim))])
        assert len(err.violations) == 1 and answers == []
        assert err.violations[0].field.startswith("init.target.descriptors"), err
    # One descriptor row too few is a shape error as well.
    init = _init()
    d = np.ones((59, servicer.backbone.dim), np.float32)
    init.target.descriptors.CopyFrom(to_ndarray(d))
    err, _ = _refusal(servicer, [pb.TrackRequest(init=init)])
    assert err.violations[0].field.startswith("init.target.descriptors")


def test_an_init_after_init_is_refused_naming_its_position(servicer: TrackerServicer) -> None:
    init = pb.TrackRequest(init=_init())
    err, answers = _refusal(servicer, [init, init])
    assert [v.field for v in err.violations] == ["messages[1]"]
    assert [a.state for a in answers] == [pb.TRACK_STATE_INITIALIZED]
    # Counted from the init: the third message is messages[2].
    err, _ = _refusal(servicer, [init, _frame(1), init])
    assert [v.field for v in err.violations] == ["messages[2]"]


def test_the_first_answer_is_initialized_with_the_grasps_unchanged(
        servicer: TrackerServicer) -> None:
    answers: list[pb.TrackResponse] = []
    asyncio.run(_collect(servicer, [pb.TrackRequest(init=_init())], answers))
    assert len(answers) == 1
    (first,) = answers
    assert first.state == pb.TRACK_STATE_INITIALIZED and first.seq == 0
    assert first.confidence == 1.0 and first.dropped_frames == 0
    np.testing.assert_allclose(poses_to_matrices([first.object_motion])[0], np.eye(4),
                               atol=1e-12)
    sent = _grasps()
    assert len(first.grasps) == len(sent)
    for got, want in zip(first.grasps, sent, strict=True):
        np.testing.assert_allclose(poses_to_matrices([got.base_pose])[0],
                                   poses_to_matrices([want.base_pose])[0], atol=1e-9)
        assert got.HasField("pregrasp_pose") == want.HasField("pregrasp_pose")
        if want.HasField("pregrasp_pose"):
            np.testing.assert_allclose(poses_to_matrices([got.pregrasp_pose])[0],
                                       poses_to_matrices([want.pregrasp_pose])[0], atol=1e-9)
        # Everything but the poses is the plan's grasp as it was.
        assert (got.hand, got.grasp_type, got.width_m, got.score, list(got.joint_positions),
                got.source.instance_id) == (want.hand, want.grasp_type, want.width_m,
                                            want.score, list(want.joint_positions),
                                            want.source.instance_id)


def test_without_descriptors_or_reference_views_the_first_frame_is_t0(
        servicer: TrackerServicer) -> None:
    answers: list[pb.TrackResponse] = []
    asyncio.run(_collect(servicer, [pb.TrackRequest(init=_init(descriptors=False)),
                                    _frame(7)], answers))
    assert [(a.seq, a.state) for a in answers] == [(0, pb.TRACK_STATE_INITIALIZED),
                                                   (7, pb.TRACK_STATE_INITIALIZED)]


class _GatedBackbone:
    """The servicer's backbone, held on its first call until the test opens the gate: frame
    1 is then 'slow', and the frames sent meanwhile queue up."""

    def __init__(self, inner: Backbone) -> None:
        self.inner = inner
        self.name, self.dim = inner.name, inner.dim
        self.entered = threading.Event()
        self.gate = threading.Event()

    def __call__(self, rgb: np.ndarray) -> torch.Tensor:
        self.entered.set()
        assert self.gate.wait(timeout=60), "the test never opened the gate"
        return self.inner(rgb)


def test_the_latest_frame_wins_and_dropped_frames_are_counted(
        servicer: TrackerServicer, monkeypatch: pytest.MonkeyPatch) -> None:
    assert servicer.backbone is not None
    gated = _GatedBackbone(servicer.backbone)
    monkeypatch.setattr(servicer, "backbone", gated)
    queue: asyncio.Queue[pb.TrackRequest | None]
    handed: list[int] = []  # seqs the servicer has finished taking from the stream

    async def requests() -> AsyncIterator[pb.TrackRequest]:
        while (item := await queue.get()) is not None:
            yield item
            if item.WhichOneof("message") == "frame":
                handed.append(item.frame.seq)  # resumed: the servicer wants the next one

    async def until(predicate) -> None:
        for _ in range(6000):
            if predicate():
                return
            await asyncio.sleep(0.005)
        raise AssertionError("timed out")

    async def run() -> list[pb.TrackResponse]:
        nonlocal queue
        queue = asyncio.Queue()
        stream = servicer.Track(requests(), _Context())
        await queue.put(pb.TrackRequest(init=_init()))
        answers = [await anext(stream)]
        await queue.put(_frame(1))
        pending = asyncio.ensure_future(anext(stream))  # frame 1 is taken and held
        await asyncio.to_thread(gated.entered.wait, 60)
        for seq in range(2, 6):  # four frames arrive while frame 1 is processed
            await queue.put(_frame(seq))
        await until(lambda: handed[-1:] == [5])
        gated.gate.set()
        answers.append(await pending)
        await queue.put(_frame(6))
        await queue.put(_frame(7))
        await queue.put(None)
        answers.extend([r async for r in stream])
        return answers

    answers = asyncio.run(run())
    seqs = [a.seq for a in answers]
    assert seqs[:3] == [0, 1, 5], seqs
    assert answers[1].dropped_frames == 0
    assert answers[2].dropped_frames == 3  # 2, 3, 4 superseded by 5
    assert all(b > a for a, b in itertools.pairwise(seqs)), seqs
    assert seqs[-1] == 7  # the last frame sent is always answered
    assert sum(a.dropped_frames for a in answers) == 7 - (len(answers) - 1)
    assert all(a.state != pb.TRACK_STATE_UNSPECIFIED for a in answers)


def test_an_inverted_workspace_is_refused(servicer: TrackerServicer) -> None:
    init = _init()
    init.workspace.min_m.CopyFrom(types_pb2.Vec3(x=0.5, y=-0.3, z=0.0))
    init.workspace.max_m.CopyFrom(types_pb2.Vec3(x=0.1, y=0.3, z=0.4))
    err, answers = _refusal(servicer, [pb.TrackRequest(init=init)])
    assert [v.field for v in err.violations] == ["init.workspace"] and answers == []
