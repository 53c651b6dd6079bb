"""Eq (1)-(7) of the paper hold exactly (to rounding)."""

from __future__ import annotations

import pytest

from dock_sim.core import equations as eq

CASES = [
    # m1 (kg), v1 (m/s), m2 (kg), v2 (m/s)
    (8082.0, 0.4, 8000.0, 0.0),     # Shenzhou-8 on Tiangong-1 at the TABLE II speed
    (2000.0, 0.15, 20000.0, -0.05),  # light chaser, target drifting towards it
    (1.0, 3.0, 1.0, -3.0),           # symmetric head-on
    (5.0e5, 0.01, 12.5, 0.2),        # extreme mass ratio
]


@pytest.mark.parametrize(('m1', 'v1', 'm2', 'v2'), CASES)
def test_momentum_and_energy_identities(m1: float, v1: float, m2: float, v2: float) -> None:
    v = eq.common_velocity(m1, v1, m2, v2)
    # Eq (1): momentum before equals momentum after.
    assert (m1 + m2) * v == pytest.approx(m1 * v1 + m2 * v2, rel=1e-12, abs=1e-12)
    a_q = eq.kinetic_energy_before(m1, v1, m2, v2)
    a_h = eq.kinetic_energy_after(m1, v1, m2, v2)
    # Eq (4) and (5) are the same quantity.
    assert a_h == pytest.approx(0.5 * (m1 + m2) * v * v, rel=1e-12)
    # Eq (6): the energy lost is A_q - A_h, in closed form.
    a = eq.dissipated_energy(m1, v1, m2, v2)
    assert a == pytest.approx(a_q - a_h, rel=1e-9, abs=1e-12 * a_q)
    assert a >= 0.0
    # Eq (7): the equivalent body m_d at v_d = v1 - v2 carries exactly A.
    m_d = eq.equivalent_mass(m1, m2)
    v_d = eq.equivalent_velocity(v1, v2)
    assert eq.equivalent_energy(m_d, v_d) == pytest.approx(a, rel=1e-12)


def test_known_values() -> None:
    # Equal masses, one at rest: half the energy is absorbed, common velocity v1 / 2.
    assert eq.common_velocity(4.0, 2.0, 4.0, 0.0) == 1.0
    assert eq.dissipated_energy(4.0, 2.0, 4.0, 0.0) == 4.0
    assert eq.kinetic_energy_before(4.0, 2.0, 4.0, 0.0) == 8.0
    assert eq.equivalent_mass(4.0, 4.0) == 2.0
    # TABLE II with the Shenzhou-8 / Tiangong-1 masses of config/platform.yaml.
    assert eq.equivalent_mass(8082.0, 8000.0) == pytest.approx(4020.395473, rel=1e-9)
    assert eq.dissipated_energy(8082.0, 0.4, 8000.0, 0.0) == pytest.approx(321.631638,
                                                                          rel=1e-8)
