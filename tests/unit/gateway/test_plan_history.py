"""Plan history: what the gateway keeps of each plan, how it prunes, and the recorder."""

from __future__ import annotations

import asyncio
import os
import sqlite3
import threading
import time
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest
from fastapi.testclient import TestClient
from prometheus_client import REGISTRY

from adavlg.v1 import grasp_pb2, types_pb2
from services.gateway.app import create_app
from services.gateway.backends import Backends
from services.gateway.compose import highlighted_instances
from services.gateway.history import PlanHistory, PlanRecord, SceneSnapshot
from services.gateway.replay import HandModels, PlanRecorder, history_from_env, render_viewer
from services.runtime.config import ConfigError
from tests.helpers import free_ports


def _record(request_id: str, size: int = 10, created: float = 1.0) -> PlanRecord:
    return PlanRecord(request_id=request_id, created_unix_s=created, hand="dh3",
                      mode="interface", n_grasps=2, request_pb=b"q" * size,
                      response_pb=b"r" * size, scene_npz=b"s" * size)


def test_records_round_trip_byte_exact_and_survive_reopening(tmp_path: Path) -> None:
    path = tmp_path / "h.sqlite3"
    history = PlanHistory(path)
    request = grasp_pb2.PlanGraspRequest(hand="allegro", table_z_m=0.1)
    response = grasp_pb2.PlanGraspResponse(request_id="abc", empty_reason="x")
    kept = PlanRecord("abc", 12.5, "allegro", "cluttered", 0, request.SerializeToString(),
                      response.SerializeToString(), b"\x00\x01")
    history.put(kept)
    history.close()
    again = PlanHistory(path)
    assert again.get("abc") == kept
    assert grasp_pb2.PlanGraspRequest.FromString(again.get("abc").request_pb) == request
    assert again.get("missing") is None


def test_keeps_the_newest_within_count_and_bytes(tmp_path: Path) -> None:
    history = PlanHistory(tmp_path / "h.sqlite3", keep=3, max_bytes=10_000)
    for i in range(5):
        history.put(_record(f"r{i}"))
    assert [s.request_id for s in history.recent(10)] == ["r4", "r3", "r2"]
    assert history.get("r1") is None
    # 3 x 3,000 bytes fit 10,000; the fourth pushes the oldest out.
    for i in range(4):
        history.put(_record(f"big{i}", size=1000))
    assert [s.request_id for s in history.recent(10)] == ["big3", "big2", "big1"]
    # A plan larger than the whole budget is still kept (alone): it is the one just answered.
    history.put(_record("huge", size=20_000))
    assert [s.request_id for s in history.recent(10)] == ["huge"]


def test_a_reused_request_id_keeps_both_and_reads_the_newest(tmp_path: Path) -> None:
    history = PlanHistory(tmp_path / "h.sqlite3")
    history.put(_record("same", created=1.0))
    history.put(_record("same", created=2.0))
    assert history.get("same").created_unix_s == 2.0
    assert len(history.recent(10)) == 2


def test_concurrent_writers_lose_nothing(tmp_path: Path) -> None:
    history = PlanHistory(tmp_path / "h.sqlite3", keep=1000)

    def write(k: int) -> None:
        for i in range(20):
            history.put(_record(f"t{k}-{i}"))

    threads = [threading.Thread(target=write, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(history.recent(1000)) == 80


def test_bad_limits_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="keep"):
        PlanHistory(tmp_path / "h.sqlite3", keep=0)


@pytest.mark.parametrize("with_colors", [True, False])
def test_scene_snapshot_round_trips(with_colors: bool) -> None:
    rng = np.random.default_rng(0)
    snap = SceneSnapshot(rng.normal(size=(50, 3)).astype(np.float32),
                         rng.integers(0, 255, (50, 3), dtype=np.uint8) if with_colors else None,
                         rng.integers(0, 3, 50).astype(np.int32), (1, 2))
    back = SceneSnapshot.from_npz(snap.to_npz())
    np.testing.assert_array_equal(back.points_m, snap.points_m)
    np.testing.assert_array_equal(back.instance_ids, snap.instance_ids)
    assert back.target_ids == (1, 2)
    if with_colors:
        np.testing.assert_array_equal(back.colors, snap.colors)
    else:
        assert back.colors is None


def _kept(result: str) -> float:
    return REGISTRY.get_sample_value("adavlg_plans_kept_total", {"result": result}) or 0.0


class _Planner:
    async def plan_with_scene(self, request: grasp_pb2.PlanGraspRequest,
                              ) -> tuple[grasp_pb2.PlanGraspResponse, SceneSnapshot]:
        response = grasp_pb2.PlanGraspResponse(request_id=request.hand + "-id",
                                               mode=grasp_pb2.GRASP_MODE_INTERFACE)
        response.grasps.add(hand=request.hand, grasp_type="Power", score=0.9)
        scene = SceneSnapshot(np.zeros((4, 3), np.float32), None, np.ones(4, np.int32), (1,))
        return response, scene


class _BrokenHistory(PlanHistory):
    def put(self, record: PlanRecord) -> None:
        raise OSError("disk full")


def test_recorder_answers_then_keeps_and_a_read_right_after_finds_it(tmp_path: Path) -> None:
    recorder = PlanRecorder(_Planner(), PlanHistory(tmp_path / "h.sqlite3"))  # type: ignore[arg-type]

    async def go() -> PlanRecord | None:
        response = await recorder.plan(grasp_pb2.PlanGraspRequest(hand="dh3"))
        assert response.grasps[0].score == pytest.approx(0.9)
        record = await recorder.get("dh3-id")  # no sleep: the pending write is awaited
        await recorder.close()
        return record

    ok_before = _kept("ok")
    record = asyncio.run(go())
    assert _kept("ok") == ok_before + 1
    assert record is not None and record.hand == "dh3" and record.mode == "interface"
    assert record.n_grasps == 1
    assert grasp_pb2.PlanGraspRequest.FromString(record.request_pb).hand == "dh3"
    assert SceneSnapshot.from_npz(record.scene_npz).target_ids == (1,)


def test_a_failed_write_never_fails_the_plan(tmp_path: Path) -> None:
    recorder = PlanRecorder(_Planner(), _BrokenHistory(tmp_path / "h.sqlite3"))  # type: ignore[arg-type]

    async def go() -> tuple[grasp_pb2.PlanGraspResponse, PlanRecord | None]:
        response = await recorder.plan(grasp_pb2.PlanGraspRequest(hand="dh3"))
        record = await recorder.get("dh3-id")
        await recorder.close()
        return response, record

    failed_before = _kept("failed")
    response, record = asyncio.run(go())
    assert len(response.grasps) == 1 and record is None
    assert _kept("failed") == failed_before + 1  # counted, for an alert on /metrics


def test_without_a_history_nothing_is_kept() -> None:
    recorder = PlanRecorder(_Planner(), None)  # type: ignore[arg-type]

    async def go() -> PlanRecord | None:
        await recorder.plan(grasp_pb2.PlanGraspRequest(hand="dh3"))
        return await recorder.get("dh3-id")

    assert asyncio.run(go()) is None


def test_an_unusable_history_file_is_a_config_error_naming_the_variable(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADAVLG_GATEWAY_HISTORY", str(tmp_path))  # a directory, not a file
    with pytest.raises(ConfigError, match="ADAVLG_GATEWAY_HISTORY="):
        history_from_env()
    monkeypatch.setenv("ADAVLG_GATEWAY_HISTORY", str(tmp_path / "h.sqlite3"))
    monkeypatch.setenv("ADAVLG_GATEWAY_HISTORY_KEEP", "0")
    with pytest.raises(ConfigError, match="KEEP"):
        history_from_env()
    monkeypatch.setenv("ADAVLG_GATEWAY_HISTORY", "")
    assert history_from_env() is None


def test_the_viewer_of_a_kept_plan_without_its_hand_still_shows_scene_and_frames() -> None:
    response = grasp_pb2.PlanGraspResponse(request_id="v1", mode=grasp_pb2.GRASP_MODE_INTERFACE)
    g = response.grasps.add(hand="gone", grasp_type="Palmar_Pinch", score=0.7)
    g.base_pose.orientation.w = 1.0
    g.source.approach.z = -1.0
    scene = SceneSnapshot(np.random.default_rng(0).normal(size=(30, 3)).astype(np.float32),
                          None, np.ones(30, np.int32), (1,))
    record = PlanRecord("v1", 0.0, "gone", "interface", 1, b"", response.SerializeToString(),
                        scene.to_npz())
    page = render_viewer(record, None, top=5, note="hand not drawn: the mapper answered "
                                                   "NOT_FOUND")
    assert "Palmar_Pinch" in page and "hand not drawn: the mapper answered NOT_FOUND" in page
    assert "<canvas" in page


def test_pruned_plans_leave_no_files_and_lost_files_read_as_missing(tmp_path: Path) -> None:
    history = PlanHistory(tmp_path / "h.sqlite3", keep=2)
    for i in range(5):
        history.put(_record(f"r{i}", size=100))
    assert len(list(history.blob_dir.iterdir())) == 2 * 2  # request + scene per kept plan
    key = history._db.execute("SELECT blob_key FROM plans WHERE request_id = 'r4'").fetchone()[0]
    (history.blob_dir / f"{key}.request").write_bytes(b"short")  # a crash cut the file
    assert history.get("r4") is None
    (history.blob_dir / f"{key}.scene").unlink()
    assert history.get("r4") is None and history.get("r3") is not None


def test_interrupted_writes_are_cleaned_up_once_old(tmp_path: Path) -> None:
    history = PlanHistory(tmp_path / "h.sqlite3")
    history.put(_record("kept"))
    history.close()
    blobs = tmp_path / "h.sqlite3.blobs"
    old, young = blobs / "deadbeef.request", blobs / ".cafe.scene.tmp"
    old.write_bytes(b"x")
    young.write_bytes(b"y")
    os.utime(old, (1.0, 1.0))  # written long ago, never recorded
    reopened = PlanHistory(tmp_path / "h.sqlite3")
    assert not old.exists() and young.exists()  # young: maybe another gateway's write
    assert reopened.get("kept") is not None


def test_a_failed_insert_leaves_no_files(tmp_path: Path) -> None:
    history = PlanHistory(tmp_path / "h.sqlite3")
    with pytest.raises(sqlite3.Error):
        history.put(PlanRecord(None, 0.0, "a", "b", 0, b"q", b"r", b"s"))  # type: ignore[arg-type]
    assert list(history.blob_dir.iterdir()) == []


def test_a_history_file_of_another_schema_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "h.sqlite3"
    PlanHistory(path).close()
    db = sqlite3.connect(path)
    db.execute("PRAGMA user_version=99")
    db.close()
    with pytest.raises(sqlite3.DatabaseError, match="schema 99"):
        PlanHistory(path)


def test_the_viewer_highlights_what_the_robot_would_pick() -> None:
    best = types_pb2.HandGrasp(grasp_type="Power")
    best.source.instance_id = 7
    other = types_pb2.HandGrasp(grasp_type="Power")
    other.source.instance_id = 3
    assert highlighted_instances([3, 7, 9], [best, other]) == [7]  # no target: the best's
    assert highlighted_instances([3], [best]) == [3]  # the requested object
    assert highlighted_instances([3, 7], []) == [3, 7]  # nothing planned: all considered


class _SlowHistory(PlanHistory):
    """Writes wait for ``release``: a plan whose write is still in flight."""

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        self.release = threading.Event()

    def put(self, record: PlanRecord) -> None:
        self.release.wait(10)
        super().put(record)


def test_a_reader_that_gives_up_does_not_cancel_the_write(tmp_path: Path) -> None:
    history = _SlowHistory(tmp_path / "h.sqlite3")
    recorder = PlanRecorder(_Planner(), history)  # type: ignore[arg-type]

    async def go() -> PlanRecord | None:
        await recorder.plan(grasp_pb2.PlanGraspRequest(hand="dh3"))
        impatient = asyncio.ensure_future(recorder.get("dh3-id"))
        await asyncio.sleep(0.05)
        impatient.cancel()  # a GetPlan deadline, or the server stopping
        await asyncio.gather(impatient, return_exceptions=True)
        history.release.set()
        record = await recorder.get("dh3-id")  # still waits for the write, then finds it
        await recorder.close()
        return record

    assert asyncio.run(go()) is not None


def test_a_writer_that_falls_behind_drops_plans_instead_of_hoarding_them(
        tmp_path: Path) -> None:
    history = _SlowHistory(tmp_path / "h.sqlite3")
    recorder = PlanRecorder(_Planner(), history, max_pending=1)  # type: ignore[arg-type]
    dropped = _kept("dropped")

    async def go() -> None:
        await recorder.plan(grasp_pb2.PlanGraspRequest(hand="dh3"))
        response = await recorder.plan(grasp_pb2.PlanGraspRequest(hand="allegro"))
        assert response.grasps  # answered all the same
        history.release.set()
        await recorder.close()

    asyncio.run(go())
    assert _kept("dropped") == dropped + 1
    assert [s.request_id for s in PlanHistory(tmp_path / "h.sqlite3").recent(5)] == ["dh3-id"]


def test_a_kept_plan_of_a_non_latin_hand_is_served_and_its_viewer_says_the_mapper_is_down(
        tmp_path: Path) -> None:
    backends = Backends({n: f"127.0.0.1:{p}" for n, p in zip(
        ("perception", "reasoner", "mapper", "scorer", "tracker"), free_ports(5), strict=True)})
    response = grasp_pb2.PlanGraspResponse(request_id="u1")
    scene = SceneSnapshot(np.zeros((3, 3), np.float32), None, np.ones(3, np.int32), (1,))
    with TestClient(create_app(backends=backends, serve_grpc=False)) as client:
        client.app.state.recorder.history.put(PlanRecord(  # type: ignore[attr-defined]
            "u1", 0.0, "手", "interface", 0, b"", response.SerializeToString(), scene.to_npz()))
        kept = client.get("/v1/grasps/u1")
        assert kept.status_code == 200  # was a 500: headers are Latin-1 only
        assert unquote(kept.headers["x-adavlg-hand"]) == "手"
        page = client.get("/v1/grasps/u1/viewer")
        assert page.status_code == 200 and "hand not drawn: the mapper answered" in page.text


def test_a_hand_model_is_built_once_however_many_viewers_ask_at_once(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import services.hands.model as model_module  # torch: only this test needs it

    built: list[str] = []

    def slow_build(urdf: str, spec: str, directory: Path, with_tables: bool = True) -> object:
        time.sleep(0.05)
        built.append(urdf)
        return object()

    monkeypatch.setattr(model_module, "model_from_text", slow_build)
    models = HandModels()
    threads = [threading.Thread(target=models.get, args=("urdf", "spec")) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert built == ["urdf"]
