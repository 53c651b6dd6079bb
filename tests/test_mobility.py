"""Port mobility of both models (eq 7 axially) and the port-matched equivalent body."""

from __future__ import annotations

import numpy as np
import pytest

from dock_sim.core import mobility, models
from dock_sim.core.config import Model, SimConfig

pytestmark = pytest.mark.unit

# (overrides, why): the default vehicles, then ones where the Stewart legs and the ports differ.
CONFIGS = [
    {},                                                        # TABLE II vehicles
    {'target.mass': 16000.0, 'target.inertia': (22400.0, 155400.0, 155400.0)},  # heavy target
    {'chaser.port_offset': 1.5, 'target.port_offset': 8.0,     # short chaser, long target
     'chaser.inertia': (3000.0, 20000.0, 26000.0)},            # and unequal pitch / yaw
    # Centres of mass near the ports: the body's best offset, 0.50 m, is more than the two
    # port offsets' sum less 1 m, so the search must reach past that.
    {'chaser.port_offset': 1.0, 'target.port_offset': 0.2},
]


def assert_spd(m: np.ndarray) -> None:
    assert np.allclose(m, m.T, rtol=0.0, atol=1e-15 * np.abs(m).max())
    assert np.linalg.eigvalsh(m).min() > 0.0


@pytest.mark.parametrize('overrides', CONFIGS)
def test_axial_mobility_is_eq7_and_both_are_spd(overrides: dict[str, object]) -> None:
    config = SimConfig.from_params(overrides)
    m1, m2 = config.chaser.mass, config.target.mass
    two = mobility.two_body_mobility(config)
    paper = mobility.paper_body(config).mobility()
    assert two[0, 0] == pytest.approx(1.0 / m1 + 1.0 / m2, rel=1e-12, abs=0.0)
    m_d = m1 * m2 / (m1 + m2)
    assert paper[0, 0] == pytest.approx(1.0 / m_d, rel=1e-12, abs=0.0)
    assert_spd(two)
    assert_spd(paper)


def test_body_mobility_against_an_independent_spatial_inertia() -> None:
    # The inverse of the 6x6 spatial inertia about the port, built the textbook way:
    # [[m 1, -m [c]x], [m [c]x, I_c - m [c]x [c]x]] with c the centre of mass from the port.
    mass, inertia = 900.0, (120.0, 340.0, 510.0)
    port = np.array([0.7, -0.2, 0.35])
    c = -port
    cx = mobility.skew(c)
    spatial = np.block([[mass * np.eye(3), -mass * cx],
                        [mass * cx, np.diag(inertia) - mass * cx @ cx]])
    assert np.allclose(mobility.body_mobility(mass, inertia, port), np.linalg.inv(spatial),
                       rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize('overrides', CONFIGS)
def test_port_matched_body_reproduces_its_target_entries(overrides: dict[str, object]) -> None:
    config = SimConfig.from_params(overrides)
    two = mobility.two_body_mobility(config)
    body = mobility.port_matched_body(config)
    mine = body.mobility()
    # Matched exactly by construction: the mass (eq 7) and the roll inertia.
    assert mine[0, 0] == pytest.approx(two[0, 0], rel=1e-12)
    assert mine[3, 3] == pytest.approx(two[3, 3], rel=1e-12)
    # Its mobility is the rigid body's of the parameters it reports, as the pybullet body gets.
    layout = models.build_layout(config.replace(**{'model': 'equivalent',
                                                   'equivalent.tuning': 'port_matched'}))
    assert layout.chaser.mass == body.mass
    assert layout.chaser.inertia == body.inertia
    assert layout.chaser_port[0] == body.port_offset
    # A minimum: better than the paper's body, and every small step away is worse.
    best = mobility.mismatch(mine, two)
    assert best < mobility.mismatch(mobility.paper_body(config).mobility(), two)
    for step in ({'port_offset': 1e-3}, {'port_offset': -1e-3}):
        moved = mobility.EquivalentBody(body.mass, body.inertia,
                                        body.port_offset + step['port_offset'])
        assert mobility.mismatch(moved.mobility(), two) > best
    for axis in (1, 2):
        for factor in (0.999, 1.001):
            inertia = list(body.inertia)
            inertia[axis] *= factor
            moved = mobility.EquivalentBody(body.mass, (inertia[0], inertia[1], inertia[2]),
                                            body.port_offset)
            assert mobility.mismatch(moved.mobility(), two) > best


def test_table2_numbers_of_the_tuned_body() -> None:
    # The TABLE II vehicles (config/platform.yaml): the paper's body has the right diagonal
    # tilt entry but a lateral-tilt coupling 30x the two-body one; the tuned body moves its
    # centre of mass to 0.45 m behind the port and leaves only the lateral entry short.
    config = SimConfig.from_params({})
    two = mobility.two_body_mobility(config)
    paper = mobility.paper_body(config).mobility()
    body = mobility.port_matched_body(config)
    assert paper[1, 5] / two[1, 5] == pytest.approx(29.8, abs=0.1)
    assert body.port_offset == pytest.approx(0.4526, abs=1e-4)
    eig = mobility.generalized_eigenvalues(body.mobility(), two)
    assert eig[:2] == pytest.approx([0.2934, 0.2934], abs=1e-4)
    assert eig[2:] == pytest.approx([1.0] * 4, abs=2e-3)
    assert mobility.lateral_stage_mass(config, body) == pytest.approx(1697.0, rel=1e-3)


def test_paper_tuning_builds_the_same_layout_as_before() -> None:
    config = SimConfig.from_params({'model': 'equivalent'})
    layout = models.build_layout(config)
    assert config.equivalent_tuning == 'paper'
    assert config.model is Model.EQUIVALENT
    assert layout.chaser.inertia == models.reduced_inertia(config.chaser.inertia,
                                                           config.target.inertia)
    assert layout.chaser_port[0] == config.chaser.port_offset
    assert models.as_built(config) is config
    tuned = config.replace(**{'equivalent.tuning': 'port_matched'})
    assert models.as_built(tuned).chaser.port_offset == pytest.approx(0.4526, abs=1e-4)


def test_mismatch_weighs_each_entry_by_the_reference_diagonals() -> None:
    """||D^-1/2 (M_eq - M_ref) D^-1/2||_F: with diagonals 4 and 9 the differences
    [[4, 6], [6, 0]] each count 1 (4/4, 6/sqrt(4 9)), so the norm is sqrt(3)."""
    reference = np.array([[4.0, 0.5], [0.5, 9.0]])
    equivalent = reference + np.array([[4.0, 6.0], [6.0, 0.0]])
    assert mobility.mismatch(equivalent, reference) == pytest.approx(np.sqrt(3.0), rel=1e-12)
    assert mobility.mismatch(reference, reference) == 0.0


def test_no_lateral_stage_is_needed_by_a_body_already_as_mobile_as_the_two() -> None:
    config = SimConfig.from_params({})
    light = mobility.EquivalentBody(1.0, (1.0, 1.0, 1.0), 0.0)
    assert mobility.lateral_stage_mass(config, light) == float('inf')


def test_the_equivalence_report_measures_both_tunings_against_the_two_body_mobility() -> None:
    """What `dock-sim equivalence` prints: each tuning's body, its mobility, the mismatch,
    the generalised eigenvalues and the lateral stage, each the function's own value."""
    config = SimConfig.from_params({})
    reference, reports = mobility.equivalence_report(config)
    np.testing.assert_array_equal(reference, mobility.two_body_mobility(config))
    bodies = {'paper': mobility.paper_body(config),
              'port_matched': mobility.port_matched_body(config)}
    assert [r.tuning for r in reports] == list(bodies)
    for report in reports:
        body = bodies[report.tuning]
        assert report.body == body
        np.testing.assert_array_equal(report.mobility, body.mobility())
        assert report.mismatch == mobility.mismatch(body.mobility(), reference)
        np.testing.assert_array_equal(report.eigenvalues,
                                      mobility.generalized_eigenvalues(body.mobility(), reference))
        assert report.lateral_stage_mass == mobility.lateral_stage_mass(config, body)
    # The port-matched body is the closer of the two, and both keep m_d axially (eq 7).
    assert reports[1].mismatch < reports[0].mismatch
    for report in reports:
        assert report.mobility[0, 0] == pytest.approx(reference[0, 0], rel=1e-12)
