"""`adavlg bench` flags that would point a benchmark at the wrong objects stop it first."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.cli import main


@pytest.mark.parametrize("split", ["validation", "heldout"])
def test_type_priors_refuse_objects_outside_training(split: str, tmp_path: Path) -> None:
    # The priors rank served candidates: measured on evaluation objects they would leak them
    # into the product. Refused before any stack starts or file is written.
    out = tmp_path / "priors.json"
    with pytest.raises(SystemExit, match=f"--split {split}: .*training objects only"):
        main(["bench", "type-priors", "--split", split, "--out", str(out)])
    assert not out.exists()


@pytest.mark.parametrize("argv, message", [
    (["scorer", "train", "--epochs", "0"], "--epochs: 0 is outside"),
    (["scorer", "train", "--lr", "-1"], "--lr: -1.0 is outside"),
    (["scorer", "train", "--lr", "nan"], "--lr: nan is outside"),
    (["scorer", "train", "--contact-dropout", "1"], "--contact-dropout: 1.0 is outside"),
    (["scorer", "train", "--data", "{tmp}/none"], "--data .*none: no <hand>/shard_"),
    (["scorer", "eval", "--weights", "{tmp}/none.pt"], "--weights: .*No such file"),
    (["scorer", "eval", "--weights", "{tmp}/notes.txt"], "--weights: .*not a torch weights"),
    (["scorer", "eval", "--data", "{tmp}/none"], "--data .*none: no <hand>/shard_"),
    (["bench", "scorer", "--data", "{tmp}/none"], "no validation/ or heldout/ trial shards"),
])
def test_scorer_commands_refuse_bad_flags_in_one_line_before_any_work(
        argv: list[str], message: str, tmp_path: Path) -> None:
    # An untrained model written with exit 0 (--epochs 0) or a traceback after minutes of HOI
    # extraction is what these used to give.
    (tmp_path / "notes.txt").write_text("not weights")
    out = tmp_path / "out.pt"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv] + ["--out", str(out)] * (
        argv[1] in ("train", "scorer"))
    with pytest.raises(SystemExit, match=message):
        main(argv)
    assert not out.exists()


@pytest.mark.parametrize("argv, message", [
    (["bench", "clutter", "--hand", "dh3,nohand"], "--hand: unknown hand.*nohand"),
    (["bench", "mapper", "--hands", "nohand"], "--hands: unknown hand.*nohand"),
    (["bench", "clutter", "--level", "nolevel"], "--level: unknown level.*nolevel"),
    (["bench", "clutter", "--scenes", "0"], "--scenes must be at least 1, not 0"),
    (["bench", "mapper", "--repeats", "0"], "--repeats must be at least 1, not 0"),
    (["bench", "e2e", "--repeats", "-2"], "--repeats must be at least 1, not -2"),
    # The default seed is held-out's: a validation run must pick its own (was a traceback).
    (["bench", "clutter", "--split", "validation"], "--seed: scene seed 1,000,000 is not a "
                                                    "validation scene seed"),
    (["bench", "clutter", "--seed", "999990", "--scenes", "5"], "--seed: scene seed 999,990 "
                                                                "is not a heldout scene seed"),
    (["bench", "clutter", "--split", "train", "--seed", "999998", "--scenes", "3"],
     "--seed: scene seed 1,000,000 is not a train scene seed"),
])
def test_bench_refuses_hands_levels_and_counts_it_cannot_run(
        argv: list[str], message: str, tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    with pytest.raises(SystemExit, match=message):
        main([*argv, "--out", str(out)])
    assert not out.exists()


@pytest.mark.parametrize("bench", ["clutter", "type-priors"])
def test_a_stack_that_stops_answering_ends_a_bench_in_one_line(
        bench: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import services.commands as commands
    from adavlg.client import GatewayUnreachableError

    def gone(*_: object) -> int:
        raise GatewayUnreachableError("UNAVAILABLE", "gateway HTTP http://127.0.0.1:1/v1/grasps "
                                                     "unreachable: [Errno 111]")

    monkeypatch.setattr(commands, {"clutter": "bench_clutter",
                                   "type-priors": "bench_type_priors"}[bench], gone)
    with pytest.raises(SystemExit, match=f"adavlg bench {bench}: stopped, the stack did not "
                                         "answer: UNAVAILABLE: gateway HTTP .* unreachable"):
        main(["bench", bench, "--out", str(tmp_path / "b.json")])


def test_scorer_eval_reports_the_baselines_beside_the_model(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json
    import shutil

    from tests.helpers import ROOT

    (tmp_path / "parallel").mkdir()
    shards = sorted((ROOT / "data/scorer/v2/heldout/parallel").glob("shard_*.jsonl"))
    shutil.copy(next(p for p in shards if p.stat().st_size), tmp_path / "parallel")
    shutil.copy(shards[0], tmp_path / "parallel" / "shard_empty.jsonl")  # may hold no trial
    assert main(["scorer", "eval", "--data", str(tmp_path)]) == 0
    row = json.loads(capsys.readouterr().out)["per_hand"]["parallel"]
    assert row["trials"] > 0 and 0.0 <= row["accuracy"] <= 1.0
    assert {"auc", "cgr_probability_auc", "force_closure_auc"} <= row.keys()


def test_bench_clutter_takes_the_gateways_fallback_for_a_hand_without_type_priors(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A hand added as data has no measured type priors, so the gateway ranks it by beta alone
    # ("scorer"); the bench used to stop with "restart the stack" after its first level.
    import contextlib
    import json

    import adavlg.client
    import services.gateway.orchestrator as orchestrator
    import services.stack
    import sim_harness.loop as loop

    hands = tmp_path / "hands" / "newhand"
    hands.mkdir(parents=True)
    (hands / "hand.urdf").write_text("<robot name='newhand'/>")
    (hands / "spec.yaml").write_text("name: newhand\n")
    monkeypatch.setenv("ADAVLG_HANDS_DIR", str(tmp_path / "hands"))
    monkeypatch.setattr(services.stack, "running_stack", lambda **kw: contextlib.nullcontext())
    monkeypatch.setattr(adavlg.client, "GraspClient",
                        lambda *a, **kw: contextlib.nullcontext())
    monkeypatch.setattr(orchestrator, "load_type_priors", lambda: {"parallel": {}})
    asked: list[tuple[str, str]] = []

    def bench(client: object, hand: str, split: str, level: str, *a: object,
              ranking: str = "", **kw: object) -> tuple[dict, list]:
        asked.append((hand, ranking))
        served = "scorer" if hand == "newhand" else "scorer_type_prior"
        return ({"hand": hand, "level": level, "split": split, "mode": "cluttered",
                 "ranking": served, "trials": 1, "success_rate": 1.0, "failures": {}}, [])

    monkeypatch.setattr(loop, "run_clutter_bench", bench)
    out = tmp_path / "c.json"
    assert main(["bench", "clutter", "--hand", "newhand,parallel", "--level", "loose",
                 "--scenes", "1", "--out", str(out)]) == 0
    assert asked == [("newhand", "scorer"), ("parallel", "scorer_type_prior")]
    rows = {r["hand"]: r["ranking"] for r in json.loads(out.read_text())["rows"]}
    assert rows == {"newhand": "scorer", "parallel": "scorer_type_prior"}


def test_type_priors_for_one_hand_keep_every_other_hands_priors(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # `bench type-priors --hand X` used to rewrite the served priors with X's alone, so the
    # gateway silently lost the type priors of every other hand.
    import contextlib
    import json

    import adavlg.client
    import services.stack
    import sim_harness.calibrate as calibrate

    served = tmp_path / "served_priors.json"
    served.write_text(json.dumps({"hands": {"dh3": {"priors": {"pose1": 0.8}}}}))
    out = tmp_path / "type_priors.json"
    out.write_text(json.dumps({"command": "adavlg bench type-priors", "commit": "abc",
                               "hands": {"dh3": {"counts": {}, "priors": {"pose1": 0.8}}}}))
    monkeypatch.setenv("ADAVLG_TYPE_PRIORS", str(served))
    monkeypatch.setattr(services.stack, "running_stack", lambda **kw: contextlib.nullcontext())
    monkeypatch.setattr(adavlg.client, "GraspClient",
                        lambda *a, **kw: contextlib.nullcontext())
    monkeypatch.setattr(calibrate, "calibrate_hand", lambda client, hand, *a, **kw: {
        "Prismatic_2_Finger": {"trials": 8, "successes": 6}})
    assert main(["bench", "type-priors", "--hand", "parallel", "--scenes", "1",
                 "--out", str(out)]) == 0
    hands = json.loads(served.read_text())["hands"]
    assert hands["dh3"] == {"priors": {"pose1": 0.8}}
    assert hands["parallel"]["priors"]["Prismatic_2_Finger"] == pytest.approx(0.7)
    result = json.loads(out.read_text())["hands"]
    assert set(result) == {"dh3", "parallel"} and result["dh3"]["commit"] == "abc"
