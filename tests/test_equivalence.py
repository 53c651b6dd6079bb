"""The six-component wrench comparison: its metrics, and what it measures on TABLE II."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dock_sim.core.config import SimConfig
from dock_sim.core.simulation import RunResult, run
from dock_sim.equivalence import COMPONENTS, axial_shift, compare_wrenches, rocking_period


def wrench(result: RunResult) -> np.ndarray:
    assert result.series is not None
    return np.hstack((result.series.force, result.series.torque))


@pytest.mark.unit
def test_metrics_against_numpy_by_hand() -> None:
    rng = np.random.default_rng(13)
    t = np.arange(4000) * 1e-3
    ref = rng.normal(size=(4000, 6)) * np.array([3000.0, 100.0, 400.0, 20.0, 1200.0, 100.0])
    other = ref + rng.normal(size=(4000, 6)) * 30.0
    c = compare_wrenches(t, ref, other)
    for k, name in enumerate(COMPONENTS):
        rms = math.sqrt(sum((o - r) ** 2 for o, r in zip(other[:, k], ref[:, k])) / 4000)
        assert getattr(c, f'nrmse_{name}') == pytest.approx(rms / max(abs(ref[:, k])), rel=1e-12)
        vector = ref[:, :3] if k < 3 else ref[:, 3:]
        peak = max(math.sqrt(sum(x * x for x in row)) for row in vector)
        assert getattr(c, f'nrmse_{name}_of_vector_peak') == pytest.approx(rms / peak, rel=1e-12)
        assert getattr(c, f'peak_{name}') == max(abs(other[:, k]))
        assert getattr(c, f'reference_peak_{name}') == max(abs(ref[:, k]))
    f_peak = max(np.sqrt((ref[:, :3] ** 2).sum(axis=1)))
    diff = np.sqrt(((other[:, :3] - ref[:, :3]) ** 2).sum(axis=1))
    assert c.nrmse_force_vector == pytest.approx(math.sqrt((diff ** 2).mean()) / f_peak,
                                                 rel=1e-12)
    assert c.worst_nrmse == max(getattr(c, f'nrmse_{n}_of_vector_peak') for n in COMPONENTS)
    assert c.samples_compared == 4000


@pytest.mark.unit
@pytest.mark.parametrize('shift', [0, 7, -23, 150])
def test_axial_shift_finds_a_known_delay(shift: int) -> None:
    # A smooth pulse and the same pulse `shift` samples later: other(t + s) = ref(t).
    t = np.arange(3000) * 1e-3
    pulse = np.exp(-((t - 1.2) / 0.08) ** 2) * 2500.0
    ref = np.zeros((3000, 6))
    other = np.zeros((3000, 6))
    ref[:, 0] = pulse
    other[:, 0] = np.roll(pulse, shift)
    c = compare_wrenches(t, ref, other)
    assert c.axial_time_shift_s == pytest.approx(shift * 1e-3, abs=1e-12)
    assert c.nrmse_force_x_aligned == pytest.approx(0.0, abs=1e-12)


@pytest.mark.unit
def test_rocking_period_of_a_decaying_sine() -> None:
    t = np.arange(0, 60.0, 1e-3)
    x = 800.0 * np.exp(-t / 40.0) * np.sin(2 * math.pi * t / 14.6 + 0.3) + 5.0
    assert rocking_period(t, x, 1.0) == pytest.approx(14.6, rel=0.01)
    assert rocking_period(t[:10000], x[:10000], 1.0) is None   # under one period


@pytest.mark.unit
def test_rocking_period_interpolates_each_crossing_between_its_two_samples() -> None:
    # 7.3 samples a period: a crossing taken at its sample would be up to 0.1 s off, but the
    # line through the two samples around it puts it within 1e-5 of the period (measured
    # 1.6e-6); a wrong neighbour in that line is 5.6e-4 off.
    t = np.arange(0.0, 8 * 1.37, 0.1)
    x = np.sin(2 * math.pi * t / 1.37)
    assert rocking_period(t, x, 0.0) == pytest.approx(1.37, rel=1e-5)


@pytest.mark.unit
def test_axial_shift_of_samples_without_a_time_step_is_zero() -> None:
    # Two samples at one time give no time step to count lags in: no shift, not 1 / 0.
    pulse = np.array([0.0, 1.0, 3.0, 1.0, 0.0])
    assert axial_shift(np.zeros(5), pulse, np.roll(pulse, 1)) == (0.0, 0)


@pytest.mark.slow
def test_pitch0_axial_within_2_percent_and_no_off_axis_load() -> None:
    base = SimConfig.from_params({'pitch_deg': 0.0, 'lateral_offset': 0.0,
                                  'lateral_velocity': 0.0})
    two = run(base.replace(model='two_body'))
    c = compare_wrenches(two.series.time, wrench(two),  # type: ignore[union-attr]
                         wrench(run(base.replace(model='equivalent'))))
    assert c.nrmse_force_x <= 0.02   # measured 0.53 %
    # Off axis both models carry round-off only: every off-axis peak below 1e-9 of the axial
    # peak (measured about 1e-15), so the per-component NRMSEs are not numbers.
    axial = c.reference_peak_force_x
    for name in COMPONENTS[1:]:
        assert getattr(c, f'peak_{name}') <= 1e-9 * axial
        assert getattr(c, f'reference_peak_{name}') <= 1e-9 * axial
        assert math.isnan(getattr(c, f'nrmse_{name}'))
    assert c.worst_component == 'force_x'
    assert c.axial_time_shift_s == 0.0
    assert c.rocking_period_s is None and c.reference_rocking_period_s is None


@pytest.mark.slow
def test_table2_case2_paper_body_against_the_port_matched_body() -> None:
    # TABLE II case 2 (pitch 10 deg), 15 s, on the IMPACT contact and the three latches, with
    # flat, frictionless rings, where only the bodies differ, and with the guide petals and
    # friction: the paper's body misses the pitch moment by more than 15 % (measured 22.8 %
    # flat), the port-matched one meets the targets (axial <= 3 %, pitch moment
    # <= 15 %: measured 1.6 % and 4.1 % flat). On flat rings the port-matched body's lateral
    # peak is within 5 % of the two-body one and closer than the paper body's; with the
    # petals the lateral peak is the petals' and ring edges' contact, which neither body
    # matches: it is not a property of the body.
    for rings in ({'petal.count': 0, 'contact.friction': 0.0}, {}):
        base = SimConfig.from_params({'pitch_deg': 10.0, **rings})
        two = run(base.replace(model='two_body'))
        t, ref = two.series.time, wrench(two)  # type: ignore[union-attr]
        paper = compare_wrenches(t, ref, wrench(run(base.replace(model='equivalent'))))
        tuned = compare_wrenches(t, ref, wrench(run(base.replace(
            **{'model': 'equivalent', 'equivalent.tuning': 'port_matched'}))))
        assert paper.nrmse_torque_y > 0.15
        assert tuned.nrmse_force_x <= 0.03
        assert tuned.nrmse_torque_y <= 0.15
        if rings:
            assert abs(paper.peak_ratio_force_z - 1.0) > 2 * abs(tuned.peak_ratio_force_z - 1.0)
            assert abs(tuned.peak_ratio_force_z - 1.0) < 0.05


@pytest.mark.slow
def test_port_matched_body_rocks_longer_than_the_latched_spacecraft() -> None:
    # 60 s resolves the pitch rocking of the docked pair. With every ring vertex tied at
    # capture the two spacecraft rocked at 14.68 s and the port-matched body matched them
    # (14.71 s). The compliant latches (3e6 N/m a latch) soften the port: the two spacecraft
    # now rock at 11.31 s, while the port-matched body, tuned on a rigid port's mobility,
    # still rocks at 14.52 s (measured), 28 % long: issue 13's 10 % target is no longer met
    # (README, the equivalence in all six components).
    base = SimConfig.from_params({'pitch_deg': 10.0, 'duration': 60.0})
    two = run(base.replace(model='two_body'))
    tuned = compare_wrenches(two.series.time, wrench(two),  # type: ignore[union-attr]
                             wrench(run(base.replace(**{'model': 'equivalent',
                                                        'equivalent.tuning': 'port_matched'}))))
    assert tuned.reference_rocking_period_s == pytest.approx(11.31, rel=0.02)
    assert tuned.rocking_period_s == pytest.approx(14.52, rel=0.02)
