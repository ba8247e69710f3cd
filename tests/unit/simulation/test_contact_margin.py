"""Where pybullet puts a contact point on a convex mesh: on the shape inflated by its collision margin.

The realised contacts of an execution (``World.realised_contacts``) are pybullet's
``positionOnA`` on the object's convex parts, loaded as ``GEOM_MESH`` from a file, as here.
Bullet gives every convex shape a collision margin (1 mm for pybullet's meshes) and reports
points on the inflated surface, which is why a realised contact lies about 1 mm outside its
planned point along the normal (docs/simulation.md, "Where the offsets come from").
"""

from __future__ import annotations

import pybullet as p
import pytest
import trimesh


def test_a_mesh_contact_point_lies_one_margin_outside_the_mesh(tmp_path):
    half = 0.02
    path = tmp_path / "cube.obj"
    trimesh.creation.box(extents=[2 * half] * 3).export(path)
    c = p.connect(p.DIRECT)
    try:
        cube = p.createMultiBody(0.1, p.createCollisionShape(p.GEOM_MESH, fileName=str(path), physicsClientId=c),
                                 physicsClientId=c)
        margin = p.getDynamicsInfo(cube, -1, physicsClientId=c)[11]
        assert margin == pytest.approx(0.001)
        # a small sphere 10 mm off the +x face, on the face's centre line: the nearest point on the cube
        r = 0.001
        probe = p.createMultiBody(0, p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=c),
                                  basePosition=[half + 0.010, 0.0, 0.0], physicsClientId=c)
        (pt,) = p.getClosestPoints(cube, probe, 0.05, physicsClientId=c)
        on_cube = pt[5]
        assert on_cube[0] == pytest.approx(half + margin, abs=1e-5)  # on the inflated face, not the face
        assert on_cube[1] == pytest.approx(0.0, abs=1e-6) and on_cube[2] == pytest.approx(0.0, abs=1e-6)
        assert pt[7][0] == pytest.approx(-1.0)  # contactNormalOnB: from the probe into the cube
        # the distance is between the inflated shapes (the sphere's own margin is its radius)
        assert pt[8] == pytest.approx(0.010 - margin - r, abs=1e-5)
    finally:
        p.disconnect(c)
