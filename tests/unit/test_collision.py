"""graspqm.collision: fcl shapes, distances on the real surface, the inside test."""

from __future__ import annotations

import fcl
import numpy as np
import trimesh

from graspqm.collision import ObjectCollider, kdop_sweep
from graspqm.geometry import LinkGeometry, fcl_shapes


def _at(x, y, z):
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def test_small_convex_pieces_become_convex_and_others_bvh():
    box = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    ell = trimesh.boolean.union([trimesh.creation.box(extents=(0.06, 0.02, 0.02)),
                                 trimesh.creation.box(extents=(0.02, 0.06, 0.02),
                                                      transform=_at(0.02, 0.02, 0))])
    two = trimesh.util.concatenate([box, trimesh.creation.box(extents=(0.01, 0.01, 0.01), transform=_at(0.1, 0, 0))])
    assert [type(s) for s, _ in fcl_shapes(box)] == [fcl.Convex]
    assert [type(s) for s, _ in fcl_shapes(ell)] == [fcl.BVHModel]
    assert len(fcl_shapes(two)) == 2
    assert [type(s) for s, _ in fcl_shapes(trimesh.creation.icosphere(subdivisions=3, radius=0.01))] == [fcl.BVHModel]
    assert fcl_shapes(trimesh.Trimesh()) == []


def test_distance_gives_the_nearest_point_on_the_object_and_its_face():
    col = ObjectCollider(trimesh.creation.box(extents=(0.1, 0.1, 0.1)))
    link = LinkGeometry.from_mesh("l", trimesh.creation.box(extents=(0.02, 0.02, 0.02)))
    link.set_transform(_at(0.0, 0.0, 0.08))  # 20 mm above the top face (z = 0.05)
    prox = col.distance(link)
    assert abs(prox.distance - 0.02) < 1e-9
    assert abs(prox.point[2] - 0.05) < 1e-9 and abs(prox.link_point[2] - 0.07) < 1e-9
    np.testing.assert_allclose(col.face_normals[prox.face], [0, 0, 1], atol=1e-12)


def test_coarse_distance_never_exceeds_the_exact_one():
    col = ObjectCollider(trimesh.creation.annulus(r_min=0.03, r_max=0.05, height=0.04))
    link = LinkGeometry.from_mesh("l", trimesh.creation.box(extents=(0.01, 0.01, 0.01)))
    rng = np.random.default_rng(0)
    checked = 0
    for p in rng.uniform(-0.1, 0.1, (40, 3)):
        link.set_transform(_at(*p))
        exact = col.distance(link)
        if not exact.colliding:
            assert col.distance(link, coarse=True).distance <= exact.distance + 1e-12
            checked += 1
    assert checked >= 20  # most samples are clear of the object: the bound was checked, not skipped


def test_a_link_wholly_inside_the_object_is_a_collision():
    col = ObjectCollider(trimesh.creation.box(extents=(0.2, 0.2, 0.2)))
    link = LinkGeometry.from_mesh("l", trimesh.creation.box(extents=(0.02, 0.02, 0.02)))
    # the BVH alone sees no triangle crossing: the reason for the inside test
    link.set_transform(np.eye(4))
    assert not col.crosses_surface(link)
    assert col.collides(link, np.eye(4))
    assert col.collides(link, _at(0.1, 0, 0))  # crossing the face
    assert not col.collides(link, _at(0.3, 0, 0))  # outside


def test_object_pose_moves_the_query_frame():
    col = ObjectCollider(trimesh.creation.box(extents=(0.1, 0.1, 0.1)))
    link = LinkGeometry.from_mesh("l", trimesh.creation.box(extents=(0.02, 0.02, 0.02)))
    link.set_transform(np.eye(4))
    col.set_pose(_at(0.0, 0.0, 0.1))  # object centre 0.1 above the link
    assert abs(col.distance(link).distance - 0.04) < 1e-9
    assert not col.collides(link)
    assert col.inside(np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.0]])).tolist() == [True, False]


def test_kdop_sweep_gives_the_travel_window_of_two_boxes():
    # a 2 cm cube at x = -0.1 moving along +x toward a fixed 10 cm cube centred at 0
    axes = np.eye(3)
    lo, hi = np.array([-0.11, -0.01, -0.01]), np.array([-0.09, 0.01, 0.01])
    fixed_lo, fixed_hi = np.full(3, -0.05), np.full(3, 0.05)
    enter, leave = kdop_sweep(lo, hi, axes @ [1.0, 0, 0], fixed_lo, fixed_hi)
    assert abs(enter - 0.04) < 1e-12 and abs(leave - 0.16) < 1e-12  # faces meet at 4 cm, part at 16 cm
    # moving away they met only before the start (negative travel); past the side, never
    enter, leave = kdop_sweep(lo, hi, axes @ [-1.0, 0, 0], fixed_lo, fixed_hi)
    assert leave < 0
    side = np.array([0.0, 0.07, 0.0])
    enter, leave = kdop_sweep(lo + side, hi + side, axes @ [1.0, 0, 0], fixed_lo, fixed_hi)
    assert enter > leave


def test_kdop_windows_contain_every_touch_of_a_moving_link():
    # a real object and a link moved along random lines: wherever fcl reports a touch
    # (or crossing), the travel lies inside the window the k-DOPs give
    mesh = trimesh.creation.annulus(r_min=0.03, r_max=0.05, height=0.04)
    col = ObjectCollider(mesh)
    link = LinkGeometry.from_mesh("l", trimesh.creation.box(extents=(0.03, 0.01, 0.01)))
    rng = np.random.default_rng(1)
    touched = 0
    for _ in range(30):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        start = -0.15 * d + rng.uniform(-0.04, 0.04, 3)
        R = trimesh.transformations.random_rotation_matrix(rng.random(3))[:3, :3]
        v0 = link.vertices @ R.T + start
        P = v0 @ col.dop_axes.T
        enter, leave = kdop_sweep(P.min(0), P.max(0), col.dop_axes @ d, col.dop_lo, col.dop_hi)
        for t in np.linspace(0.0, 0.3, 121):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, start + t * d
            link.set_transform(T)
            if col.distance(link).distance <= 1e-4:
                touched += 1
                assert enter - 1e-9 <= t <= leave + 1e-9
    assert touched > 0


def test_hull_bound_is_a_lower_bound_and_exact_where_the_object_is_convex():
    rng = np.random.default_rng(2)
    link = LinkGeometry.from_mesh("l", trimesh.creation.cylinder(radius=0.008, height=0.04, sections=16))
    bowl = ObjectCollider(trimesh.creation.annulus(r_min=0.03, r_max=0.05, height=0.04))
    box = ObjectCollider(trimesh.creation.box(extents=(0.1, 0.06, 0.04)))
    exact_on_box = 0
    for _ in range(200):
        T = trimesh.transformations.random_rotation_matrix(rng.random(3))
        T[:3, 3] = rng.uniform(-0.09, 0.09, 3)
        link.set_transform(T)
        for col in (bowl, box):
            exact = col.distance(link)
            if exact.colliding:
                continue
            bound = col.hull_bound(link).distance
            assert bound <= exact.distance + 1e-12
            near = col.distance(link, coarse=True)  # box, hull or the exact answer: never above it
            assert near.distance <= exact.distance + 1e-12
            if col is box:
                exact_on_box += abs(bound - exact.distance) < 1e-6
                if near.face >= 0:  # an exact answer read from the hull: a point on that mesh face
                    assert abs(near.distance - exact.distance) < 1e-6
                    a = col.mesh.triangles[near.face][0]
                    assert abs(col.face_normals[near.face] @ (near.point - a)) < 1e-9
    assert exact_on_box > 150  # GJK converges almost always; the bound is then the distance


def test_apart_never_rules_out_a_link_within_the_limit():
    col = ObjectCollider(trimesh.creation.annulus(r_min=0.03, r_max=0.05, height=0.04))
    link = LinkGeometry.from_mesh("l", trimesh.creation.box(extents=(0.02, 0.01, 0.01)))
    rng = np.random.default_rng(3)
    ruled_out = 0
    for p in rng.uniform(-0.08, 0.08, (300, 3)):
        link.set_transform(_at(*p))
        d = col.distance(link).distance
        for limit in (0.001, 0.005, 0.02):
            if col.apart(link, limit):
                ruled_out += 1
                assert d > limit
    assert ruled_out > 100


def test_first_hits_agree_with_trimesh_ray_casting():
    mesh = trimesh.creation.annulus(r_min=0.03, r_max=0.05, height=0.04)
    col = ObjectCollider(mesh)
    col.set_pose(_at(0.3, 0.0, 0.0))  # the object frame is used whatever the query pose
    rng = np.random.default_rng(4)
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = rng.normal(scale=0.02, size=(200, 3)) - 0.2 * d
    got = col.first_hits(o, d, 0.4)
    want = np.full(200, np.inf)
    loc, ray, _ = mesh.ray.intersects_location(o, d, multiple_hits=True)
    for p, k in zip(loc, ray):
        want[k] = min(want[k], (p - o[k]) @ d[k])
    assert np.isfinite(want).sum() > 100 and (~np.isfinite(want)).sum() > 5  # hits and misses both
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    np.testing.assert_allclose(got[np.isfinite(want)], want[np.isfinite(want)], atol=1e-9)
    np.testing.assert_allclose(col.pose[:3, 3], [0.3, 0, 0])
