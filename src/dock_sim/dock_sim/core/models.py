"""The two_body and equivalent set-ups: masses, inertias, initial poses and velocities."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dock_sim.core import equations, geometry
from dock_sim.core.config import Model, SimConfig
from dock_sim.core.geometry import Array


@dataclass(frozen=True)
class RigidBodySpec:
    """A free rigid body at t = 0, in dock_world."""

    mass: float
    inertia: tuple[float, float, float]
    position: Array
    rotation: Array
    velocity: Array
    angular_velocity: Array


@dataclass(frozen=True)
class Layout:
    """Everything the pybullet world is built from.

    `target` is None in the equivalent model: the platform is fixed to the chamber floor.
    `port_offset` places each body's docking port relative to its centre of mass, in its body
    frame: the chaser's ring plane is at +x, the target's at -x.
    """

    chaser: RigidBodySpec
    ring: RigidBodySpec
    target: RigidBodySpec | None
    chaser_port: Array
    target_com_from_port: Array
    expected_dissipated_energy: float
    total_mass: float


def hoop_inertia(mass: float, radius: float) -> tuple[float, float, float]:
    """Principal inertia of a thin hoop whose axis is x: (m r^2, m r^2 / 2, m r^2 / 2)."""
    axial = mass * radius * radius
    return (axial, 0.5 * axial, 0.5 * axial)


def reduced_inertia(a: tuple[float, float, float],
                    b: tuple[float, float, float]) -> tuple[float, float, float]:
    """Axis by axis I_a I_b / (I_a + I_b): the rotational analogue of m_d in eq (7).

    Two bodies turning about parallel axes under an equal and opposite torque have relative
    angular acceleration tau (1/I_a + 1/I_b); one body of this inertia against a fixed base
    turns the same way. Off-centre contacts couple rotation and translation differently, which
    is why the pitched case departs from the equivalent model.
    """
    return (a[0] * b[0] / (a[0] + b[0]), a[1] * b[1] / (a[1] + b[1]),
            a[2] * b[2] / (a[2] + b[2]))


def build_layout(config: SimConfig) -> Layout:
    """Place the bodies for the configured model and initial conditions."""
    ic = config.initial
    m1, m2, mr = config.chaser.mass, config.target.mass, config.ring.mass
    zero = np.zeros(3)
    ex = np.array([1.0, 0.0, 0.0])

    rotation = geometry.rotation_rpy(math.radians(ic.roll_deg), math.radians(ic.pitch_deg),
                                     math.radians(ic.yaw_deg))
    ring_local = geometry.ring_vertices(config.ring.polygons, config.ring.radius)
    # Chaser ring centre: the closest polygon vertex sits initial_gap short of the target face.
    reach = float(np.max((ring_local @ rotation.T)[:, 0]))
    port_centre = np.array([-ic.initial_gap - reach, ic.lateral_offset, 0.0])
    chaser_port = np.array([config.chaser.port_offset, 0.0, 0.0])
    chaser_com = port_centre - rotation @ chaser_port
    angular_velocity = np.array([0.0, math.radians(ic.pitch_rate_deg_s),
                                 math.radians(ic.yaw_rate_deg_s)])
    relative_velocity = np.array([ic.relative_velocity, ic.lateral_velocity, 0.0])

    # The energy to absorb is eq (6) over the relative translation only: the kinetic energy
    # of the initial pitch and yaw rates is not in it (the paper's eq (6) has no rotation).
    if config.model is Model.TWO_BODY:
        v2 = ic.target_velocity * ex
        v1 = v2 + relative_velocity
        chaser = RigidBodySpec(m1, config.chaser.inertia, chaser_com, rotation, v1,
                               angular_velocity)
        target = RigidBodySpec(m2 - mr, config.target.inertia,
                               np.array([config.target.port_offset, 0.0, 0.0]), np.eye(3),
                               v2, zero)
        ring_velocity = v2
        expected = equations.dissipated_energy_vector(m1, v1, m2, v2)
        total = m1 + m2
    else:
        m_d = equations.equivalent_mass(m1, m2)
        chaser = RigidBodySpec(m_d, reduced_inertia(config.chaser.inertia,
                                                    config.target.inertia),
                               chaser_com, rotation, relative_velocity, angular_velocity)
        target = None
        ring_velocity = zero
        expected = equations.equivalent_energy_vector(m_d, relative_velocity)
        total = m_d
    ring = RigidBodySpec(mr, hoop_inertia(mr, config.ring.radius), zero, np.eye(3),
                         ring_velocity, zero)
    return Layout(chaser=chaser, ring=ring, target=target, chaser_port=chaser_port,
                  target_com_from_port=np.array([config.target.port_offset, 0.0, 0.0]),
                  expected_dissipated_energy=expected, total_mass=total)
