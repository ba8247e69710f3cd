"""A hand's URDF in a pybullet client, with its joints and links named: written once.

The physics (:class:`graspqm.simulation.World`), the renderer (:mod:`graspqm.render`) and
the hand check (:func:`graspqm.hand_summary.pybullet_joint_indices`) all load a hand this
way, so they agree on which pybullet index is which joint and link.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

import pybullet as p

from .errors import InputError


@dataclass(frozen=True)
class BulletHand:
    """A loaded hand: its pybullet ``body``, joint name -> joint index, link name -> link
    index (the URDF's root link is -1, pybullet's base) and the root link's name."""

    body: int
    joint_index: dict[str, int]
    link_index: dict[str, int]
    root_link: str

    def joint_ids(self, names: Sequence[str], urdf_path) -> list[int]:
        """pybullet joint indices of ``names``, in that order; an error names the URDF when one is absent."""
        missing = [n for n in names if n not in self.joint_index]
        if missing:
            raise InputError(urdf_path, f"joints {missing} not found by pybullet", key="joints")
        return [self.joint_index[n] for n in names]


def load_bullet_hand(urdf_path: str | os.PathLike, client: int, *, fixed_base: bool,
                     position: Sequence[float] = (0.0, 0.0, 0.0), flags: int = 0) -> BulletHand:
    """Load ``urdf_path`` into pybullet ``client`` and name its joints and links.

    Raises
    ------
    InputError
        When pybullet cannot load the URDF.
    """
    try:
        body = p.loadURDF(str(urdf_path), basePosition=list(position), useFixedBase=fixed_base, flags=flags,
                          physicsClientId=client)
    except p.error as e:
        raise InputError(urdf_path, f"pybullet cannot load this URDF: {e}") from None
    root = p.getBodyInfo(body, physicsClientId=client)[0].decode()
    joints, links = {}, {root: -1}
    for j in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, j, physicsClientId=client)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    return BulletHand(body, joints, links, root)
