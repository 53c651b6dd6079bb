"""The docking platform in pybullet: bodies, buffer legs, ring contact and capture latches."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pybullet

from dock_sim.core import geometry
from dock_sim.core.config import SimConfig
from dock_sim.core.errors import PhysicsError
from dock_sim.core.geometry import Array
from dock_sim.core.models import Layout, RigidBodySpec, build_layout


class BodyState(NamedTuple):
    """Pose and twist of a body's centre of mass, in dock_world."""

    position: Array
    rotation: Array
    velocity: Array
    angular_velocity: Array


class Loads(NamedTuple):
    """What the interface and the legs carry at one instant."""

    force: Array            # on the target ring from the chaser, dock_world, N
    torque: Array           # about the target port origin, dock_world, N*m
    leg_force: Array        # (6,) compressive positive, N
    leg_stroke: Array       # (6,) length minus design length, m
    contact_vertices: int   # polygon vertices bearing (or latched)
    stored_energy: float    # legs plus contact springs, J
    dissipation_rate: float  # legs plus contact dampers, W


class InterfaceLoad(NamedTuple):
    """The ring-ring load: on the ring (the chaser gets the opposite force)."""

    force: Array          # on the target ring, dock_world, N
    torque_ring: Array    # on the ring about its centre of mass
    torque_chaser: Array  # on the chaser about its centre of mass
    torque_port: Array    # on the ring about the target port origin
    bearing: int          # polygon vertices bearing (all of them once latched)
    stored: float         # spring energy, J
    dissipating: float    # damper power, W


_ZERO = np.zeros(3)
_ZERO.flags.writeable = False
_NO_LOAD = InterfaceLoad(_ZERO, _ZERO, _ZERO, _ZERO, 0, 0.0, 0.0)


def _cross(a: Array, b: Array) -> Array:
    """a x b for 3-vectors (np.cross costs tens of microseconds per call; this costs one)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def _skew(w: Array) -> Array:
    """The matrix [w]x with [w]x v = w x v."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _axial(m: Array) -> Array:
    """The vector sum_lm eps_klm M_lm: for M = sum_i a_i b_i^T it is sum_i a_i x b_i."""
    return np.array([m[1, 2] - m[2, 1], m[2, 0] - m[0, 2], m[0, 1] - m[1, 0]])


class DockingPlatform:
    """One docking test: chaser, target ring on six buffer legs, and the target (or floor).

    Each instance owns its pybullet physics client in DIRECT mode, so many can run in one
    process. There is no gravity: the chamber's test platform is gravity-compensated.
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.layout: Layout = build_layout(config)
        self._client = pybullet.connect(pybullet.DIRECT)
        if self._client < 0:
            raise PhysicsError('pybullet could not start a DIRECT physics client')
        try:
            self._build()
        except pybullet.error as err:
            self.close()
            raise PhysicsError(f'pybullet could not build the platform: {err}') from err

    # -- construction --------------------------------------------------------------------------

    def _build(self) -> None:
        cfg, c = self.config, self._client
        pybullet.resetSimulation(physicsClientId=c)
        pybullet.setGravity(0.0, 0.0, 0.0, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(fixedTimeStep=cfg.time_step, numSubSteps=0,
                                           deterministicOverlappingPairs=1,
                                           physicsClientId=c)
        self.chaser_id = self._add_body(self.layout.chaser)
        self.ring_id = self._add_body(self.layout.ring)
        self.target_id = (self._add_body(self.layout.target)
                          if self.layout.target is not None else None)

        n = cfg.ring.polygons
        radius = cfg.ring.radius
        # Chaser ring polygon, in the chaser body frame (its ring plane is at +port_offset).
        self._chaser_vertices = geometry.ring_vertices(n, radius, cfg.chaser.port_offset)
        self._latches = np.array(geometry.latch_indices(n))
        # Contact and latch stiffness per vertex: the configured totals act when the whole
        # face bears, so the ring's stiffness per unit of circumference does not depend on N.
        self._k_vertex = cfg.contact.stiffness / n
        self._c_vertex = cfg.contact.damping / n
        self._face_outer = radius + 0.5 * cfg.ring.face_width
        self._face_inner = radius - 0.5 * cfg.ring.face_width
        self._reach = radius  # farthest a chaser vertex lies from its ring centre

        ring_joints, base_joints = geometry.leg_joints(cfg.legs, cfg.ring)
        self._ring_joints = ring_joints  # ring frame (the ring's COM is its centre)
        # Base joints in the target body frame; in the equivalent model that frame is fixed.
        self._base_joints = base_joints - self.layout.target_com_from_port
        self._design_length = np.linalg.norm(ring_joints - base_joints, axis=1)
        self._k_leg = cfg.buffer.stiffness
        self._c_leg = cfg.buffer.damping
        self._preload = cfg.buffer.preload

        self.latched = False
        self._anchor_map = np.zeros((3, 3))
        self._anchor_offset = np.zeros(3)
        vertices = self._chaser_vertices
        self._n_vertices = float(len(vertices))
        self._s1 = vertices.sum(axis=0)
        self._s2 = vertices.T @ vertices
        self._fixed_target = BodyState(self.layout.target_com_from_port, np.eye(3),
                                       np.zeros(3), np.zeros(3))

    def _add_body(self, spec: RigidBodySpec) -> int:
        c = self._client
        body = pybullet.createMultiBody(
            baseMass=spec.mass, baseCollisionShapeIndex=-1, baseVisualShapeIndex=-1,
            basePosition=spec.position.tolist(),
            baseOrientation=geometry.matrix_to_quaternion(spec.rotation),
            physicsClientId=c)
        # No drag in vacuum, no sleeping: pybullet's defaults would damp and freeze the bodies.
        pybullet.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0,
                                localInertiaDiagonal=list(spec.inertia),
                                activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
                                physicsClientId=c)
        pybullet.resetBaseVelocity(body, spec.velocity.tolist(),
                                   spec.angular_velocity.tolist(), physicsClientId=c)
        return body

    def close(self) -> None:
        """Disconnect this instance's physics client (idempotent)."""
        if self._client >= 0:
            try:
                pybullet.disconnect(physicsClientId=self._client)
            except pybullet.error:
                pass
            self._client = -1

    # -- state accessors -----------------------------------------------------------------------

    def body_state(self, body: int | None) -> BodyState:
        """Pose and twist of a body (the fixed platform when `body` is None)."""
        if body is None:
            return self._fixed_target
        c = self._client
        position, orientation = pybullet.getBasePositionAndOrientation(body, physicsClientId=c)
        velocity, angular = pybullet.getBaseVelocity(body, physicsClientId=c)
        rotation = np.array(pybullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        return BodyState(np.array(position), rotation, np.array(velocity), np.array(angular))

    def states(self) -> tuple[BodyState, BodyState, BodyState]:
        """Chaser, ring and target (or fixed platform) states."""
        return (self.body_state(self.chaser_id), self.body_state(self.ring_id),
                self.body_state(self.target_id))

    def kinetic_energy(self, states: tuple[BodyState, ...]) -> float:
        """Translational plus rotational kinetic energy of the moving bodies, J."""
        specs = [self.layout.chaser, self.layout.ring]
        if self.layout.target is not None:
            specs.append(self.layout.target)
        total = 0.0
        for spec, state in zip(specs, states):
            w_body = state.rotation.T @ state.angular_velocity
            total += 0.5 * spec.mass * float(state.velocity @ state.velocity)
            total += 0.5 * float(np.dot(np.asarray(spec.inertia) * w_body, w_body))
        return total

    def momentum(self, states: tuple[BodyState, ...]) -> Array:
        """Total linear momentum of the moving bodies, kg*m/s."""
        total = self.layout.chaser.mass * states[0].velocity
        total = total + self.layout.ring.mass * states[1].velocity
        if self.layout.target is not None:
            total = total + self.layout.target.mass * states[2].velocity
        return total

    def relative_tilt_and_offset(self, chaser: BodyState, ring: BodyState) -> tuple[float, float]:
        """Angle (rad) between the ring axes, and lateral distance (m) of the ring centres."""
        axis_c = chaser.rotation[:, 0]
        axis_r = ring.rotation[:, 0]
        tilt = math.acos(max(-1.0, min(1.0, float(axis_c @ axis_r))))
        centre = chaser.position + chaser.rotation @ self.layout.chaser_port - ring.position
        local = ring.rotation.T @ centre
        return tilt, math.hypot(local[1], local[2])

    # -- loads ---------------------------------------------------------------------------------

    def loads(self, chaser: BodyState, ring: BodyState, target: BodyState) -> tuple[
            Loads, Array, Array, Array, Array, Array, Array]:
        """Interface and leg loads at this state, and the force and torque on each body.

        Returns the Loads, then force and torque (about the centre of mass, dock_world) on the
        chaser, on the ring and on the target.
        """
        port_origin = target.position - target.rotation @ self.layout.target_com_from_port
        iface = self._interface(chaser, ring, port_origin)
        leg_force, leg_stroke, fl_ring, tl_ring, fl_base, tl_base, e_l, p_l = self._legs(
            ring, target)
        loads = Loads(force=iface.force, torque=iface.torque_port,
                      leg_force=leg_force, leg_stroke=leg_stroke, contact_vertices=iface.bearing,
                      stored_energy=iface.stored + e_l,
                      dissipation_rate=iface.dissipating + p_l)
        return (loads, -iface.force, iface.torque_chaser, iface.force + fl_ring,
                iface.torque_ring + tl_ring, fl_base, tl_base)

    def _interface(self, chaser: BodyState, ring: BodyState,
                   port_origin: Array) -> InterfaceLoad:
        """Ring-ring contact before capture, the latch clamp after it.

        Before capture each chaser polygon vertex that has passed the target ring's face plane
        inside the face annulus pushes along the face normal with a linear Kelvin-Voigt force
        k delta + c d(delta)/dt (the textbook law whose bounce has the closed form in
        REFERENCE.md; the contact ends when the penetration, not the force, returns to zero).
        """
        if self.latched:
            return self._latch(chaser, ring, port_origin)
        normal = ring.rotation[:, 0]
        # Cheap test first: can any chaser vertex reach the face plane at all?
        centre = chaser.position + chaser.rotation @ self.layout.chaser_port
        axis_local = ring.rotation.T @ chaser.rotation
        lean = self._reach * math.hypot(axis_local[0, 1], axis_local[0, 2])
        if float((centre - ring.position) @ normal) + lean <= 0.0:
            return _NO_LOAD

        from_chaser = self._chaser_vertices @ chaser.rotation.T
        from_ring = from_chaser + (chaser.position - ring.position)
        local = from_ring @ ring.rotation
        depth = local[:, 0]
        bearing = depth > 0.0
        if not bearing.any():
            return _NO_LOAD
        rho = np.hypot(local[:, 1], local[:, 2])
        angle = np.arctan2(local[:, 2], local[:, 1])
        n = self.config.ring.polygons
        bearing &= rho <= geometry.polygon_radius(n, self._face_outer, angle)
        bearing &= rho >= geometry.polygon_radius(n, self._face_inner, angle)
        if not bearing.any():
            return _NO_LOAD
        from_chaser = from_chaser[bearing]
        from_ring = from_ring[bearing]
        v_chaser = chaser.velocity + from_chaser @ _skew(chaser.angular_velocity).T
        v_ring = ring.velocity + from_ring @ _skew(ring.angular_velocity).T
        delta = depth[bearing]
        delta_rate = (v_chaser - v_ring) @ normal
        magnitude = self._k_vertex * delta + self._c_vertex * delta_rate
        # Every vertex force lies along the normal, so the moments need only the weighted
        # lever arms: sum_i (r_i x f_i n) = (sum_i f_i r_i) x n.
        total = float(magnitude.sum()) * normal
        arm_ring = magnitude @ from_ring
        arm_chaser = magnitude @ from_chaser
        return InterfaceLoad(
            force=total,
            torque_ring=_cross(arm_ring, normal),
            torque_chaser=-_cross(arm_chaser, normal),
            torque_port=_cross(arm_ring + float(magnitude.sum()) *
                                 (ring.position - port_origin), normal),
            bearing=int(bearing.sum()),
            stored=0.5 * self._k_vertex * float(delta @ delta),
            dissipating=self._c_vertex * float(delta_rate @ delta_rate))

    def _latch(self, chaser: BodyState, ring: BodyState, port_origin: Array) -> InterfaceLoad:
        """Latched rings: every chaser vertex tied to its anchor on the target face.

        Each of the N vertex springs (k/N, c/N per vertex, in all three directions) is affine
        in the vertex's body coordinates v_i, so their sums need only the polygon's moments
        N, s1 = sum v_i and S = sum v_i v_i^T: the same loads as summing N vertices, at the
        cost of a few 3x3 products.
        """
        r_c, r_r = chaser.rotation, ring.rotation
        w_c, w_r = chaser.angular_velocity, ring.angular_velocity
        # Vertex separation d_i = e + E v_i and its rate d'_i = e' + E' v_i.
        anchor_offset = r_r @ self._anchor_offset
        e = chaser.position - ring.position - anchor_offset
        big_e = r_c - r_r @ self._anchor_map
        e_rate = chaser.velocity - ring.velocity - _cross(w_r, anchor_offset)
        big_e_rate = _skew(w_c) @ r_c - _skew(w_r) @ r_r @ self._anchor_map
        # Force on the ring from vertex i: f_i = h + H v_i.
        k, c = self._k_vertex, self._c_vertex
        h = k * e + c * e_rate
        big_h = k * big_e + c * big_e_rate
        n, s1, s2 = self._n_vertices, self._s1, self._s2
        force = n * h + big_h @ s1
        arm = r_c @ s1
        spin = _axial(r_c @ s2 @ big_h.T)  # sum_i (R_c v_i) x (H v_i)
        own = _cross(arm, h) + spin      # sum_i (R_c v_i) x f_i
        to_ring = chaser.position - ring.position
        stored = 0.5 * k * (n * float(e @ e) + 2.0 * float(e @ big_e @ s1)
                            + float(np.trace(big_e @ s2 @ big_e.T)))
        dissipating = c * (n * float(e_rate @ e_rate) + 2.0 * float(e_rate @ big_e_rate @ s1)
                           + float(np.trace(big_e_rate @ s2 @ big_e_rate.T)))
        return InterfaceLoad(
            force=force,
            torque_ring=_cross(to_ring, force) + own,
            torque_chaser=-own,
            torque_port=_cross(chaser.position - port_origin, force) + own,
            bearing=n,
            stored=stored,
            dissipating=dissipating)

    def _legs(self, ring: BodyState, target: BodyState) -> tuple[
            Array, Array, Array, Array, Array, Array, float, float]:
        """Six axial spring-dampers from the target's base joints to the ring's joints."""
        ring_arm = self._ring_joints @ ring.rotation.T
        base_arm = self._base_joints @ target.rotation.T
        span = (ring.position + ring_arm) - (target.position + base_arm)
        length = np.linalg.norm(span, axis=1)
        axis = span / length[:, None]
        v_ring = ring.velocity + ring_arm @ _skew(ring.angular_velocity).T
        v_base = target.velocity + base_arm @ _skew(target.angular_velocity).T
        rate = np.einsum('ij,ij->i', v_ring - v_base, axis)
        stroke = length - self._design_length
        tension = self._k_leg * stroke + self._c_leg * rate - self._preload
        pull = tension[:, None] * axis  # on the base, towards the ring
        f_base = pull.sum(axis=0)
        t_base = _axial(base_arm.T @ pull)
        t_ring = -_axial(ring_arm.T @ pull)
        stored = float(0.5 * self._k_leg * (stroke @ stroke) - self._preload * stroke.sum())
        dissipating = float(self._c_leg * (rate @ rate))
        return -tension, stroke, -f_base, t_ring, f_base, t_base, stored, dissipating

    # -- capture and stepping ------------------------------------------------------------------

    def latch_points_bearing(self, chaser: BodyState, ring: BodyState) -> bool:
        """True when the three latch vertices of the chaser ring all touch the target face."""
        latch = self._chaser_vertices[self._latches]
        world = chaser.position + latch @ chaser.rotation.T
        depth = (world - ring.position) @ ring.rotation[:, 0]
        return bool(np.all(depth >= 0.0))

    def engage_latches(self, chaser: BodyState, ring: BodyState) -> None:
        """Tie every chaser vertex to the point of the target face it touches now.

        The anchor is the vertex projected onto the face plane, so the axial spring keeps the
        force it had and the lateral clamp starts unstressed: no jump in the docking force.
        In the ring frame the anchor of body vertex v is u = G v + g (an affine map).
        """
        project = np.diag([0.0, 1.0, 1.0])
        self._anchor_map = project @ ring.rotation.T @ chaser.rotation
        self._anchor_offset = project @ ring.rotation.T @ (chaser.position - ring.position)
        self.latched = True

    def apply_and_step(self, states: tuple[BodyState, BodyState, BodyState],
                       forces: tuple[Array, Array, Array, Array, Array, Array]) -> None:
        """Apply force and torque (about the centre of mass) on chaser, ring and target, then
        advance one time step."""
        c = self._client
        f_c, t_c, f_r, t_r, f_t, t_t = forces
        for body, state, force, torque in ((self.chaser_id, states[0], f_c, t_c),
                                           (self.ring_id, states[1], f_r, t_r),
                                           (self.target_id, states[2], f_t, t_t)):
            if body is None:
                continue
            pybullet.applyExternalForce(body, -1, force.tolist(), state.position.tolist(),
                                        pybullet.WORLD_FRAME, physicsClientId=c)
            pybullet.applyExternalTorque(body, -1, torque.tolist(), pybullet.WORLD_FRAME,
                                         physicsClientId=c)
        pybullet.stepSimulation(physicsClientId=c)
