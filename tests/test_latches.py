"""The capture latches by value: the trip at its window limits, closing, holding, energy books."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dock_interfaces_py import names
from dock_sim.core import models
from dock_sim.core.config import SimConfig
from dock_sim.core.geometry import Array
from dock_sim.core.latches import Latches, closure
from dock_sim.core.simulation import Simulation
from dock_sim.core.state import BodyKinematics, BodyState, as_kinematics

BASE = {'model': 'two_body'}
# Moved in from the initial pose: the chaser ring 1 mm in front of the face, 13 mm across and
# 7 mm sideways, rolled 1 deg about its axis.
SHIFT = (0.009, 0.013, 0.007)
ROLL = math.radians(1.0)


def skew(w: Array) -> Array:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def turned(axis: Array, angle: float) -> Array:
    """Rotation by `angle` about the unit `axis` (Rodrigues)."""
    k = skew(axis)
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def start(config: SimConfig) -> tuple[BodyState, BodyState]:
    """The chaser and the ring at t = 0, at rest (models.py's layout, no pybullet)."""
    layout = models.build_layout(config)
    rest = np.zeros(3)
    return (BodyState(layout.chaser.position, layout.chaser.rotation, rest, rest),
            BodyState(layout.ring.position, layout.ring.rotation, rest, rest))


def moved(state: BodyState, shift: tuple[float, float, float] = (0.0, 0.0, 0.0),
          roll: float = 0.0, velocity: Array | None = None,
          spin: Array | None = None) -> BodyKinematics:
    rotation = state.rotation @ turned(np.array([1.0, 0.0, 0.0]), roll)
    return as_kinematics(BodyState(
        state.position + np.array(shift), rotation,
        state.velocity if velocity is None else velocity,
        state.angular_velocity if spin is None else spin))


@pytest.mark.unit
def test_a_striker_offset_is_its_place_against_the_latch_in_the_ring_frame() -> None:
    """Latch 0 sits at 0 deg (the ring's +y): its striker, rolled by 1 deg and shifted, stands
    1 mm in front of the face, 13 mm + R (cos 1 deg - 1) out and 7 mm + R sin 1 deg along."""
    config = SimConfig.from_params(BASE)
    chaser, ring = start(config)
    offset = Latches(config).offsets(moved(chaser, SHIFT, ROLL), as_kinematics(ring))[0]
    radius = config.ring.radius
    assert offset.gap == pytest.approx(config.initial.initial_gap - SHIFT[0], abs=1e-12)
    assert offset.radial == pytest.approx(SHIFT[1] + radius * (math.cos(ROLL) - 1.0), abs=1e-12)
    assert offset.tangential == pytest.approx(SHIFT[2] + radius * math.sin(ROLL), abs=1e-12)


@pytest.mark.unit
@pytest.mark.parametrize('limit', ['trigger_height', 'window_radial', 'window_tangential'])
def test_a_latch_trips_at_its_window_limit_and_not_just_outside(limit: str) -> None:
    """Each limit is inclusive: set it to exactly where the striker is (the other two wide)
    and the latch trips; one float less and it does not."""
    config = SimConfig.from_params(BASE)
    chaser, ring = start(config)
    pose = moved(chaser, SHIFT, ROLL), as_kinematics(ring)
    offset = Latches(config).offsets(*pose)[0]
    exact = {'trigger_height': offset.gap, 'window_radial': abs(offset.radial),
             'window_tangential': abs(offset.tangential)}[limit]
    wide = {'latch.trigger_height': 0.05, 'latch.window_radial': 1.0,
            'latch.window_tangential': 1.0}

    def trips(value: float) -> bool:
        latches = Latches(SimConfig.from_params({**BASE, **wide, f'latch.{limit}': value}))
        tripped = latches.trip(*pose, time=0.25)
        assert (latches.trip_times[0] == 0.25) is (0 in tripped)
        return 0 in tripped

    assert trips(exact)
    assert not trips(math.nextafter(exact, 0.0))


@pytest.mark.unit
def test_the_defaults_trip_the_shifted_striker_and_capture_needs_every_latch() -> None:
    """At the defaults (2 mm, 60 mm across, 52 mm along) the striker above is inside its
    window. Latch by latch: a latch trips once, captured only when all three have."""
    config = SimConfig.from_params(BASE)
    chaser, ring = start(config)
    latches = Latches(config)
    assert latches.states(0.0) == (names.LATCH_OPEN,) * 3
    assert latches.trip(moved(chaser, SHIFT, ROLL), as_kinematics(ring), 0.5) == (0, 1, 2)
    assert latches.captured and latches.trip_times == [0.5, 0.5, 0.5]
    # Farther out than the trigger height: nothing trips.
    far = Latches(config)
    assert far.trip(moved(chaser, (0.0075, 0.0, 0.0)), as_kinematics(ring), 0.5) == ()
    assert not far.engaged and not far.captured


def hold(config: SimConfig, back: float, side: tuple[float, float],
         times: list[float]) -> list[tuple[tuple[str, ...], tuple[float, ...], float]]:
    """Trip all three latches with the rings touching (gap 0) at t = 1 s, then pull the
    chaser `back` (m) from the face and `side` (y, z) across, at rest: each latch's states,
    the force on the ring and the stored energy at each of `times`."""
    chaser, ring = start(config)
    touching = moved(chaser, (config.initial.initial_gap, 0.0, 0.0))
    latches = Latches(config)
    assert latches.trip(touching, as_kinematics(ring), 1.0) == (0, 1, 2)
    pulled = moved(chaser, (config.initial.initial_gap - back, *side))
    out = []
    for t in times:
        latches.advance(t)
        load = latches.load(pulled, as_kinematics(ring), (0.0, 0.0, 0.0))
        assert load.bearing == 0
        out.append((latches.states(t), load.force, load.stored))
    return out


@pytest.mark.unit
@pytest.mark.parametrize('stiffness', [3.0e6, 1.0e6])
def test_a_latch_closes_over_its_closing_time_and_holds_with_its_own_stiffness(
        stiffness: float) -> None:
    """The hook comes down from the trigger height H = 2 mm to the face as H (1 - s(t)), s the
    smooth step over T = 30 ms. A striker held 1 mm from the face is free until the hook
    reaches it (s = 1/2), is then pulled by k (1 mm - h) + c (-dh/dt) per latch, and once
    closed by k 1 mm: three latches, equal and opposite at their strikers, so the ring feels
    3 of that towards the chaser. Sideways each latch holds its striker where it tripped: a
    4 mm, -3 mm shift pulls the ring by 3 k times it."""
    config = SimConfig.from_params({**BASE, 'latch.stiffness': stiffness})
    k, c = config.latch.stiffness, config.latch.damping
    height, closing = config.latch.trigger_height, config.latch.closing_time
    back = 0.001
    fractions = [0.0, 0.25, 0.75, 1.0, 2.0]
    got = hold(config, back, (0.0, 0.0), [1.0 + f * closing for f in fractions])
    for f, (states, force, stored) in zip(fractions, got):
        s, rate = closure(f * closing, closing)
        hook = height * (1.0 - s)
        pull = max(k * (back - hook) + c * height * rate, 0.0) if back > hook else 0.0
        assert states == ((names.LATCH_CLOSING if f < 1.0 else names.LATCH_CLOSED),) * 3
        np.testing.assert_allclose(force, (-3.0 * pull, 0.0, 0.0), rtol=1e-9,
                                   atol=1e-9 * k * back)
        assert stored == pytest.approx(1.5 * k * max(back - hook, 0.0) ** 2, rel=1e-9,
                                       abs=1e-18)
    # Closed (s = 1): the free quarter, the pulling three quarters, the full hold.
    assert got[0][1][0] == got[1][1][0] == 0.0
    assert got[3][1][0] == pytest.approx(-3.0 * k * back, rel=1e-9)
    side = (0.004, -0.003)
    (_, force, stored), = hold(config, back, side, [1.0 + closing])
    np.testing.assert_allclose(force, (-3.0 * k * back, 3.0 * k * side[0], 3.0 * k * side[1]),
                               rtol=1e-9)
    assert stored == pytest.approx(1.5 * k * (back ** 2 + side[0] ** 2 + side[1] ** 2),
                                   rel=1e-9)


@pytest.mark.unit
def test_the_latch_dampers_ramp_in_so_no_force_jumps_at_engagement() -> None:
    """Closed latches, the chaser moving away from the face at 0.1 m/s: with the strikers e
    beyond the hooks each pulls k e + c w(e) de/dt, w = 3a^2 - 2a^3, a = e / 0.1 mm (ADAMS'
    ramp); at half the damping depth w = 1/2, and as e goes to zero so does the pull."""
    config = SimConfig.from_params(BASE)
    k, c, depth = config.latch.stiffness, config.latch.damping, config.latch.damping_depth
    chaser, ring = start(config)
    latches = Latches(config)
    latches.trip(moved(chaser, (config.initial.initial_gap, 0.0, 0.0)), as_kinematics(ring),
                 1.0)
    latches.advance(2.0)
    away = np.array([-0.1, 0.0, 0.0])
    for e, share in ((0.5 * depth, 0.5), (2.0 * depth, 1.0), (1e-9, None)):
        pulled = moved(chaser, (config.initial.initial_gap - e, 0.0, 0.0), velocity=away)
        force = latches.load(pulled, as_kinematics(ring), (0.0, 0.0, 0.0)).force
        if share is None:
            assert 0.0 < -force[0] < 1.0  # a nanometre out: well under a newton
        else:
            assert -force[0] == pytest.approx(3.0 * (k * e + c * share * 0.1), rel=1e-9)


@pytest.mark.unit
def test_a_tripped_latch_adds_no_load_at_once() -> None:
    """Whatever its offset inside the window, a striker that just tripped feels nothing: the
    sideways spring starts at its rest point and the hook is still at the trigger height."""
    config = SimConfig.from_params(BASE)
    chaser, ring = start(config)
    pose = moved(chaser, SHIFT, ROLL), as_kinematics(ring)
    latches = Latches(config)
    latches.trip(*pose, time=0.5)
    latches.advance(0.5)
    load = latches.load(*pose, (0.0, 0.0, 0.0))
    assert load.force == (0.0, 0.0, 0.0) and load.stored == 0.0 and load.supplying == 0.0


def stepped(body: BodyKinematics, dt: float) -> BodyKinematics:
    """The body dt later at constant velocity and angular velocity."""
    w = np.array(body.angular_velocity)
    angle = float(np.linalg.norm(w)) * dt
    rotation = turned(w / np.linalg.norm(w), angle) @ np.array(body.rotation).reshape(3, 3)
    return as_kinematics(BodyState(np.array(body.position) + dt * np.array(body.velocity),
                                   rotation, np.array(body.velocity), w))


@pytest.mark.unit
@pytest.mark.parametrize('seed', [1, 2, 3])
def test_the_latch_energy_books_are_exact(seed: int) -> None:
    """Along any motion, the springs' stored energy changes at exactly the rate the rings put
    in, plus what the closing hooks supply, less what the dampers dissipate:
    dE/dt = -(F_c . v_c + T_c . w_c + F_r . v_r + T_r . w_r) + supplying - dissipating.
    Checked by a central difference over +-1 us while the hooks close on strikers 1.5 mm off
    the face, moving and turning at random."""
    rng = np.random.default_rng(seed)
    config = SimConfig.from_params(BASE)
    chaser, ring = start(config)
    latches = Latches(config)
    latches.trip(moved(chaser, (config.initial.initial_gap, 0.0, 0.0)), as_kinematics(ring),
                 1.0)
    t = 1.0 + 0.8 * config.latch.closing_time  # hooks at 0.2 mm and still coming down
    c_now = moved(chaser, (config.initial.initial_gap - 0.0015, 0.002, -0.001), 0.002,
                  rng.normal(scale=0.02, size=3), rng.normal(scale=0.01, size=3))
    r_now = moved(ring, (0.0, 0.0, 0.0), 0.0, rng.normal(scale=0.02, size=3),
                  rng.normal(scale=0.01, size=3))

    def stored(dt: float) -> float:
        latches.advance(t + dt)
        return latches.load(stepped(c_now, dt), stepped(r_now, dt), (0.0, 0.0, 0.0)).stored

    eps = 1e-6
    rate = (stored(eps) - stored(-eps)) / (2.0 * eps)
    latches.advance(t)
    load = latches.load(c_now, r_now, (0.0, 0.0, 0.0))
    to_bodies = (-np.dot(load.force, c_now.velocity) + np.dot(load.torque_chaser,
                                                              c_now.angular_velocity)
                 + np.dot(load.force, r_now.velocity) + np.dot(load.torque_ring,
                                                               r_now.angular_velocity))
    assert load.supplying > 0.0 and load.dissipating > 0.0 and load.stored > 0.0
    want = -to_bodies + load.supplying - load.dissipating
    assert rate == pytest.approx(want, rel=1e-6, abs=1e-6 * load.supplying)


@pytest.mark.slow
def test_the_energy_balance_closes_with_the_latches_engaging() -> None:
    """TABLE II case 2 through capture, 1.2 s: kinetic + stored + dissipated - supplied stays
    the initial energy at every sample within 1e-3 of eq (6), the bound the whole-run balance
    test holds. The hooks' work is booked, not lost: it is more than that bound (the books
    would not close without it) and far below eq (6)."""
    config = SimConfig.from_params({'pitch_deg': 10.0, 'duration': 1.2})
    with Simulation(config) as sim:
        run = [sim.step() for _ in range(config.steps)]
        expected = sim.expected_dissipated_energy
        initial = sim.initial_energy
        assert sim.capture_time is not None
    residual = np.array([s.energy.kinetic + s.energy.stored + s.energy.dissipated
                         - s.energy.supplied - initial for s in run])
    supplied = run[-1].energy.supplied
    assert np.abs(residual).max() < 1e-3 * expected
    assert 1e-3 * expected < supplied < 0.02 * expected
