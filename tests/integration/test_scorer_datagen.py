"""`adavlg scorer gen-data` is resumable: killed mid-run, a rerun finishes the missing shards
without repeating or rewriting the finished ones."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import ROOT

pytest.importorskip("ray")


def _gen(out: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "services.cli", "scorer", "gen-data", "--hands", "parallel",
           "--trials", "8", "--per-shard", "2", "--workers", "1", "--split", "train",
           "--seed", "7", "--out", str(out)]
    return subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL,
                            env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"})


def _records(out: Path) -> list[dict]:
    return [json.loads(line) for p in sorted(out.glob("parallel/shard_*.jsonl"))
            for line in p.read_text().splitlines()]


def test_killed_gen_data_resumes_without_duplicates(tmp_path: Path) -> None:
    out = tmp_path / "data"
    proc = _gen(out)
    deadline = time.monotonic() + 240
    while not list(out.glob("parallel/shard_*.jsonl")):
        assert proc.poll() is None, "gen-data exited before writing a shard"
        assert time.monotonic() < deadline, "no shard within 240 s"
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)  # the whole process group: driver and Ray workers
    proc.wait(timeout=30)
    first = {p.name: p.read_bytes() for p in out.glob("parallel/shard_*.jsonl")}
    assert 1 <= len(first) < 4

    proc = _gen(out)
    stdout, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0
    stats = json.loads(stdout)
    assert stats["shards"] == 4 - len(first)  # only the missing shards ran
    for name, content in first.items():  # finished shards were left untouched
        assert (out / "parallel" / name).read_bytes() == content
    assert not list(out.glob("parallel/*.tmp"))  # a shard killed mid-write was redone
    recs = _records(out)
    keys = [(r["object_seed"], tuple(map(tuple, r["T_world_base"])), r["grasp_type"])
            for r in recs]
    assert len(recs) == len(set(keys)) and 4 <= len(recs) <= 8


def test_replay_gives_a_label_per_trial_and_a_hand_moved_off_the_object_fails() -> None:
    from services.scorer.datagen import replay_object, run_shard

    recs = [r for r in run_shard("parallel", 0, 4, 3, "train") if r["label"] == 1][:2]
    assert recs, "no stable trial to replay"
    again = replay_object(recs)
    assert len(again) == len(recs) and set(again) <= {0, 1}
    assert replay_object(recs, jitter_m=0.15) == [0] * len(recs)  # closes on air
    # The executor's options reach every replayed trial: frictionless fingers drop it.
    from services.scorer.datagen import replay_outcomes
    from sim_harness.execution import ExecutionOptions

    slippery = replay_outcomes(recs, options=ExecutionOptions(hand_friction=0.0))
    assert [o.label for o in slippery] == [0] * len(recs)


def test_clutter_trials_record_their_neighbours_and_reproduce() -> None:
    """A clutter shard's target stands among other training objects; each record keeps them,
    so the HOI can re-render what the cameras saw, and the shard is a pure function."""
    from services.scorer.datagen import CLUTTER_TRIAL_LEVELS, run_shard
    from sim_harness.splits import object_split

    recs = run_shard("parallel", 0, 2, 0, "train", scenes="clutter")
    assert recs, "no candidate in the clutter shard"
    assert {r["scene_level"] for r in recs} <= set(CLUTTER_TRIAL_LEVELS)
    neighbours = recs[0]["neighbours"]
    assert neighbours and all(r["neighbours"] == neighbours for r in recs)
    assert {object_split(n["kind"], n["seed"]) for n in neighbours} == {"train"}
    # the target is not its own neighbour
    assert recs[0]["object_position_m"] not in [n["position_m"] for n in neighbours]
    again = run_shard("parallel", 0, 2, 0, "train", scenes="clutter")
    assert [(r["label"], r["T_world_base"]) for r in again] == \
        [(r["label"], r["T_world_base"]) for r in recs]


def test_a_listed_object_is_the_shards_object() -> None:
    from services.scorer.datagen import run_shard
    from sim_harness.splits import SplitError

    recs = run_shard("parallel", 0, 2, 0, "train", candidates_from="mesh", obj=("box", 17))
    assert recs and {(r["object_kind"], r["object_seed"]) for r in recs} == {("box", 17)}
    with pytest.raises(SplitError):  # a validation object never reaches a training shard
        run_shard("parallel", 0, 2, 0, "train", obj=("box", 10_017))


@pytest.mark.parametrize("flags, names", [
    (["--hands", "parallel,robotiq"], "unknown hand(s) robotiq"),
    (["--per-shard", "0"], "--per-shard must be at least 1"),
    (["--objects", "box:3", "--trials", "5"], "drop --trials"),
    (["--objects", "random_urdf:850"], "belongs to split 'validation'"),
])
def test_bad_gen_data_flags_stop_before_any_trial(tmp_path: Path, flags: list[str],
                                                  names: str) -> None:
    out = tmp_path / "data"
    done = subprocess.run([sys.executable, "-m", "services.cli", "scorer", "gen-data", *flags,
                           "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode != 0 and names in done.stderr
    assert not out.exists()  # nothing written, no Ray started


def test_a_cluster_runs_the_shards_only_when_every_node_holds_the_same_trial_code(
        tmp_path: Path) -> None:
    """`--address`: a head started apart (its own cwd and hands directory) runs the shards;
    a hand whose files differ on the node stops the run before any shard, naming the hand."""
    import shutil
    import tempfile

    from services.hands.registry import BUILTIN_DIR
    from tests.helpers import free_ports

    driver_hands, node_hands = tmp_path / "driver_hands", tmp_path / "node_hands"
    for root, extra in ((driver_hands, ""), (node_hands, "edited on the node")):
        shutil.copytree(BUILTIN_DIR / "parallel", root / "parallel")
        (root / "twin").mkdir()  # listed (URDF + spec), never loaded: refused before that
        (root / "twin" / "hand.urdf").write_text("<robot name='twin'/>" + extra)
        (root / "twin" / "spec.yaml").write_text("name: twin\n")
    (port,) = free_ports(1)
    ray_env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}
    temp_dir = tempfile.mkdtemp(prefix="adavlg-ray-", dir="/tmp")  # short: Ray's sockets
    head = subprocess.Popen(
        [str(Path(sys.executable).with_name("ray")), "start", "--head", "--block",
         f"--port={port}", "--num-cpus=1", "--include-dashboard=false",
         f"--temp-dir={temp_dir}"], cwd=tmp_path, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**ray_env, "ADAVLG_HANDS_DIR": str(node_hands)})
    try:
        def gen(hands: str) -> subprocess.CompletedProcess:
            return subprocess.run(
                [sys.executable, "-m", "services.cli", "scorer", "gen-data", "--hands", hands,
                 "--trials", "2", "--per-shard", "2", "--split", "train", "--seed", "7",
                 "--address", f"127.0.0.1:{port}", "--out", str(tmp_path / "data")],
                cwd=ROOT, capture_output=True, text=True, timeout=300,
                env={**ray_env, "ADAVLG_HANDS_DIR": str(driver_hands)})

        deadline = time.monotonic() + 120
        while (done := gen("parallel")).returncode != 0 and "no Ray head" in done.stderr:
            assert time.monotonic() < deadline, "the Ray head did not come up"
            time.sleep(1)
        assert done.returncode == 0, done.stderr[-2000:]
        stats = json.loads(done.stdout)
        assert stats["shards"] == 1 and 0 <= stats["short_shards"] <= 1
        assert len(list((tmp_path / "data" / "parallel").glob("shard_*.jsonl"))) == 1

        refused = gen("twin")
        assert refused.returncode != 0 and "differs in hand twin" in refused.stderr
        assert not (tmp_path / "data" / "twin").exists()  # nothing written
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        head.wait(timeout=60)
        shutil.rmtree(temp_dir, ignore_errors=True)
