"""The committed decision model on grasps whose outcome the simulator knows."""

from __future__ import annotations

import json

import numpy as np
import pybullet as p
import pybullet_data
import pytest

from services.hands.registry import load_hand
from services.scorer.hoi import extract_hoi, grasp_frames
from services.scorer.model import SERVED_WEIGHTS, load_model
from services.scorer.train import build_dataset, load_records, predict, roc_auc
from sim_harness.execution import GraspCommand, HandAsset
from sim_harness.trials import perturbation_trial
from tests.boxes import box_surface
from tests.helpers import ROOT

GRASPS = json.loads((ROOT / "tests" / "data" / "dh3_box_grasps.json").read_text())


@pytest.fixture(scope="module")
def model():
    return load_model(SERVED_WEIGHTS)


def _box_cloud() -> tuple[np.ndarray, np.ndarray]:
    return box_surface(2 * np.array(GRASPS["box_half_extents_m"]), spacing_m=0.003)


def _box_trial(name: str, raise_m: float = 0.0):
    """Re-run the perturbation trial of fixture grasp ``name`` (hand and pre-grasp raised by
    ``raise_m``) on the fixture's box: the fixture's labels are the simulator's, not ours."""
    hand = load_hand(GRASPS["hand"])
    half = GRASPS["box_half_extents_m"]
    g = GRASPS[name]
    T_base, T_pre = np.array(g["T_world_base"]), np.array(g["T_world_pregrasp"])
    T_base[2, 3] += raise_m
    T_pre[2, 3] += raise_m
    cid = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        plane = p.loadURDF(f"{pybullet_data.getDataPath()}/plane.urdf", physicsClientId=cid)
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        box = p.createMultiBody(GRASPS["box_mass_kg"], col, basePosition=[0, 0, half[2]],
                                physicsClientId=cid)
        p.changeDynamics(box, -1, lateralFriction=GRASPS["friction"], physicsClientId=cid)
        command = GraspCommand(g["grasp_type"], hand.joint_names, np.array(g["q_full"]),
                               np.array(g["q_preshape"]), T_base, T_pre)
        asset = HandAsset(hand.name, hand.urdf_text, list(hand.spec.couplings))
        return perturbation_trial(cid, asset, command, box, [plane])
    finally:
        p.disconnect(cid)


def test_known_stable_box_grasp_scores_above_a_known_unstable_one(model) -> None:
    assert (_box_trial("stable").label, _box_trial("unstable").label) == (1, 0)
    hand = load_hand(GRASPS["hand"])
    pts, nrm = _box_cloud()
    T = np.array([GRASPS[n]["T_world_base"] for n in ("stable", "unstable")])
    q = np.array([GRASPS[n]["q_full"] for n in ("stable", "unstable")])
    frames = grasp_frames(hand, [GRASPS[n]["grasp_type"] for n in ("stable", "unstable")],
                          np.array([GRASPS[n]["width_m"] for n in ("stable", "unstable")]))
    hoi = extract_hoi(hand, T, q, frames, pts, nrm)
    assert (hoi.counts > 0).all()
    beta = predict(model, hoi.features, hoi.mask, hoi.up_grasp, hoi.object_grasp, hoi.counts)
    assert beta[0] > 0.5 > beta[1], beta


def test_a_hand_far_from_the_object_has_no_contacts_and_scores_low(model) -> None:
    hand = load_hand(GRASPS["hand"])
    pts, nrm = _box_cloud()
    T = np.array([GRASPS["stable"]["T_world_base"]] * 2)
    T[1, :3, 3] += [0.3, 0.0, 0.2]  # the same grasp, 36 cm away
    q = np.array([GRASPS["stable"]["q_full"]] * 2)
    frames = grasp_frames(hand, [GRASPS["stable"]["grasp_type"]] * 2,
                          np.array([GRASPS["stable"]["width_m"]] * 2))
    hoi = extract_hoi(hand, T, q, frames, pts, nrm)
    assert hoi.counts[0] > 0 and hoi.counts[1] == 0 and not hoi.mask[1].any()
    beta = predict(model, hoi.features, hoi.mask, hoi.up_grasp, hoi.object_grasp, hoi.counts)
    assert beta[1] < 0.5 < beta[0], beta


def test_held_out_parallel_trials_are_ranked_well() -> None:
    """Fresh simulated outcomes on held-out objects (never trained on) are separated by beta."""
    records = [r for r in load_records(ROOT / "data" / "scorer" / "v2" / "heldout")
               if r["hand"] == "parallel"]
    assert len(records) >= 100
    ds = build_dataset(records)
    beta = predict(load_model(SERVED_WEIGHTS), ds.features, ds.mask, ds.up_grasp,
                   ds.object_grasp, ds.counts)
    assert roc_auc(beta, ds.labels) > 0.85


def test_accuracy_ceiling_bounds_the_best_guess_on_labels_that_repeat_a_fraction() -> None:
    from services.scorer.datagen import accuracy_ceiling

    rng = np.random.default_rng(0)
    for hold in (rng.uniform(0, 1, 20000), rng.beta(0.3, 0.3, 20000), np.full(100, 0.5)):
        agreement = float(np.mean(hold ** 2 + (1 - hold) ** 2))  # two independent runs agree
        best = float(np.mean(np.maximum(hold, 1 - hold)))  # the Bayes-optimal scorer
        assert best <= accuracy_ceiling(agreement) + 1e-9
    assert accuracy_ceiling(1.0) == 1.0 and accuracy_ceiling(0.5) == 0.5


def test_a_hand_that_leaves_the_object_on_the_table_is_not_a_stable_grasp() -> None:
    """The stable grasp 10 cm higher closes on air: the box never comes up. Taking the grip
    after the lift (perturbation/1) called such trials stable, since 0.5 N does not slide a
    resting box; the object must rise with the hand."""
    out = _box_trial("stable", raise_m=0.10)
    assert not out.collided
    assert out.rise_m < 0.005  # the box stayed on the table
    assert out.label == 0
