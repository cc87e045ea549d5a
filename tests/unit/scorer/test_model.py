"""Decision model: shapes, masking, CAMP pooling, and a model that can learn contact structure."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from services.scorer.model import (
    DecisionModel,
    ModelConfig,
    WeightsError,
    load_model,
    save_model,
)
from services.scorer.train import (
    HoiDataset,
    evaluate,
    force_closure_score,
    predict,
    reflect,
    train_model,
)

UP = torch.tensor([[0.0, 0.0, 1.0]])


@pytest.mark.parametrize("contacts", [3, 10])  # fewer and more than the k = 8 neighbours
def test_padding_does_not_change_the_score(contacts: int) -> None:
    torch.manual_seed(0)
    model = DecisionModel().eval()
    x = torch.randn(1, contacts, 12)
    mask = torch.ones(1, contacts, dtype=torch.bool)
    padded = torch.cat([x, torch.randn(1, 6, 12)], dim=1)
    pmask = torch.cat([mask, torch.zeros(1, 6, dtype=torch.bool)], dim=1)
    with torch.no_grad():
        a, b = model(x, mask, UP), model(padded, pmask, UP)
        empty = model(torch.zeros(1, 4, 12), torch.zeros(1, 4, dtype=torch.bool), UP)
    assert torch.allclose(a, b, atol=1e-5)
    assert torch.isfinite(empty).all()


def test_the_score_does_not_depend_on_the_order_of_the_contacts_even_on_a_grid() -> None:
    """Contacts on a regular grid are equally near many neighbours at once: the neighbourhood
    takes every contact tied with the k-th, so the order the contacts come in (a depth
    image's is row by row) cannot change which ones attend to which."""
    torch.manual_seed(0)
    model = DecisionModel(ModelConfig(k=4)).eval()
    gx, gy = np.meshgrid(np.arange(5), np.arange(5))
    xyz = np.stack([gx.ravel(), gy.ravel(), np.zeros(25)], 1) * 0.004  # 4 mm grid
    feats = torch.zeros(1, 25, 12)
    feats[0, :, 0:3] = torch.tensor(xyz, dtype=torch.float32)
    feats[0, :, 3:12] = torch.randn(25, 9)
    mask = torch.ones(1, 25, dtype=torch.bool)
    with torch.no_grad():
        base = model(feats, mask, UP)
        for seed in range(5):
            perm = torch.from_numpy(np.random.default_rng(seed).permutation(25))
            assert torch.allclose(model(feats[:, perm], mask, UP), base, atol=1e-5)


def test_batched_prediction_matches_one_candidate_at_a_time() -> None:
    """predict() groups candidates by contact count and trims padding: same betas."""
    torch.manual_seed(0)
    rng = np.random.default_rng(1)
    model = DecisionModel().eval()
    counts = rng.integers(0, 64, 40)
    feats = rng.normal(0, 0.02, (40, 64, 12)).astype(np.float32)
    mask = np.arange(64)[None] < counts[:, None]
    up = rng.normal(size=(40, 3)).astype(np.float32)
    beta = predict(model, feats, mask, up, batch=7)
    with torch.no_grad():
        one = [torch.sigmoid(model(torch.from_numpy(feats[i:i + 1]),
                                   torch.from_numpy(mask[i:i + 1]),
                                   torch.from_numpy(up[i:i + 1]))).item() for i in range(40)]
    assert np.allclose(beta, one, atol=1e-5)


def test_a_model_scores_only_the_contacts_it_takes() -> None:
    """A model with max_contacts = 8 given 20 contacts scores the first 8, whatever the rest
    hold; the same weights taking 64 see them all."""
    torch.manual_seed(0)
    rng = np.random.default_rng(2)
    few = DecisionModel(ModelConfig(max_contacts=8)).eval()
    many = DecisionModel(ModelConfig()).eval()
    many.load_state_dict(few.state_dict())
    feats = rng.normal(0, 0.02, (5, 20, 12)).astype(np.float32)
    other = feats.copy()
    other[:, 8:] = rng.normal(0, 0.02, (5, 12, 12))
    mask = np.ones((5, 20), bool)
    up = rng.normal(size=(5, 3)).astype(np.float32)
    first = predict(few, feats[:, :8], mask[:, :8], up)
    assert np.allclose(predict(few, feats, mask, up), first, atol=1e-6)
    assert np.allclose(predict(few, other, mask, up), first, atol=1e-6)
    assert not np.allclose(predict(many, feats, mask, up), first, atol=1e-4)


def test_attention_keys_thin_the_keys_but_every_contact_is_still_pooled() -> None:
    """attention_keys = 8: each of 20 contacts attends among the first 8 real ones. The rest
    still count (they are embedded and pooled); holes left by dropout pick the same keys as
    packed contacts; no candidate gets NaN, whatever its mask, with or without gradients."""
    torch.manual_seed(0)
    rng = np.random.default_rng(3)
    full = DecisionModel(ModelConfig()).eval()
    keyed = DecisionModel(ModelConfig(attention_keys=8)).eval()
    wide = DecisionModel(ModelConfig(attention_keys=20)).eval()
    keyed.load_state_dict(full.state_dict())
    wide.load_state_dict(full.state_dict())
    feats = torch.from_numpy(rng.normal(0, 0.02, (6, 20, 12)).astype(np.float32))
    mask = torch.ones(6, 20, dtype=torch.bool)
    up = torch.from_numpy(rng.normal(size=(6, 3)).astype(np.float32))
    other = feats.clone()
    other[:, 8:] = torch.from_numpy(rng.normal(0, 0.02, (6, 12, 12)).astype(np.float32))
    with torch.no_grad():
        base = keyed(feats, mask, up)
        assert torch.equal(wide(feats, mask, up), full(feats, mask, up))  # keys >= |X|
        assert not torch.allclose(base, full(feats, mask, up), atol=1e-4)
        assert not torch.allclose(keyed(other, mask, up), base, atol=1e-4)
        # holes: the same real contacts in the same order, padding in between
        holed = torch.zeros(6, 30, 12)
        hmask = torch.zeros(6, 30, dtype=torch.bool)
        slots = torch.from_numpy(np.sort(rng.choice(30, 20, replace=False)))
        holed[:, slots], hmask[:, slots] = feats, True
        assert torch.allclose(keyed(holed, hmask, up), base, atol=1e-5)
        odd = torch.zeros(3, 30, dtype=torch.bool)
        odd[1, 25] = True  # a lone contact past the first 8 slots
        odd[2, 9:] = True
        assert torch.isfinite(keyed(holed[:3], odd, up[:3])).all()
    keyed.train()
    keyed(holed[:3], odd, up[:3]).sum().backward()
    assert all(torch.isfinite(p.grad).all() for p in keyed.parameters() if p.grad is not None)
    with pytest.raises(ValueError, match="attention_keys"):
        ModelConfig(attention_keys=0)


def test_weights_round_trip_with_weights_only_and_a_mismatch_is_refused(tmp_path) -> None:
    model = DecisionModel(ModelConfig(dim=16, k=8, layers=1))
    save_model(model, tmp_path / "m.pt")
    # The file is plain tensors + primitives: torch's safe loader reads it.
    blob = torch.load(tmp_path / "m.pt", weights_only=True)
    assert set(blob) == {"format", "config", "state_dict"}
    assert (blob["config"]["dim"], blob["config"]["layers"]) == (16, 1)
    loaded = load_model(tmp_path / "m.pt")
    x, m = torch.randn(2, 5, 12), torch.ones(2, 5, dtype=torch.bool)
    with torch.no_grad():
        assert torch.equal(loaded(x, m, UP.expand(2, 3)), model.eval()(x, m, UP.expand(2, 3)))
    # Same format, but the tensors belong to another architecture (wider features).
    blob["state_dict"] = DecisionModel(ModelConfig(dim=32)).state_dict()
    torch.save(blob, tmp_path / "wrong.pt")
    with pytest.raises(WeightsError, match="do not match"):
        load_model(tmp_path / "wrong.pt")
    # A config no model can take (no contacts at all) is refused too.
    blob["state_dict"] = model.state_dict()
    blob["config"] = {**blob["config"], "max_contacts": 0}
    torch.save(blob, tmp_path / "none.pt")
    with pytest.raises(WeightsError, match="max_contacts"):
        load_model(tmp_path / "none.pt")
    # A bare state dict (the pre-format files) is refused, not half-loaded.
    torch.save(model.state_dict(), tmp_path / "bare.pt")
    with pytest.raises(WeightsError, match="not a"):
        load_model(tmp_path / "bare.pt")


def _synthetic(n: int, rng: np.random.Generator) -> HoiDataset:
    """Stable iff the contacts sit on both sides of the hand's closing axis (x)."""
    feats = np.zeros((n, 16, 12), np.float32)
    labels = np.zeros(n, np.float32)
    for i in range(n):
        two_sided = rng.random() < 0.5
        xs = rng.uniform(0.01, 0.04, 16) * (np.where(rng.random(16) < 0.5, -1, 1)
                                            if two_sided else 1)
        feats[i, :, 0] = xs
        feats[i, :, 1:3] = rng.normal(0, 0.01, (16, 2))
        feats[i, :, 3] = np.sign(xs)
        labels[i] = float(two_sided)
    return HoiDataset(feats, np.ones((n, 16), bool), labels, np.array(["toy"] * n),
                      np.full(n, np.nan, np.float32), np.tile([0.0, 0.0, 1.0], (n, 1)).astype(
                          np.float32), np.zeros((n, 6), np.float32))


def test_training_learns_a_contact_rule_and_beats_chance() -> None:
    rng = np.random.default_rng(0)
    train, test = _synthetic(256, rng), _synthetic(128, rng)
    model = train_model(train, epochs=8, batch=32, lr=3e-3)
    rows = evaluate(predict(model, test.features, test.mask, test.up_grasp), test)
    assert rows["toy"]["accuracy"] > 0.85 and rows["toy"]["auc"] > 0.9
    fc = force_closure_score(test)
    assert fc.shape == (128,) and np.all(fc <= 1.0)


def test_the_training_seed_is_recorded_and_repeats_the_same_weights(tmp_path) -> None:
    from services.scorer.train import train_with_card

    train = _synthetic(64, np.random.default_rng(4))
    cards, weights = [], []
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        cards.append(train_with_card(train, ["toy"], tmp_path / f"{name}.pt", ModelConfig(
            dim=16), epochs=1, lr=1e-3, evals={}, provenance={}, seed=seed))
        weights.append(load_model(tmp_path / f"{name}.pt").state_dict())
    assert [c["seed"] for c in cards] == [1, 1, 2]
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert not all(torch.equal(weights[0][k], weights[2][k]) for k in weights[0])


def test_contact_dropout_still_learns_and_leaves_the_training_data_untouched() -> None:
    rng = np.random.default_rng(1)
    train, test = _synthetic(256, rng), _synthetic(128, rng)
    features, mask = train.features.copy(), train.mask.copy()
    model = train_model(train, epochs=8, batch=32, lr=3e-3, contact_dropout=0.3)
    assert np.array_equal(train.mask, mask) and np.array_equal(train.features, features)
    rows = evaluate(predict(model, test.features, test.mask, test.up_grasp), test)
    assert rows["toy"]["accuracy"] > 0.8


def test_reflection_mirrors_hand_object_and_gravity_together() -> None:
    rng = np.random.default_rng(2)
    x = torch.from_numpy(rng.normal(size=(64, 5, 12)).astype(np.float32))
    up = torch.from_numpy(rng.normal(size=(64, 3)).astype(np.float32))
    obj = torch.from_numpy(rng.normal(size=(64, 6)).astype(np.float32))
    xr, ur, objr = reflect(x, up, obj, torch.Generator().manual_seed(0))
    sign = (ur / up)[:, :2]  # per sample: +-1 in x and y
    assert torch.all(sign.abs() == 1) and torch.equal(ur[:, 2], up[:, 2])
    assert torch.allclose(objr[:, :2], obj[:, :2] * sign) and torch.equal(objr[:, 2:], obj[:, 2:])
    assert (sign == -1).any(dim=0).all() and (sign == 1).any(dim=0).all()  # both occur
    for axis in range(3):  # p_o, n_o, p_h, n_h: the same reflection, z never
        want = x[..., axis::3] * (sign[:, axis, None, None] if axis < 2 else 1.0)
        assert torch.allclose(xr[..., axis::3], want)
    # a symmetric rule (contacts on both sides of x) is learned as well with reflections
    train, test = _synthetic(256, rng), _synthetic(128, rng)
    model = train_model(train, epochs=8, batch=32, lr=3e-3, mirror=True)
    rows = evaluate(predict(model, test.features, test.mask, test.up_grasp), test)
    assert rows["toy"]["accuracy"] > 0.8


def test_object_context_lets_the_model_use_where_the_object_sits() -> None:
    """Same contacts, label decided by the object centroid (above or below the contacts):
    only the model that sees object_grasp can learn it, and it refuses to run without it."""
    rng = np.random.default_rng(3)

    def data(n: int) -> HoiDataset:
        ds = _synthetic(n, rng)
        below = rng.random(n) < 0.5
        ds.object_grasp[:, 2] = np.where(below, -0.04, 0.04)
        ds.labels = below.astype(np.float32)
        return ds

    train, test = data(256), data(128)
    model = train_model(train, epochs=8, batch=32, lr=3e-3, config=ModelConfig(
        object_context=True))
    rows = evaluate(predict(model, test.features, test.mask, test.up_grasp, test.object_grasp),
                    test)
    assert rows["toy"]["accuracy"] > 0.9
    with pytest.raises(ValueError, match="object_grasp"):
        predict(model, test.features, test.mask, test.up_grasp)


def test_uncapped_count_lets_the_model_see_contact_area_beyond_the_cut() -> None:
    """Same 16 kept contacts, label decided by how many there were before the cut (20 or
    200): the capped count cannot tell them apart, the uncapped one can -- and a model that
    needs counts refuses to run without them."""
    rng = np.random.default_rng(4)

    def data(n: int) -> HoiDataset:
        ds = _synthetic(n, rng)
        large = rng.random(n) < 0.5
        ds.counts = np.where(large, 200, 20).astype(np.int32)
        ds.labels = large.astype(np.float32)
        return ds

    train, test = data(256), data(128)
    accuracy = {}
    for uncapped in (False, True):
        model = train_model(train, epochs=8, batch=32, lr=3e-3,
                            config=ModelConfig(uncapped_count=uncapped))
        beta = predict(model, test.features, test.mask, test.up_grasp, None, test.counts)
        accuracy[uncapped] = evaluate(beta, test)["toy"]["accuracy"]
    assert accuracy[True] > 0.95 and accuracy[False] < 0.7
    with pytest.raises(ValueError, match="contact_counts"):
        predict(model, test.features, test.mask, test.up_grasp)


def test_an_empty_hoi_scores_near_zero_whatever_the_object_context() -> None:
    torch.manual_seed(0)
    model = DecisionModel(ModelConfig(object_context=True)).eval()
    with torch.no_grad():
        torch.nn.init.constant_(model.head[-1].bias, 30.0)  # a head that calls everything stable
        features = torch.randn(3, 8, 12) * 0.01
        mask = torch.zeros(3, 8, dtype=torch.bool)
        mask[0, :4] = True  # only the first candidate touches the object
        logits = model(features, mask, torch.tensor([[0, 0, 1.0]] * 3),
                       torch.tensor([[0.0, 0, 0.02, 0.03, 0.03, 0.03],
                                     [0.0, 0, 0.02, 0.03, 0.03, 0.03],
                                     [0.3, 0, 0.2, 0.03, 0.03, 0.03]]))
    assert torch.sigmoid(logits[0]) > 0.5
    assert (torch.sigmoid(logits[1:]) < 1e-6).all()


def test_loss_weights_balance_hands_and_optionally_labels() -> None:
    from services.scorer.train import loss_weights

    labels = np.array([1, 0, 0, 0, 1, 0], np.float32)  # hand a: 1 of 4 holds; hand b: 1 of 2
    hands = np.array(["a", "a", "a", "a", "b", "b"])
    balanced = loss_weights(labels, hands, "balanced")
    natural = loss_weights(labels, hands, "natural")
    for w in (balanced, natural):
        assert np.isclose(w[hands == "a"].sum(), w[hands == "b"].sum())  # hands weigh alike
        assert np.isclose(w.sum(), len(labels))
    a = hands == "a"
    assert np.isclose(balanced[a & (labels > 0.5)].sum(), balanced[a & (labels < 0.5)].sum())
    assert np.allclose(natural[a], natural[a][0])  # a hand's trials weigh alike: the prior stays
    with pytest.raises(ValueError, match="label weights"):
        loss_weights(labels, hands, "equal")


def test_closing_channels_are_taken_reflected_and_a_channel_mismatch_is_refused() -> None:
    """A ``closing`` model takes 15 channels per contact and a plain one 12; handing either
    the other's is an error naming both counts. Reflection mirrors the closing channels like
    the coordinates."""
    rng = np.random.default_rng(3)
    x15 = torch.from_numpy(rng.normal(size=(4, 6, 15)).astype(np.float32))
    mask = torch.ones(4, 6, dtype=torch.bool)
    up = UP.expand(4, -1)
    closing, plain = DecisionModel(ModelConfig(closing=True)), DecisionModel(ModelConfig())
    assert closing(x15, mask, up).shape == (4,)
    with pytest.raises(ValueError, match="15 channels per contact, this model takes 12"):
        plain(x15, mask, up)
    with pytest.raises(ValueError, match="12 channels per contact, this model takes 15"):
        closing(x15[..., :12], mask, up)
    up_any = torch.from_numpy(rng.normal(size=(4, 3)).astype(np.float32))
    xr, ur, _ = reflect(x15, up_any, torch.zeros(4, 6), torch.Generator().manual_seed(0))
    sign = (ur / up_any)[:, :2]  # per sample: +-1 in x and y
    assert torch.allclose(xr[..., 12:14], x15[..., 12:14] * sign[:, None])
    assert torch.equal(xr[..., 14], x15[..., 14])


def test_outcome_labels_grade_each_trial_against_every_bound() -> None:
    from services.scorer.train import OUTCOME_THRESHOLDS, outcome_labels

    records = [  # lifted, barely moved / lifted, moved 6 cm / left on the table / no rise
        {"translation_m": 0.005, "rotation_deg": 3.0, "rise_m": 0.05},
        {"translation_m": 0.06, "rotation_deg": 10.0, "rise_m": 0.05},
        {"translation_m": 0.0, "rotation_deg": 0.0, "rise_m": 0.001},
        {"translation_m": 0.0, "rotation_deg": 0.0},
    ]
    graded = outcome_labels(records)
    assert graded.shape == (4, len(OUTCOME_THRESHOLDS))
    assert graded[0].tolist() == [1, 1, 1, 1]
    assert graded[1].tolist() == [0, 0, 1, 1]  # past 2.5 cm, within 10 cm
    assert graded[2].tolist() == [0, 0, 0, 0]  # never came up
    assert np.isnan(graded[3]).all()  # no target where the protocol recorded no rise


def test_outcome_heads_learn_their_own_targets_and_beta_stays_the_first_logit(tmp_path) -> None:
    rng = np.random.default_rng(5)
    train, test = _synthetic(256, rng), _synthetic(128, rng)

    for ds in (train, test):  # half the grasps sit 1 cm along +y: a target the label lacks
        ds.features[::2, :, 1] += 0.01

    def graded(ds: HoiDataset) -> np.ndarray:
        return (ds.features[:, :, 1].mean(axis=1) > 0.005).astype(np.float32)[:, None]

    config = ModelConfig(dim=16, outcome_heads=1)
    with pytest.raises(ValueError, match="outcome heads needs outcomes"):
        train_model(train, epochs=1, config=config)
    with pytest.raises(ValueError, match="without outcome heads"):
        train_model(train, epochs=1, outcomes=graded(train))
    outcomes = graded(train)
    outcomes[::7] = np.nan  # trials without a target are left out of that head's loss
    model = train_model(train, epochs=30, batch=32, lr=3e-3, config=config, outcomes=outcomes,
                        coord_sigma_m=0.0005, outcome_weight=5.0)  # a short toy run
    x = torch.from_numpy(test.features)
    m = torch.from_numpy(test.mask)
    u = torch.from_numpy(test.up_grasp)
    with torch.no_grad():
        both = model(x, m, u, outcomes=True)
        beta_logit = model(x, m, u)
    assert both.shape == (128, 2) and torch.equal(both[:, 0], beta_logit)
    from services.scorer.train import roc_auc

    assert roc_auc(both[:, 1].numpy(), graded(test)[:, 0]) > 0.8
    assert roc_auc(both[:, 0].numpy(), test.labels) > 0.9
    save_model(model, tmp_path / "graded.pt")
    assert load_model(tmp_path / "graded.pt").config.outcome_heads == 1


def test_force_closure_of_no_trials_is_empty_not_an_error() -> None:
    empty = _synthetic(0, np.random.default_rng(0))
    assert force_closure_score(empty).shape == (0,)
