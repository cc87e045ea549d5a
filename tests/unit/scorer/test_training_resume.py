"""`scorer train` is resumable: a run killed between epochs resumes from its checkpoint and
ends with the weights an uninterrupted run gives; a suite rerun skips finished models."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import services.scorer.train as train_mod
from services.scorer.model import ModelConfig, load_model
from services.scorer.train import HoiDataset, train_model, train_with_card

CONFIG = ModelConfig(dim=16)
SETTINGS = {"epochs": 3, "batch": 16, "lr": 3e-3, "contact_dropout": 0.3, "config": CONFIG}


def _data(n: int = 48) -> HoiDataset:
    rng = np.random.default_rng(3)
    feats = rng.normal(0, 0.02, (n, 8, 12)).astype(np.float32)
    return HoiDataset(feats, np.ones((n, 8), bool), (rng.random(n) < 0.5).astype(np.float32),
                      np.array(["toy"] * n), np.full(n, np.nan, np.float32),
                      np.tile([0.0, 0.0, 1.0], (n, 1)).astype(np.float32),
                      np.zeros((n, 6), np.float32))


class KilledError(Exception):
    pass


def _kill_after(monkeypatch: pytest.MonkeyPatch, epochs_done: int) -> None:
    save = train_mod._save_checkpoint

    def save_then_die(path, run_key, done, *rest) -> None:
        save(path, run_key, done, *rest)
        if done == epochs_done:
            raise KilledError

    monkeypatch.setattr(train_mod, "_save_checkpoint", save_then_die)


def _same(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def test_a_run_killed_after_an_epoch_resumes_to_the_uninterrupted_weights(
        tmp_path, monkeypatch, capsys) -> None:
    ds = _data()
    whole = train_model(ds, **SETTINGS)
    ckpt = tmp_path / "m.ckpt"
    with monkeypatch.context() as m:
        _kill_after(m, 1)
        with pytest.raises(KilledError):
            train_model(ds, checkpoint=ckpt, run_key="k", **SETTINGS)
    assert ckpt.exists() and not (tmp_path / "m.ckpt.tmp").exists()
    resumed = train_model(ds, checkpoint=ckpt, run_key="k", **SETTINGS)
    assert "resuming" in capsys.readouterr().err
    assert _same(resumed, whole)
    # a fresh run of the same length from epoch 0 differs: the resume really skipped epoch 1
    assert not _same(train_model(ds, **{**SETTINGS, "epochs": 2}), whole)


def test_another_runs_or_a_torn_checkpoint_is_not_resumed(tmp_path, capsys) -> None:
    ds = _data()
    whole = train_model(ds, **SETTINGS)
    ckpt = tmp_path / "m.ckpt"
    train_model(ds, checkpoint=ckpt, run_key="other settings", **{**SETTINGS, "epochs": 1})
    assert _same(train_model(ds, checkpoint=ckpt, run_key="k", **SETTINGS), whole)
    assert "other data or settings" in capsys.readouterr().err
    ckpt.write_bytes(b"PK\x03\x04 torn")
    assert _same(train_model(ds, checkpoint=ckpt, run_key="k", **SETTINGS), whole)
    assert "unreadable checkpoint" in capsys.readouterr().err


def test_a_rerun_skips_a_finished_model_and_retrains_when_a_setting_changes(
        tmp_path, monkeypatch) -> None:
    ds, out = _data(), tmp_path / "joint.pt"
    with monkeypatch.context() as m:
        _kill_after(m, 1)
        with pytest.raises(KilledError):
            train_with_card(ds, ["toy"], out, CONFIG, epochs=2, lr=3e-3, evals={},
                            provenance={})
    assert not out.exists() and out.with_suffix(".ckpt").exists()
    card = train_with_card(ds, ["toy"], out, CONFIG, epochs=2, lr=3e-3, evals={}, provenance={})
    assert not out.with_suffix(".ckpt").exists()  # finished: the checkpoint is gone
    weights = out.read_bytes()
    again = train_with_card(ds, ["toy"], out, CONFIG, epochs=2, lr=3e-3, evals={},
                            provenance={})
    assert again["run_key"] == card["run_key"] and out.read_bytes() == weights
    other = train_with_card(ds, ["toy"], out, CONFIG, epochs=2, lr=1e-3, evals={},
                            provenance={})
    assert other["run_key"] != card["run_key"] and other["lr"] == 1e-3
    assert out.read_bytes() != weights and load_model(out) is not None
