"""The per-step loads against brute-force sums over every latch vertex and every leg."""

from __future__ import annotations

import numpy as np
import pytest

from dock_sim.core import geometry
from dock_sim.core.config import SimConfig
from dock_sim.core.geometry import Array
from dock_sim.core.platform import BodyState, DockingPlatform


def skew(w: Array) -> Array:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation(rng: np.random.Generator, angle: float) -> Array:
    """A rotation by `angle` (rad) about a random axis (Rodrigues)."""
    axis = rng.normal(size=3)
    k = skew(axis / np.linalg.norm(axis))
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def perturbed(rng: np.random.Generator, state: BodyState, size: float) -> BodyState:
    """The state moved by about `size` (m, rad, m/s, rad/s) in every component."""
    return BodyState(state.position + size * rng.normal(size=3),
                     rotation(rng, size) @ state.rotation,
                     state.velocity + size * rng.normal(size=3),
                     state.angular_velocity + size * rng.normal(size=3))


def relative_error(got: Array | float, want: Array | float, scale: float) -> float:
    return float(np.max(np.abs(np.asarray(got) - np.asarray(want)))) / scale


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_latch_and_legs_equal_their_per_vertex_and_per_leg_sums(seed: int) -> None:
    """Two-body model latched at a random pose, then every body moved: the loads from the
    polygon's moments and the leg loop equal the loads summed vertex by vertex and leg by leg."""
    rng = np.random.default_rng(seed)
    config = SimConfig.from_params({'model': 'two_body', 'pitch_deg': 5.0})
    platform = DockingPlatform(config)
    try:
        chaser, ring, target = platform.states()
        latched_at = (perturbed(rng, chaser, 0.01), perturbed(rng, ring, 0.01))
        platform.engage_latches(*latched_at)
        chaser, ring, target = (perturbed(rng, s, 0.02) for s in (chaser, ring, target))
        loads, f_c, t_c, f_r, t_r, f_t, t_t = platform.loads(chaser, ring, target)
    finally:
        platform.close()

    # Latch: vertex v_i of the chaser ring is tied to anchor u_i = G v_i + g, fixed in the ring
    # frame at the moment of latching: the projection of the vertex onto the face plane.
    n, k, c = config.ring.polygons, config.contact.stiffness, config.contact.damping
    vertices = geometry.ring_vertices(n, config.ring.radius, config.chaser.port_offset)
    c0, r0 = latched_at
    project = np.diag([0.0, 1.0, 1.0])
    anchors = ((c0.position + vertices @ c0.rotation.T - r0.position) @ r0.rotation) @ project
    arm_chaser = vertices @ chaser.rotation.T
    arm_ring = anchors @ ring.rotation.T
    points = chaser.position + arm_chaser
    gap = points - (ring.position + arm_ring)
    gap_rate = ((chaser.velocity + arm_chaser @ skew(chaser.angular_velocity).T)
                - (ring.velocity + arm_ring @ skew(ring.angular_velocity).T))
    f_vertex = (k / n) * gap + (c / n) * gap_rate            # on the ring, at the vertex
    force = f_vertex.sum(axis=0)
    port = target.position - target.rotation @ np.array([config.target.port_offset, 0, 0])
    latch_stored = 0.5 * (k / n) * float(np.sum(gap * gap))
    latch_power = (c / n) * float(np.sum(gap_rate * gap_rate))

    # Legs: axial spring-dampers between the base joints and the ring joints.
    ring_joints, base_joints = geometry.leg_joints(config.legs, config.ring)
    design = np.linalg.norm(ring_joints - base_joints, axis=1)
    base_arm = (base_joints - [config.target.port_offset, 0.0, 0.0]) @ target.rotation.T
    ring_arm = ring_joints @ ring.rotation.T
    span = (ring.position + ring_arm) - (target.position + base_arm)
    length = np.linalg.norm(span, axis=1)
    axis = span / length[:, None]
    rate = np.sum(((ring.velocity + ring_arm @ skew(ring.angular_velocity).T)
                   - (target.velocity + base_arm @ skew(target.angular_velocity).T)) * axis,
                  axis=1)
    tension = (config.buffer.stiffness * (length - design) + config.buffer.damping * rate
               - config.buffer.preload)
    pull = tension[:, None] * axis                            # on the base, towards the ring
    leg_stored = 0.5 * config.buffer.stiffness * float(np.sum((length - design) ** 2))
    leg_power = config.buffer.damping * float(np.sum(rate * rate))

    f_scale = float(np.abs(force).max())
    t_scale = f_scale * config.ring.radius
    assert f_scale > 100.0  # the perturbation loads the latch well above rounding
    checks = [
        (loads.force, force, f_scale),
        (loads.torque, np.cross(points - port, f_vertex).sum(axis=0), t_scale),
        (f_c, -force, f_scale),
        (t_c, -np.cross(arm_chaser, f_vertex).sum(axis=0), t_scale),
        (f_r, force - pull.sum(axis=0), f_scale),
        (t_r, np.cross(points - ring.position, f_vertex).sum(axis=0)
         - np.cross(ring_arm, pull).sum(axis=0), t_scale),
        (f_t, pull.sum(axis=0), f_scale),
        (t_t, np.cross(base_arm, pull).sum(axis=0), t_scale),
        (loads.leg_force, -tension, f_scale),
        (loads.leg_stroke, length - design, 1.0),
        (loads.stored_energy, latch_stored + leg_stored, latch_stored + leg_stored),
        (loads.dissipation_rate, latch_power + leg_power, latch_power + leg_power),
    ]
    for i, (got, want, scale) in enumerate(checks):
        assert relative_error(got, want, scale) < 1e-9, i
    assert loads.contact_vertices == n
