"""graspqm.metrics against hand-computed values, invariances and degenerate cases."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspqm.errors import InputError
from graspqm.metrics import (
    DEGENERATE,
    SEVEN,
    compute_metrics,
    contact_frames,
    degenerate_counts,
    grasp_matrix,
    posture_metric,
)

ALL = [*SEVEN, "epsilon"]


def equator(n: int, radius: float, phase: float = 0.0):
    """``n`` contacts evenly spaced on the equator of a sphere at the origin, normals inward."""
    a = phase + 2 * np.pi * np.arange(n) / n
    p = radius * np.stack([np.cos(a), np.sin(a), np.zeros(n)], axis=-1)
    return p[None], -p[None] / radius


def random_grasps(rng, g: int, n_max: int = 5, n_a: int = 4):
    """Random contacts near an ellipsoid, roughly inward normals, mixed contact counts."""
    u = rng.normal(size=(g, n_max, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    p = u * np.array([0.06, 0.04, 0.03])
    nrm = -u + 0.3 * rng.normal(size=u.shape)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    com = rng.normal(scale=0.005, size=(g, 3))
    rho = np.full(g, 0.07)
    nc = rng.integers(3, n_max + 1, g)
    jac = rng.normal(scale=0.05, size=(g, n_max, 3, n_a))
    lim = np.array([[0.0, 2.4], [-0.5, 0.5], [0.0, 0.8]])
    joints = rng.uniform(lim[:, 0], lim[:, 1], (g, 3))
    return dict(points=p, normals=nrm, com=com, rho=rho, n_contacts=nc, contact_jacobians=jac,
                joint_values=joints, joint_limits=lim)


@pytest.fixture(scope="module")
def grasps():
    return random_grasps(np.random.default_rng(7), 24)


@pytest.fixture(scope="module")
def base_metrics(grasps):
    return compute_metrics(**grasps)


# ------------------------------------------------------------------- frames / G


def test_contact_frames_are_right_handed_orthonormal_with_normal_last():
    n = np.random.default_rng(0).normal(size=(5, 4, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    R = contact_frames(n)
    assert R.shape == (5, 4, 3, 3)
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(R[..., :, 2], n, atol=1e-12)
    np.testing.assert_array_equal(contact_frames(n), R)  # deterministic


def test_contact_frames_take_first_tangent_from_reference_projection():
    n = np.array([[[0.0, 0.0, 1.0]]])
    R = contact_frames(n, reference=np.array([[[1.0, 1.0, 5.0]]]))
    np.testing.assert_allclose(R[0, 0, :, 0], [2**-0.5, 2**-0.5, 0.0], atol=1e-12)
    # a reference parallel to the normal falls back to the coordinate-axis rule
    np.testing.assert_array_equal(contact_frames(n, reference=n), contact_frames(n))


def test_grasp_matrix_block_is_frame_over_scaled_cross_product():
    p, n = equator(3, 0.05)
    c, rho = np.array([0.01, 0.0, 0.0]), 0.08
    G = grasp_matrix(p, n, c, rho)
    R = contact_frames(n)
    r = (p[0, 1] - c) / rho
    rx = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    np.testing.assert_allclose(G[0, :3, 3:6], R[0, 1])
    np.testing.assert_allclose(G[0, 3:, 3:6], rx @ R[0, 1])
    assert grasp_matrix(p, n, c, rho, soft_finger=True).shape == (1, 6, 12)


def test_grasp_matrix_singular_values_of_six_axis_contacts_are_closed_form():
    """Six contacts at +-a e_x, +-a e_y, +-a e_z (relative to c), any frames.

    Since R_i R_i^T = I, G G^T = sum_i [[I, S_i^T], [S_i, S_i S_i^T]] with
    S_i = [r_i]x, r_i = p_i / rho. sum_i r_i = 0 kills the off-diagonal blocks;
    S S^T = |r|^2 I - r r^T sums to 6 (a/rho)^2 I - 2 (a/rho)^2 I = 4 (a/rho)^2 I.
    So G G^T = diag(6, 6, 6, 4 b^2, 4 b^2, 4 b^2), b = a / rho: the singular values
    are sqrt(6) (three times) and 2 b (three times).
    """
    a, rho = 0.03, 0.05
    p = a * np.concatenate([np.eye(3), -np.eye(3)])[None]
    G = grasp_matrix(p, -p / a, np.zeros(3), rho)
    s = np.linalg.svd(G, compute_uv=False)[0]
    np.testing.assert_allclose(s, [6**0.5] * 3 + [2 * a / rho] * 3, rtol=1e-12)
    m = compute_metrics(p, -p / a, np.zeros(3), rho)
    assert m.loc[0, "Q_A1"] == pytest.approx(2 * a / rho, rel=1e-12)


# --------------------------------------------------------- analytic grasps


def test_symmetric_three_contacts_on_equator_score_one_on_polygon_metrics():
    """Equilateral triangle inscribed in radius r = rho: area 3 sqrt(3)/4 r^2 = Area_max.

    G G^T = diag(3, 3, 3, 1.5, 1.5, 3) for |r_i| = 1 (sum r_i r_i^T = 1.5 (I - e_z e_z^T)),
    so Q_A1 = sqrt(1.5).
    """
    r = 0.05
    p, n = equator(3, r, phase=0.3)
    m = compute_metrics(p, n, np.zeros(3), r).iloc[0]
    assert m["Q_B1"] == pytest.approx(1.0, abs=1e-12)
    assert m["Q_B2"] == pytest.approx(1.0, abs=1e-12)
    assert m["Q_B3"] == pytest.approx(1.0, abs=1e-12)
    assert m["Q_A1"] == pytest.approx(1.5**0.5, rel=1e-12)
    assert m["Q_C2"] > 0 and m["epsilon"] > 0 and m["force_closure"]
    assert m["degenerate"] == ""


def test_two_contacts_have_zero_rank_and_polygon_metrics_without_error():
    p, n = equator(2, 0.05)
    m = compute_metrics(p, n, np.zeros(3), 0.05).iloc[0]
    for name in ["Q_A1", "Q_B2", "Q_B3", "Q_C2", "epsilon"]:
        assert m[name] == 0.0, name
    assert m["Q_B1"] == pytest.approx(1.0)
    assert not m["force_closure"]
    assert m["degenerate"] == "two_contacts"


def test_soft_finger_gives_two_antipodal_contacts_full_rank():
    p, n = equator(2, 0.05)
    hard = compute_metrics(p, n, np.zeros(3), 0.05).loc[0, "Q_A1"]
    soft = compute_metrics(p, n, np.zeros(3), 0.05, soft_finger=True).loc[0, "Q_A1"]
    assert hard == 0.0 and soft > 0.1


def test_q_b1_falls_linearly_with_centroid_offset_and_clips_at_zero():
    p, n = equator(3, 0.05)
    com = np.array([[0.01, 0.0, 0.0], [0.0, 0.2, 0.0]])
    m = compute_metrics(np.repeat(p, 2, 0), np.repeat(n, 2, 0), com, 0.05)
    np.testing.assert_allclose(m["Q_B1"], [1 - 0.01 / 0.05, 0.0], atol=1e-12)


def planar(xy, rho):
    p = np.concatenate([np.asarray(xy, float), np.zeros((len(xy), 1))], axis=1)[None]
    n = np.broadcast_to([0.0, 0.0, -1.0], p.shape).copy()
    n[..., :2] = -p[..., :2]  # tilt inward so that the wrench space is full
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return compute_metrics(p, n, np.zeros(3), rho).iloc[0]


def test_q_b3_of_right_isosceles_triangle_is_three_quarters():
    # angles 90, 45, 45: sum |theta - 60| = 60, theta_max = 240
    m = planar([[0, 0], [1, 0], [0, 1]], rho=2.0)
    assert m["Q_B3"] == pytest.approx(0.75, abs=1e-12)
    assert m["Q_B2"] == pytest.approx(0.5 / (3 * 3**0.5 / 4 * 4.0), rel=1e-12)


def test_q_b3_of_square_is_one_and_of_trapezoid_two_thirds():
    assert planar([[1, 0], [0, 1], [-1, 0], [0, -1]], rho=1.0)["Q_B3"] == pytest.approx(1.0, abs=1e-12)
    # isosceles trapezoid, angles 60, 60, 120, 120: sum |theta - 90| = 120, theta_max = 360
    h = 3**0.5 / 2
    m = planar([[-1, 0], [1, 0], [0.5, h], [-0.5, h]], rho=2.0)
    assert m["Q_B3"] == pytest.approx(2 / 3, abs=1e-12)


def test_q_b2_of_square_inscribed_in_rho_is_one():
    assert planar([[1, 0], [0, 1], [-1, 0], [0, -1]], rho=1.0)["Q_B2"] == pytest.approx(1.0, abs=1e-12)


def test_q_b2_takes_convex_hull_area_when_a_contact_lies_inside():
    # triangle of area 2 with a fourth point inside; Area_max of the 4-gon = 2 rho^2
    m = planar([[-1, 0], [1, 0], [0, 2], [0, 0.5]], rho=2.0)
    assert m["Q_B2"] == pytest.approx(2.0 / 8.0, rel=1e-12)


def test_collinear_contacts_zero_polygon_rank_and_hull():
    p = np.array([[[-0.04, 0, 0], [0.0, 0, 0], [0.04, 0, 0]]])
    n = np.array([[[1.0, 0.2, 0], [0, 1.0, 0.3], [-1.0, 0, 0.2]]])
    m = compute_metrics(p, n / np.linalg.norm(n, axis=-1, keepdims=True), np.array([0, 0.01, 0]), 0.05).iloc[0]
    for name in ["Q_A1", "Q_B2", "Q_B3", "Q_C2", "epsilon"]:
        assert m[name] == 0.0, name
    assert m["degenerate"] == "collinear" and not m["force_closure"]


def test_coincident_contacts_zero_polygon_metrics_and_finite_rest():
    p, n = equator(3, 0.05)
    p = p.copy()
    p[0, 2] = p[0, 1]
    m = compute_metrics(p, n, np.zeros(3), 0.05).iloc[0]
    assert m["Q_B2"] == 0.0 and m["Q_B3"] == 0.0
    assert m["degenerate"] == "coincident"
    assert np.isfinite(m[["Q_A1", "Q_B1", "Q_C2", "epsilon"]].to_numpy(float)).all()


def test_coincident_contacts_q_b2_is_the_area_of_the_distinct_points():
    # four contacts, two of them at one point: the hull is the triangle of the three distinct ones
    p, n = equator(3, 0.05)
    p4 = np.concatenate([p, p[:, :1]], axis=1)
    n4 = np.concatenate([n, n[:, :1]], axis=1)
    m = compute_metrics(p4, n4, np.zeros(3), 0.05).iloc[0]
    assert m["degenerate"] == "coincident"
    triangle = 3 * np.sqrt(3) / 4 * 0.05**2  # equilateral, inscribed in radius 0.05
    area_max = 0.5 * 4 * 0.05**2 * np.sin(2 * np.pi / 4)  # n = 4 contacts
    assert m["Q_B2"] == pytest.approx(triangle / area_max, rel=1e-9)
    assert m["Q_B3"] == 0.0


def test_contacts_sharing_one_normal_give_flat_hull():
    # all normals equal: every wrench has n.f = 1, the hull lies in a hyperplane
    p = np.array([[[0.0, 0, 0.02], [0.01, 0, 0.02], [0, 0.01, 0.02]]])
    n = np.broadcast_to([0.0, 0.0, -1.0], p.shape)
    m = compute_metrics(p, n, np.zeros(3), 0.05).iloc[0]
    assert m["Q_C2"] == 0.0 and m["epsilon"] == 0.0
    assert m["degenerate"] == "flat_hull"


def box_grasp():
    """One contact on each face of a 0.1 x 0.06 x 0.04 box, off the face centres."""
    h = np.array([0.05, 0.03, 0.02])
    p = np.array([[h[0], 0.01, 0.005], [-h[0], -0.008, 0.004], [0.02, h[1], -0.006],
                  [-0.015, -h[1], 0.007], [0.012, 0.01, h[2]], [-0.01, -0.012, -h[2]]])
    n = -np.sign(p) * (np.abs(p) == h)
    return p[None], n[None], np.linalg.norm(h)


def test_six_contact_box_grasp_is_force_closure_with_friction_only():
    p, n, rho = box_grasp()
    m = compute_metrics(p, n, np.zeros(3), rho, mu=0.5).iloc[0]
    assert m["force_closure"] and m["epsilon"] > 0.05 and m["Q_C2"] > 0 and m["Q_A1"] > 0
    assert m["degenerate"] == ""
    frictionless = compute_metrics(p, n, np.zeros(3), rho, mu=0.0).iloc[0]
    assert not frictionless["force_closure"] and frictionless["epsilon"] == 0.0


def test_fewer_than_two_contacts_label_and_zeros():
    p = np.full((2, 3, 3), np.nan)
    p[1, 0] = [0.05, 0, 0]
    n = np.full((2, 3, 3), np.nan)
    n[1, 0] = [-1.0, 0, 0]
    m = compute_metrics(p, n, np.zeros(3), 0.05, n_contacts=np.array([0, 1]))
    assert list(m["degenerate"]) == ["too_few_contacts"] * 2
    assert (m[["Q_A1", "Q_B2", "Q_B3", "Q_C2", "epsilon"]].to_numpy() == 0).all()
    assert m.loc[1, "Q_B1"] == pytest.approx(0.0)


# ----------------------------------------------------------------- Q_D1, Q_D2


def test_posture_is_one_at_mid_range_and_zero_at_a_limit():
    lim = np.array([[0.0, 2.0]])
    np.testing.assert_allclose(posture_metric(np.array([[1.0], [0.0], [2.0], [3.0]]), lim), [1, 0, 0, 0])


def test_posture_of_two_joints_averages_squared_offsets_skipping_fixed_joints():
    lim = np.array([[0.0, 2.0], [-1.0, 1.0], [0.5, 0.5]])  # the last has no range
    y = np.array([[1.0, 0.5, 0.5]])  # offsets 0 and 0.5 of the half-range
    assert posture_metric(y, lim)[0] == pytest.approx(1 - (0 + 0.25) / 2)
    m = compute_metrics(*equator(3, 0.05), np.zeros(3), 0.05, joint_values=y, joint_limits=lim)
    assert m.loc[0, "Q_D1"] == pytest.approx(0.875)


def equator_jacobian(radius: float, cols):
    p, n = equator(3, radius)
    J = np.zeros((1, 3, 3, len(cols)))
    for k, col in enumerate(cols):
        if col == "tx":
            J[0, :, :, k] = [1.0, 0.0, 0.0]
        elif col == "wz":
            J[0, :, :, k] = np.cross([0.0, 0.0, 1.0], p[0])
    return p, n, J


def test_q_d2_of_translation_and_spin_is_rho():
    """Equator contacts at radius R, rho free, J = [translation e_x | spin about e_z].

    (G+)^T = (G G^T)^-1 G with G G^T = D = diag(3, 3, 3, 1.5 b^2, 1.5 b^2, 3 b^2), b = R / rho.
    G J_h col 1 = [3 e_x; sum r_i x e_x] = [3 e_x; 0]; col 2 = [sum v_i; sum r_i x (e_z x p_i)]
    = [0; 3 R^2 / rho e_z]. So H = [[e_x, 0], [0, rho e_z]]: singular values 1 and rho.
    """
    p, n, J = equator_jacobian(0.04, ["tx", "wz"])
    m = compute_metrics(p, n, np.zeros(3), 0.25, contact_jacobians=J).iloc[0]
    assert m["Q_D2"] == pytest.approx(0.25, rel=1e-10)


def test_q_d2_is_zero_when_an_actuator_moves_no_contact():
    p, n, J = equator_jacobian(0.04, ["tx", "none"])
    m = compute_metrics(p, n, np.zeros(3), 0.25, contact_jacobians=J).iloc[0]
    assert m["Q_D2"] == 0.0 and m["degenerate"] == "rank_deficient"


def test_joint_metrics_are_nan_only_when_their_inputs_are_missing():
    m = compute_metrics(*equator(3, 0.05), np.zeros(3), 0.05).iloc[0]
    assert np.isnan(m["Q_D1"]) and np.isnan(m["Q_D2"])
    assert np.isfinite(m[["Q_A1", "Q_B1", "Q_B2", "Q_B3", "Q_C2", "epsilon"]].to_numpy(float)).all()


# ------------------------------------------------------------------ invariances


def test_scaling_object_contacts_and_rho_changes_no_metric(grasps, base_metrics):
    s = 3.7
    scaled = dict(grasps, points=grasps["points"] * s, com=grasps["com"] * s, rho=grasps["rho"] * s,
                  contact_jacobians=grasps["contact_jacobians"] * s)  # revolute joints: v scales with size
    m = compute_metrics(**scaled)
    np.testing.assert_allclose(m[ALL], base_metrics[ALL], rtol=1e-6, atol=1e-12)


def test_rotating_points_normals_com_and_jacobians_changes_no_metric(grasps, base_metrics):
    Q = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    rotated = dict(grasps, points=grasps["points"] @ Q.T, normals=grasps["normals"] @ Q.T,
                   com=grasps["com"] @ Q.T,
                   contact_jacobians=np.einsum("ij,gnja->gnia", Q, grasps["contact_jacobians"]))
    m = compute_metrics(**rotated)
    np.testing.assert_allclose(m[ALL], base_metrics[ALL], rtol=1e-6, atol=1e-12)


def test_permuting_contacts_changes_no_metric(grasps, base_metrics):
    rng = np.random.default_rng(3)
    perm = dict(grasps)
    for key in ["points", "normals", "contact_jacobians"]:
        perm[key] = grasps[key].copy()
    for i, k in enumerate(grasps["n_contacts"]):
        order = rng.permutation(k)
        for key in ["points", "normals", "contact_jacobians"]:
            perm[key][i, :k] = grasps[key][i, order]
    m = compute_metrics(**perm)
    np.testing.assert_allclose(m[ALL], base_metrics[ALL], rtol=1e-6, atol=1e-12)


def test_epsilon_is_positive_exactly_when_force_closure(base_metrics):
    fc = base_metrics["force_closure"].to_numpy()
    np.testing.assert_array_equal(base_metrics["epsilon"].to_numpy() > 0, fc)
    assert 0 < fc.sum() < len(fc)  # both cases are exercised


def test_every_value_is_finite_and_polygon_metrics_in_unit_interval(base_metrics):
    assert np.isfinite(base_metrics[ALL].to_numpy(float)).all()
    for name in ["Q_B1", "Q_B2", "Q_B3", "Q_D1", "Q_D2"]:
        assert base_metrics[name].between(0, 1).all(), name


# ------------------------------------------------------------- batch handling


def test_padding_rows_are_ignored_and_groups_keep_input_order(grasps, base_metrics):
    padded = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in grasps.items()}
    for i, k in enumerate(grasps["n_contacts"]):
        padded["points"][i, k:] = np.nan
        padded["normals"][i, k:] = np.nan
    m = compute_metrics(**padded)
    np.testing.assert_allclose(m[ALL], base_metrics[ALL], rtol=1e-12)
    i = int(np.argmax(grasps["n_contacts"] == 4))
    k = 4
    one = compute_metrics(grasps["points"][i:i + 1, :k], grasps["normals"][i:i + 1, :k], grasps["com"][i],
                          grasps["rho"][i], contact_jacobians=grasps["contact_jacobians"][i:i + 1, :k],
                          joint_values=grasps["joint_values"][i:i + 1], joint_limits=grasps["joint_limits"])
    np.testing.assert_allclose(one.loc[0, ALL].to_numpy(float), base_metrics.loc[i, ALL].to_numpy(float),
                               rtol=1e-12)


def test_degenerate_counts_are_returned_and_logged(caplog):
    p, n = equator(3, 0.05)
    p2 = np.concatenate([p, p, p])
    n2 = np.concatenate([n, n, n])
    with caplog.at_level(logging.INFO, logger="graspqm.metrics"):
        m = compute_metrics(p2, n2, np.zeros(3), 0.05, n_contacts=np.array([3, 2, 2]))
    assert m.attrs["degenerate_counts"] == {"two_contacts": 2}
    assert degenerate_counts(m) == {"two_contacts": 2}
    assert "two_contacts" in caplog.text
    assert set(m["degenerate"]) <= set(DEGENERATE) | {""}
    assert list(m.columns) == [*SEVEN, "epsilon", "force_closure", "degenerate"]


@pytest.mark.parametrize(
    "kwargs, key",
    [
        (dict(normals=np.zeros((1, 2, 3))), "normals"),
        (dict(rho=-1.0), "rho"),
        (dict(n_contacts=np.array([4])), "n_contacts"),
        (dict(com=np.zeros(2)), "com"),
        (dict(contact_jacobians=np.zeros((1, 3, 3))), "contact_jacobians"),
        (dict(joint_values=np.zeros((1, 2))), "joint_limits"),
    ],
)
def test_bad_inputs_raise_input_error_naming_the_argument(kwargs, key):
    p, n = equator(3, 0.05)
    args = dict(points=p, normals=n, com=np.zeros(3), rho=0.05) | kwargs
    with pytest.raises(InputError) as e:
        compute_metrics(**args)
    assert key in str(e.value)
