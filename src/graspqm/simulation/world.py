"""The pybullet world of a shard: a table plane, one object, one floating hand.

Built once per shard (:class:`World`); every trial starts from a saved state
(``restoreState``) of the object settled in one stable pose with one weight
variant, and re-issues everything ``restoreState`` does not restore: gravity,
mass and inertia (in ONE ``changeDynamics`` call: a lone ``mass=`` replaces the
inertia by a box estimate), friction, the hand constraint's pivot and every motor
target (docs/simulation.md, "The world").

Frames: the object body's base frame is the mesh (object) frame; its inertial frame
sits at the centre of mass with the principal axes of the variants' inertia, and
pybullet reports and resets the *inertial* frame. The hand's base link is its palm;
the constraint that carries it (the arm) holds the palm frame.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pybullet as p

from ..bullet_hand import load_bullet_hand
from ..errors import InputError
from ..hands import joint_caps
from ..urdf import ancestors

LOG = logging.getLogger("graspqm.simulation")

#: where the hand waits while the object settles (m, world): far above the table
PARK = (0.0, 0.0, 3.0)


@dataclass
class Rest:
    """The object settled in one stable pose with one weight variant.

    Attributes
    ----------
    state : int
        pybullet state id (``saveState``), or -1 when the object did not settle.
    ok : bool
        The object came to rest in the stable pose.
    com_pos : (3,) float
        Inertial-frame position at rest (world).
    com_orn : (4,) float
        Inertial-frame quaternion at rest (x, y, z, w).
    obj_pos, obj_orn
        Object (mesh) frame pose at rest.
    up : (3,) tuple of float
        The world z axis in the inertial frame at rest (for tilt checks).
    reason : str
        Why not ok ("" when ok).
    """

    state: int
    ok: bool
    com_pos: tuple
    com_orn: tuple
    obj_pos: tuple
    obj_orn: tuple
    up: tuple
    reason: str = ""


def up_axis(orn: Sequence[float]) -> tuple:
    """World z axis seen in a body frame of orientation ``orn``: the third row of its rotation matrix."""
    return tuple(p.getMatrixFromQuaternion(orn)[6:9])


def tilt(up0: Sequence[float], orn: Sequence[float]) -> float:
    """Angle (rad) between the body's up direction at rest ``up0`` and now (plain math: called every tick)."""
    up = p.getMatrixFromQuaternion(orn)
    c = up0[0] * up[6] + up0[1] * up[7] + up0[2] * up[8]
    return math.acos(max(-1.0, min(1.0, c)))


class World:
    """Table + object + floating hand in one pybullet DIRECT client.

    Parameters
    ----------
    obj : graspqm.objects.ObjectModel
    hand : graspqm.hands.HandModel
    protocol : Protocol
    variants : sequence of str
        The weight variants this shard uses (names in ``obj.properties.variants``).
    """

    def __init__(self, obj, hand, protocol, variants: Sequence[str]):
        self.obj_model, self.hand_model, self.protocol = obj, hand, protocol
        props = obj.properties
        for v in variants:
            if v not in props.variants:
                raise InputError(getattr(obj, "convex_path", None), f"weight variant {v!r} not in the object's "
                                 f"variants {sorted(props.variants)}", key="variants")
        self.variants = list(variants)
        self.step_seconds = 0.0   # wall time inside stepSimulation
        self.n_steps = 0
        self.phase_steps: dict[str, int] = {}       # steps and their stepSimulation time per protocol
        self.phase_seconds: dict[str, float] = {}   # phase (``phase``), for the benchmark's profile
        self._nearest: dict = {}  # link -> pybullet's closest point seen by the last link_distances
        c = self.client = p.connect(p.DIRECT)
        try:
            self._build()
        except Exception:
            p.disconnect(c)
            raise
        self.rests: dict[tuple[int, str], Rest] = {}

    # --------------------------------------------------------------- building
    def _build(self) -> None:
        c, pr = self.client, self.protocol
        p.resetSimulation(physicsClientId=c)
        self._engine_parameters()
        self.plane = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c),
                                       useMaximalCoordinates=int(pr.rigid_object), physicsClientId=c)

        props = self.obj_model.properties
        first = props.variants[self.variants[0]]
        # one inertial frame for every variant: uniform density makes the principal axes the same
        self.com = np.asarray(props.com, dtype=float)
        self.principal = np.asarray(first.principal_axes, dtype=float)
        self.inertial_orn = tuple(float(x) for x in first.principal_quat)
        self.inertia_diag: dict[str, tuple] = {}
        for name in self.variants:
            v = props.variants[name]
            local = self.principal.T @ np.asarray(v.inertia, dtype=float) @ self.principal
            off = np.abs(local - np.diag(np.diag(local))).max()
            if off > 1e-6 * max(np.abs(np.diag(local)).max(), 1e-12):
                LOG.warning("%s: variant %s has principal axes unlike %s (off-diagonal %.3g); its inertia is "
                            "diagonalised in the common frame", props.name, name, self.variants[0], off)
            self.inertia_diag[name] = tuple(float(x) for x in np.diag(local))
        shape = p.createCollisionShape(p.GEOM_MESH, fileName=str(self.obj_model.convex_path), physicsClientId=c)
        if shape < 0:
            raise InputError(self.obj_model.convex_path, "pybullet could not load the convex parts")
        self.body = p.createMultiBody(
            baseMass=float(first.mass), baseCollisionShapeIndex=shape, basePosition=(5.0, 0.0, 1.0),
            baseInertialFramePosition=tuple(self.com), baseInertialFrameOrientation=self.inertial_orn,
            useMaximalCoordinates=int(pr.rigid_object), physicsClientId=c,
        )
        if pr.rigid_object:
            # a rigid body has no damping and may sleep; the multibody it replaces had 0.04 and stayed awake
            # (without the damping a bottle on its side was still rolling after the 0.5 s settle)
            p.changeDynamics(self.body, -1, linearDamping=pr.object_damping, angularDamping=pr.object_damping,
                             activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=c)
        # mesh frame in the inertial frame (to go from pybullet's reported pose to the object frame)
        self.mesh_in_com = p.invertTransform(tuple(self.com), self.inertial_orn)

        h = self.hand_model
        flags = p.URDF_USE_INERTIA_FROM_FILE
        bh = load_bullet_hand(h.urdf_path, c, fixed_base=False, position=PARK, flags=flags)
        self.hand = bh.body
        if bh.root_link != h.palm_link:
            raise InputError(h.sidecar_path, f"palm link {h.palm_link!r} must be the URDF's root link "
                             f"(root is {bh.root_link!r})", key="palm_link")
        self.link_index = dict(bh.link_index)
        self.link_name = {v: k for k, v in bh.link_index.items()}
        self.grasp_link = self._grasp_links(h.contact_links)
        self.joint_ids = bh.joint_ids(h.joint_names, h.urdf_path)
        self.joint_of_link = {j: i for i, j in enumerate(self.joint_ids)}  # pybullet link index -> q index
        self.prismatic = np.array([t == "prismatic" for t in h.joint_types])
        efforts, close = joint_caps(h)
        self.close_joint = close
        self.caps = np.where(close, efforts * pr.grip_scale, efforts)
        self._caps = [float(x) for x in self.caps]
        self._gains = [float(pr.position_gain)] * len(self.joint_ids)
        # motor targets stay a hair inside the limits: a motor holding a joint against its limit
        # keeps the solver from converging early (measured: ~1.5x the step cost of the Barrett at q_open)
        margin = np.where(self.prismatic, 1e-4, 1e-3)
        lim = np.asarray(h.limits, dtype=float)
        self._lo, self._hi = lim[:, 0] + margin, lim[:, 1] - margin
        # palm frame in the hand base's inertial frame (constraints and resets use the inertial frame)
        dyn = p.getDynamicsInfo(self.hand, -1, physicsClientId=c)
        self.hand_inertial = (dyn[3], dyn[4])
        self.palm_in_com = p.invertTransform(dyn[3], dyn[4])
        self.constraint = p.createConstraint(
            self.hand, -1, -1, -1, p.JOINT_FIXED, (0, 0, 0), parentFramePosition=self.palm_in_com[0],
            childFramePosition=PARK, parentFrameOrientation=self.palm_in_com[1], physicsClientId=c,
        )
        self.hand_links = [-1] + list(range(p.getNumJoints(self.hand, physicsClientId=c)))
        self._hand_friction()
        self.park_q = np.clip(np.zeros(len(self.joint_ids)), self._lo, self._hi)
        self.set_hand_pose(PARK, (0, 0, 0, 1))
        self.set_motors(self.park_q)
        self.initial_state = p.saveState(physicsClientId=c)

    def _engine_parameters(self) -> None:
        pr, c = self.protocol, self.client
        p.setPhysicsEngineParameter(fixedTimeStep=pr.dt, numSolverIterations=int(pr.solver_iterations),
                                    deterministicOverlappingPairs=1, numSubSteps=0, physicsClientId=c)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)

    def close(self) -> None:
        """Disconnect the pybullet client."""
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --------------------------------------------------------------- state
    def set_dynamics(self, variant: str, friction: float) -> None:
        """Mass, inertia and friction of the object; table friction; gravity (none survive ``restoreState``)."""
        c, pr = self.client, self.protocol
        v = self.obj_model.properties.variants[variant]
        friction = max(float(friction), 1e-6)
        # mass and inertia in ONE call: mass alone would replace the inertia by a bounding-box estimate
        p.changeDynamics(self.body, -1, mass=float(v.mass), localInertiaDiagonal=self.inertia_diag[variant],
                         lateralFriction=friction, spinningFriction=0.0, rollingFriction=0.0,
                         frictionAnchor=int(pr.friction_anchor), physicsClientId=c)
        # Bullet multiplies the two bodies' coefficients: this plane value gives object-table = table_friction
        p.changeDynamics(self.plane, -1, lateralFriction=pr.table_friction / friction, physicsClientId=c)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)

    def rest(self, pose_id: int, variant: str) -> Rest:
        """The object settled in stable pose ``pose_id`` with ``variant`` (computed once, then cached)."""
        key = (int(pose_id), variant)
        if key not in self.rests:
            self.rests[key] = self._settle(*key)
        return self.rests[key]

    def _settle(self, pose_id: int, variant: str) -> Rest:
        c, pr = self.client, self.protocol
        props = self.obj_model.properties
        pose = next((sp for sp in props.stable_poses if sp.id == pose_id), None)
        if pose is None:
            raise InputError(None, f"stable pose {pose_id} not in the object's poses "
                             f"{[sp.id for sp in props.stable_poses]}", key="stable_pose")
        T = np.asarray(pose.transform, dtype=float)
        from scipy.spatial.transform import Rotation

        obj_pos = tuple(float(x) for x in T[:3, 3])
        obj_orn = tuple(float(x) for x in Rotation.from_matrix(T[:3, :3]).as_quat())
        com_pos, com_orn = p.multiplyTransforms(obj_pos, obj_orn, tuple(self.com), self.inertial_orn)
        self._clear_contacts(com_orn)
        p.restoreState(self.initial_state, physicsClientId=c)  # the same start whatever settled before
        self._engine_parameters()
        self.set_dynamics(variant, props.variants[variant].friction)
        self.set_hand_pose(PARK, (0, 0, 0, 1), reset=True)
        self.set_motors(self.park_q)  # motor targets are not part of the state either
        p.resetBasePositionAndOrientation(self.body, com_pos, com_orn, physicsClientId=c)
        p.resetBaseVelocity(self.body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
        if pr.rigid_object:  # the start of the settle treated as a trial's start (_clear_contacts)
            start = p.saveState(physicsClientId=c)
            self._clear_contacts(com_orn)
            p.restoreState(start, physicsClientId=c)
            p.removeState(start, physicsClientId=c)
            self._engine_parameters()
            self.set_dynamics(variant, props.variants[variant].friction)
            self.set_motors(self.park_q)
        up0 = up_axis(com_orn)
        self.step(pr.steps(pr.settle_seconds))
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=c)
        speed = float(np.linalg.norm(lin)) + float(np.linalg.norm(ang)) * props.rho
        moved = float(np.linalg.norm(np.subtract(pos[:2], com_pos[:2])))
        t = tilt(up0, orn)
        reason = ""
        if not np.all(np.isfinite(pos)):
            reason = "non-finite pose"
        elif speed > pr.rest_speed:
            reason = f"still moving at {speed:.3g} m/s after {pr.settle_seconds} s"
        elif t > pr.rest_tilt:
            reason = f"tilted {np.degrees(t):.1f} deg away from the stable pose"
        elif moved > pr.approach_move_tol:
            reason = f"slid {moved * 1000:.1f} mm"
        ok = reason == ""
        if not ok:
            LOG.warning("%s: stable pose %d (%s) does not hold in the physics: %s", props.name, pose_id, variant,
                        reason)
        obj_pose = p.multiplyTransforms(pos, orn, *self.mesh_in_com)
        state = p.saveState(physicsClientId=c) if ok else -1
        return Rest(state, ok, pos, orn, obj_pose[0], obj_pose[1], up_axis(orn), reason)

    def start_trial(self, rest: Rest, variant: str, friction: float) -> None:
        """Restore the settled state and re-issue what ``restoreState`` does not restore."""
        c = self.client
        self._clear_contacts(rest.com_orn)
        p.restoreState(rest.state, physicsClientId=c)
        self._engine_parameters()
        self.set_dynamics(variant, friction)  # the hand's friction never changes: set once at build
        # the solver's early termination sums every row, the parked hand's motors included:
        # stale targets from the last trial would change how the object's contacts are solved
        self.set_hand_pose(PARK, (0, 0, 0, 1))
        self.set_motors(self.park_q)

    def _clear_contacts(self, orn=(0, 0, 0, 1)) -> None:
        """Empty every cached contact manifold (``restoreState`` keeps the last trial's, with their impulses).

        The bodies are moved apart and collision detection is run once, which drops every
        contact point beyond the breaking distance; the restore then puts the bodies back.
        Without this a trial depends on the one before it (docs/simulation.md, "Between trials": bit-identical
        repeats need every trial to start from the same solver state).

        A rigid object (``rigid_object``) keeps more of the last trial than its contacts: a repeat
        differed from the 16th digit on after ``restoreState`` or a reset alone (its inertia in world
        axes, which Bullet updates only when it steps the body, would do it). So it is parked in
        ``orn``, the orientation the caller is about to restore, and the world is stepped once
        instead (a step runs the same collision detection); repeats are then bit-identical
        (``test_restore_and_reissue_give_bit_identical_trajectories``).
        """
        c = self.client
        rigid = self.protocol.rigid_object
        p.resetBasePositionAndOrientation(self.body, (0.0, 0.0, 100.0), orn if rigid else (0, 0, 0, 1),
                                          physicsClientId=c)
        p.resetBasePositionAndOrientation(self.hand, (100.0, 0.0, 100.0), (0, 0, 0, 1), physicsClientId=c)
        if rigid:
            p.resetBaseVelocity(self.body, (0, 0, 0), (0, 0, 0), physicsClientId=c)
            p.stepSimulation(physicsClientId=c)  # not a protocol step: the restore that follows undoes it
        else:
            p.performCollisionDetection(physicsClientId=c)

    def _grasp_links(self, contact_links) -> dict[int, int]:
        """Hand link index -> the link a touch on it is recorded as in the realised grasp.

        A contact link is itself; any other link is its nearest ancestor among the contact
        links (the Barrett's spread knuckles sit in the palm, their tops flush with its face:
        a touch there is the palm's, as the planner, which knows only the contact links,
        sees it); a link with no contact-link ancestor stays itself.
        """
        named = set(contact_links)
        out = {}
        for name, li in self.link_index.items():
            # the link itself, then its parents nearest first (the hand model's parsed URDF)
            up = [name, *(j.parent for j in reversed(ancestors(self.hand_model.urdf, name)))]
            out[li] = self.link_index[next((n for n in up if n in named), name)]
        return out

    def _hand_friction(self) -> None:
        for li in self.hand_links:
            # friction combines by product in Bullet: 1 on the hand makes finger-object = the object's friction
            p.changeDynamics(self.hand, li, lateralFriction=1.0, frictionAnchor=int(self.protocol.friction_anchor),
                             physicsClientId=self.client)

    # --------------------------------------------------------------- hand
    def set_hand_pose(self, pos, orn, reset: bool = False, velocity=(0.0, 0.0, 0.0)) -> None:
        """Move the arm's constraint to a palm pose (``reset``: also teleport the hand there,
        moving at ``velocity`` m/s without turning)."""
        c = self.client
        p.changeConstraint(self.constraint, jointChildPivot=pos, jointChildFrameOrientation=orn,
                           maxForce=self.protocol.hand_force, physicsClientId=c)
        if reset:
            com = p.multiplyTransforms(pos, orn, *self.hand_inertial)
            p.resetBasePositionAndOrientation(self.hand, com[0], com[1], physicsClientId=c)
            p.resetBaseVelocity(self.hand, velocity, (0, 0, 0), physicsClientId=c)

    def hand_clearance(self, horizon: float) -> tuple[float, float]:
        """Distances (m) from the hand to the object and to the table, in the physics' own
        shapes (``getClosestPoints``); ``horizon`` where nothing is nearer."""
        c = self.client
        gaps = []
        for body in (self.body, self.plane):
            gap = horizon
            for pt in p.getClosestPoints(self.hand, body, horizon, physicsClientId=c):
                if pt[8] < gap:
                    gap = pt[8]
            gaps.append(gap)
        return gaps[0], gaps[1]

    def reset_joints(self, q: np.ndarray) -> None:
        """Joints to ``q`` (n_q,) at rest, motors holding it."""
        q = np.clip(np.asarray(q, dtype=float), self._lo, self._hi)
        for jid, v in zip(self.joint_ids, q):
            p.resetJointState(self.hand, jid, float(v), 0.0, physicsClientId=self.client)
        self.set_motors(q)

    def set_motors(self, targets: np.ndarray) -> None:
        """Position targets (n_q,) with each joint's force cap."""
        targets = np.minimum(np.maximum(targets, self._lo), self._hi)  # np.clip costs 3x more per tick
        p.setJointMotorControlArray(self.hand, self.joint_ids, p.POSITION_CONTROL, targetPositions=targets.tolist(),
                                    forces=self._caps, positionGains=self._gains, physicsClientId=self.client)

    def set_hold(self, hold, force_scale: float = 1.0) -> None:
        """The hand's hold (:class:`graspqm.simulation.controller.Hold`): gripping joints press
        with their force cap times ``force_scale``; the others hold position with their cap."""
        c = self.client
        targets = np.minimum(np.maximum(hold.targets, self._lo), self._hi)
        pos = [i for i in range(len(self.joint_ids)) if not hold.by_velocity[i]]
        vel = [i for i in range(len(self.joint_ids)) if hold.by_velocity[i]]
        if pos:
            p.setJointMotorControlArray(self.hand, [self.joint_ids[i] for i in pos], p.POSITION_CONTROL,
                                        targetPositions=[float(targets[i]) for i in pos],
                                        forces=[self._caps[i] * (force_scale if hold.grip[i] else 1.0) for i in pos],
                                        positionGains=[self._gains[i] for i in pos], physicsClientId=c)
        if vel:
            p.setJointMotorControlArray(self.hand, [self.joint_ids[i] for i in vel], p.VELOCITY_CONTROL,
                                        targetVelocities=[float(hold.speeds[i]) for i in vel],
                                        forces=[force_scale * self._caps[i] for i in vel], physicsClientId=c)

    def link_distances(self, zone: float) -> dict:
        """Closest distance (m) of each hand link to the object, for the links within ``zone`` m
        (their closest points kept for :meth:`touch_point`)."""
        out: dict = {}
        names = self.link_name
        nearest = self._nearest = {}
        for pt in p.getClosestPoints(self.hand, self.body, zone, physicsClientId=self.client):
            ln = names[pt[3]]
            d = pt[8]
            if d < out.get(ln, math.inf):
                out[ln] = d
                nearest[ln] = pt
        return out

    def touch_point(self, link: str):
        """The closest point of ``link`` to the object seen by the last :meth:`link_distances`
        and the normal into the object there, both in the palm frame; None if not seen."""
        pt = self._nearest.get(link)
        if pt is None:
            return None
        pos, orn = self.palm_pose()
        inv_pos, inv_orn = p.invertTransform(pos, orn)
        R = np.array(p.getMatrixFromQuaternion(inv_orn)).reshape(3, 3)
        point = R @ np.asarray(pt[5]) + np.asarray(inv_pos)
        # contactNormalOnB points from the object (B) to the hand (A): into the object is its opposite
        return point, -(R @ np.asarray(pt[7]))

    def realised_contacts(self) -> tuple[list, np.ndarray, np.ndarray]:
        """What grasps the object now, per hand link in contact, in the object frame.

        Returns
        -------
        links : list of str
            The hand links touching the object, in link-index order; a touch on a link that is
            not a contact link counts for its nearest contact-link ancestor (:meth:`_grasp_links`).
        points : (n, 3) float
            Per link, its contact points on the object averaged with their normal forces as
            weights (m, object frame).
        normals : (n, 3) float
            Per link, the force-weighted mean contact normal, unit, pointing into the object.
        """
        c = self.client
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        obj_pos, obj_orn = p.multiplyTransforms(pos, orn, *self.mesh_in_com)
        inv_pos, inv_orn = p.invertTransform(obj_pos, obj_orn)
        R = np.array(p.getMatrixFromQuaternion(inv_orn)).reshape(3, 3)
        acc: dict = {}
        for pt in p.getContactPoints(bodyA=self.body, bodyB=self.hand, physicsClientId=c):
            # bodyA = object: positionOnA lies on the object; contactNormalOnB points from the hand into the object
            w = max(float(pt[9]), 1e-9)
            a = acc.setdefault(self.grasp_link[pt[4]], [np.zeros(3), np.zeros(3), 0.0])
            a[0] += w * np.asarray(pt[5])
            a[1] += w * np.asarray(pt[7])
            a[2] += w
        links, points, normals = [], [], []
        for li in sorted(acc):
            sp, sn, w = acc[li]
            n = sn / max(np.linalg.norm(sn), 1e-12)
            links.append(self.link_name[li])
            points.append(R @ (sp / w) + np.asarray(inv_pos))
            normals.append(R @ n)
        return links, np.array(points).reshape(-1, 3), np.array(normals).reshape(-1, 3)

    def joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint values and applied motor torques/forces, (n_q,) each."""
        s = p.getJointStates(self.hand, self.joint_ids, physicsClientId=self.client)
        return np.array([x[0] for x in s]), np.array([x[3] for x in s])

    def palm_pose(self) -> tuple:
        """Palm frame (position, quaternion) in the world."""
        pos, orn = p.getBasePositionAndOrientation(self.hand, physicsClientId=self.client)
        return p.multiplyTransforms(pos, orn, *self.palm_in_com)

    # --------------------------------------------------------------- stepping and sensing
    #: Optional callable ``observer(world)`` run after every :meth:`step` call (e.g. a frame
    #: recorder of graspqm.render); ``phase`` names the protocol step under way.
    observer = None
    phase = ""

    def step(self, n: int) -> None:
        """``n`` physics steps; their wall time is added to :attr:`step_seconds`."""
        step, c = p.stepSimulation, self.client
        t0 = time.perf_counter()
        for _ in range(n):
            step(physicsClientId=c)
        dt = time.perf_counter() - t0
        self.step_seconds += dt
        self.n_steps += n
        ph = self.phase
        self.phase_steps[ph] = self.phase_steps.get(ph, 0) + n
        self.phase_seconds[ph] = self.phase_seconds.get(ph, 0.0) + dt
        if self.observer is not None:
            self.observer(self)

    def object_state(self) -> tuple:
        """(com position, quaternion, linear velocity, angular velocity) of the object."""
        c = self.client
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.body, physicsClientId=c)
        return pos, orn, lin, ang

    def object_contacts(self) -> tuple[int, bool, float, set]:
        """Contacts of the object: (n with the hand, touching the table, min distance (m), hand links touched)."""
        pts = p.getContactPoints(bodyA=self.body, physicsClientId=self.client)
        n_hand, table, dmin, links = 0, False, 0.0, set()
        hand, plane = self.hand, self.plane
        for c in pts:
            if c[2] == hand:
                n_hand += 1
                links.add(c[4])
            elif c[2] == plane:
                table = True
            if c[8] < dmin:
                dmin = c[8]
        return n_hand, table, dmin, links

    def hand_contacts(self) -> tuple[int, bool, frozenset]:
        """Contacts of the hand: (n with the object, touching the table, q indices of joints whose link touches)."""
        pts = p.getContactPoints(bodyA=self.hand, physicsClientId=self.client)
        n_obj, table, joints = 0, False, set()
        for c in pts:
            if c[2] == self.body:
                n_obj += 1
            elif c[2] == self.plane:
                table = True
            if c[9] > 0.0 and c[3] in self.joint_of_link:
                joints.add(self.joint_of_link[c[3]])
        return n_obj, table, frozenset(joints)
