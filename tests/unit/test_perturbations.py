"""The trial plan: poses x variants x pose-noise samples, one random stream per trial."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspqm.errors import InputError
from graspqm.perturbations import NOISE_COLUMNS, PLAN_COLUMNS, Perturbations, plan_trials

VARIANTS = {"light": 0.5, "heavy": 0.4}
#: The planned draws alone (no redraws, so the draws cap is ``samples``: trial = slot x samples + k) and
#: one tilt (0 deg): the plans these tests pin. Each test gives its own ``pose_noise``; left out, the
#: defaults (the schema's study) would add redraws to 8 votes, up to 48 draws, over tilts 0, 45, 90.
NO_REDRAWS = {"min_votes": 1, "max_draws": 0, "gravity_tilts_deg": [0]}


def test_plan_has_every_pose_variant_and_sample_per_candidate():
    plan = plan_trials(["a", "b"], [0, 1, 2], VARIANTS, {**NO_REDRAWS, "pose_noise": {"samples": 4}}, seed=1)
    assert list(plan.columns) == list(PLAN_COLUMNS)
    assert len(plan) == 2 * 3 * 2 * 4
    a = plan[plan["grasp_id"] == "a"]
    assert a["trial"].tolist() == list(range(24))
    assert a.groupby(["stable_pose", "weight_variant"]).size().eq(4).all()
    assert a.loc[a["weight_variant"] == "heavy", "friction"].eq(0.4).all()  # no spread by default


def test_first_sample_is_nominal_unless_switched_off():
    plan = plan_trials(["a"], [0, 1], VARIANTS, {**NO_REDRAWS, "pose_noise": {"samples": 3}, "friction_rel_sigma": 0.2},
                       seed=1)
    first = plan[plan["trial"] % 3 == 0]
    assert (first[list(NOISE_COLUMNS)] == 0).all().all()
    assert np.allclose(first["friction"], first["weight_variant"].map(VARIANTS))
    rest = plan[plan["trial"] % 3 != 0]
    assert (rest[list(NOISE_COLUMNS)] != 0).all().all()
    off = plan_trials(["a"], [0, 1], VARIANTS, {**NO_REDRAWS, "pose_noise": {"samples": 3}, "nominal_first": False},
                      seed=1)
    assert (off[list(NOISE_COLUMNS)] != 0).all().all()


def test_trial_streams_do_not_depend_on_other_candidates_or_their_order():
    pert = {**NO_REDRAWS, "pose_noise": {"samples": 2}, "friction_rel_sigma": 0.1}
    ab = plan_trials(["a", "b"], [0], VARIANTS, pert, seed=5)
    ba = plan_trials(["b"], [0], VARIANTS, pert, seed=5)
    cols = list(NOISE_COLUMNS) + ["friction"]
    assert np.array_equal(ab.loc[ab["grasp_id"] == "b", cols].to_numpy(), ba[cols].to_numpy())
    other_seed = plan_trials(["b"], [0], VARIANTS, pert, seed=6)
    assert not np.array_equal(other_seed[cols].to_numpy(), ba[cols].to_numpy())


def test_noise_has_the_configured_sigmas():
    pert = {**NO_REDRAWS, "pose_noise": {"samples": 500, "translation_m": 0.004, "rotation_deg": 3.0},
            "nominal_first": False, "friction_rel_sigma": 0.1}
    plan = plan_trials(["a", "b"], [0], {"standard": 0.5}, pert, seed=2)
    assert plan[["noise_dx", "noise_dy", "noise_dz"]].to_numpy().std() == pytest.approx(0.004, rel=0.05)
    assert plan[["noise_rx", "noise_ry", "noise_rz"]].to_numpy().std() == pytest.approx(math.radians(3), rel=0.05)
    assert plan["friction"].std() == pytest.approx(0.05, rel=0.1)
    assert plan["friction"].min() > 0


def test_bad_perturbation_config_names_the_key():
    with pytest.raises(InputError, match="perturbations.pose_noise.samples"):
        Perturbations.from_dict({"pose_noise": {"samples": 0}})
    with pytest.raises(InputError, match=r"perturbations\.pose_noise\.sigma.*unknown key"):
        Perturbations.from_dict({"pose_noise": {"sigma": 1}})
    with pytest.raises(InputError, match="perturbations.friction_rel_sigma"):
        Perturbations.from_dict({"friction_rel_sigma": -0.1})
    assert Perturbations.from_dict({"pose_noise": {"rotation_deg": 5}}).rotation_rad == pytest.approx(math.radians(5))


def test_common_random_numbers_every_variant_and_tilt_of_a_draw_has_the_same_noise():
    pert = {**NO_REDRAWS, "pose_noise": {"samples": 6}, "friction_rel_sigma": 0.1, "gravity_tilts_deg": [0, 45, 90]}
    plan = plan_trials(["a"], [0, 1], VARIANTS, pert, seed=3)
    cols = list(NOISE_COLUMNS)
    for (pose, k), g in plan.groupby(["stable_pose", "noise_draw"]):
        light, heavy = g[g["weight_variant"] == "light"], g[g["weight_variant"] == "heavy"]
        assert np.array_equal(light[cols].to_numpy(), heavy[cols].to_numpy()), (pose, k)
        # the friction spread is the same factor of each variant's own coefficient
        assert light["friction"].iloc[0] / 0.5 == pytest.approx(heavy["friction"].iloc[0] / 0.4)
        assert set(g["gravity_tilt_deg"]) == {[0.0, 45.0, 90.0][k % 3]}
    # different poses and different draws are different streams
    a0 = plan[(plan["stable_pose"] == 0) & (plan["noise_draw"] == 1)][cols].iloc[0].to_numpy()
    a1 = plan[(plan["stable_pose"] == 1) & (plan["noise_draw"] == 1)][cols].iloc[0].to_numpy()
    b0 = plan[(plan["stable_pose"] == 0) & (plan["noise_draw"] == 2)][cols].iloc[0].to_numpy()
    assert not np.array_equal(a0, a1) and not np.array_equal(a0, b0)


def test_redraws_continue_the_streams_whatever_else_is_planned():
    pert = Perturbations.from_dict({**NO_REDRAWS, "pose_noise": {"samples": 2}, "max_draws": 6})
    base = plan_trials(["a"], [0], VARIANTS, pert, seed=4)
    redraw = plan_trials(["a"], [0], VARIANTS, pert, seed=4, draws=[4])
    alone = plan_trials(["a"], [0], {"heavy": 0.4}, pert, seed=4, draws=[4])
    cols = list(NOISE_COLUMNS)
    assert set(base["noise_draw"]) == {0, 1} and set(redraw["noise_draw"]) == {4}
    assert np.array_equal(redraw.loc[redraw["weight_variant"] == "heavy", cols].to_numpy(), alone[cols].to_numpy())
    # trial numbers leave room for every draw: unique over the planned draws and the redraws
    every = plan_trials(["a"], [0, 1], VARIANTS, pert, seed=4, draws=range(6))
    assert every["trial"].is_unique and every["trial"].max() == 2 * 2 * 6 - 1
    assert (redraw["gravity_tilt_deg"] == 0.0).all()  # one tilt configured (NO_REDRAWS)


@pytest.mark.parametrize("d, key", [
    ({"min_votes": 0}, "perturbations.min_votes"),
    ({"max_draws": 1, "pose_noise": {"samples": 3}}, "perturbations.max_draws"),
    ({"gravity_tilts_deg": [0, 200]}, "perturbations.gravity_tilts_deg"),
    ({"gravity_tilts_deg": []}, "perturbations.gravity_tilts_deg"),
])
def test_bad_votes_or_tilts_name_the_key(d, key):
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        Perturbations.from_dict(d)


def test_enough_votes_is_the_draws_stopping_rule():
    from graspqm.perturbations import enough_votes

    pert = Perturbations(samples=3, min_votes=8)
    assert not enough_votes(pert, 2, 12, 12, 0)  # fewer than `samples` rounds: never enough
    assert enough_votes(pert, 3, 8, 8, 0) and not enough_votes(pert, 5, 7, 3, 4)
    fragile = Perturbations(samples=3, min_votes=8, settle_fragile=True)
    assert enough_votes(fragile, 3, 2, 1, 1) and not enough_votes(fragile, 3, 2, 2, 0)
    # arrays, element by element
    assert list(enough_votes(pert, np.array([3, 3, 2]), np.array([8, 7, 9]), 0, 0)) == [True, False, False]
