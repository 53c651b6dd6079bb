"""The paper's eq (1)-(7): momentum, kinetic energy and the equivalent-mass principle."""

from __future__ import annotations

import math
from collections.abc import Iterable


def common_velocity(m1: float, v1: float, m2: float, v2: float) -> float:
    """Eq (2): velocity of the joined spacecraft, v = (m1 v1 + m2 v2) / (m1 + m2)."""
    return (m1 * v1 + m2 * v2) / (m1 + m2)


def kinetic_energy_before(m1: float, v1: float, m2: float, v2: float) -> float:
    """Eq (3): A_q = (m1 v1^2 + m2 v2^2) / 2."""
    return 0.5 * (m1 * v1 * v1 + m2 * v2 * v2)


def kinetic_energy_after(m1: float, v1: float, m2: float, v2: float) -> float:
    """Eq (4)-(5): A_h = (m1 v1 + m2 v2)^2 / 2 (m1 + m2)."""
    momentum = m1 * v1 + m2 * v2
    return momentum * momentum / (2.0 * (m1 + m2))


def dissipated_energy(m1: float, v1: float, m2: float, v2: float) -> float:
    """Eq (6): energy the docking mechanism absorbs, A = m1 m2 (v1 - v2)^2 / 2 (m1 + m2).

    The paper writes A = A_h - A_q; this is its magnitude, A_q - A_h >= 0.
    """
    dv = v1 - v2
    return m1 * m2 * dv * dv / (2.0 * (m1 + m2))


def equivalent_mass(m1: float, m2: float) -> float:
    """Eq (7): m_d = m1 m2 / (m1 + m2), the reduced mass of the pair."""
    return m1 * m2 / (m1 + m2)


def equivalent_velocity(v1: float, v2: float) -> float:
    """Eq (7): v_d = v1 - v2, the relative velocity the equivalent body moves at."""
    return v1 - v2


def equivalent_energy(m_d: float, v_d: float) -> float:
    """Eq (7): A = m_d v_d^2 / 2."""
    return 0.5 * m_d * v_d * v_d


# The paper writes eq (1)-(7) along the docking axis. Momentum is conserved axis by axis, so
# each axis obeys them on its own and the energies add: for velocity vectors, eq (6) and (7)
# hold with (v1 - v2)^2 replaced by |v1 - v2|^2. The speed is taken first and squared as the
# scalar forms square v1 - v2, so a relative velocity along x gives exactly their value.

def dissipated_energy_vector(m1: float, v1: Iterable[float], m2: float,
                             v2: Iterable[float]) -> float:
    """Eq (6) over the full relative velocity: A = m1 m2 |v1 - v2|^2 / 2 (m1 + m2)."""
    speed = math.dist(v1, v2)
    return m1 * m2 * speed * speed / (2.0 * (m1 + m2))


def equivalent_energy_vector(m_d: float, v_d: Iterable[float]) -> float:
    """Eq (7) with a velocity vector: A = m_d |v_d|^2 / 2."""
    speed = math.hypot(*v_d)
    return 0.5 * m_d * speed * speed
