"""The capture latches: strikers in their windows, the trip, and the hooks that hold the rings."""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from dock_interfaces_py import names
from dock_sim.core.config import SimConfig
from dock_sim.core.geometry import Array
from dock_sim.core.interface import InterfaceLoad
from dock_sim.core.linalg3 import Vec3, to_array
from dock_sim.core.state import BodyKinematics


# Both functions below are also compiled (numba), so mutation testing leaves them alone: a
# mutant's Python dispatcher cannot be compiled (bench/README.md, Mutation score).
def closure(elapsed: float, closing_time: float) -> tuple[float, float]:  # pragma: no mutate block
    """How far a tripped latch's hook has come down, `elapsed` seconds after the trip: the
    fraction s of its travel, and its rate ds/dt (1/s).

    s rises from 0 to 1 over `closing_time` as the cubic smooth step 3a^2 - 2a^3 (a the
    elapsed fraction), so the hook starts and stops without a jerk of its own.
    """
    if elapsed >= closing_time:
        return 1.0, 0.0
    a = elapsed / closing_time
    return a * a * (3.0 - 2.0 * a), 6.0 * a * (1.0 - a) / closing_time


def ramp(deflection: float, depth: float) -> float:  # pragma: no mutate block
    """The share of a latch's damping that acts at `deflection` (m): ADAMS' cubic step from 0
    at no deflection to 1 from `depth` on, as the face contact's impact law ramps its damping,
    so that no damper force jumps in when a latch engages."""
    a = min(deflection / depth, 1.0)
    return a * a * (3.0 - 2.0 * a)


# The same two functions for the compiled pass.
_closure = numba.njit(cache=True)(closure)
_ramp = numba.njit(cache=True)(ramp)


@numba.njit(cache=True)
def latch_sums(strikers: Array, anchors: Array, trip_times: Array, state: Array,
               params: Array) -> Array:
    """Latches.reference_load in one compiled pass over the tripped latches (trip time not
    NaN): `strikers` in the chaser body frame, `anchors` the ring-frame (y, z) each tripped
    at, `state` the chaser then the ring (position, row-major rotation, velocity, angular
    velocity), `params` one latch's k, c, trigger height, closing time and damping depth, and
    the time.

    Returns 12 floats: the force on the ring, its torque about the ring's and the chaser's
    centres of mass, stored energy, damper power and the hooks' power.
    """
    k, c, height, closing_time, now = params[0], params[1], params[2], params[3], params[4]
    depth = params[5]
    pc, rc, vc, wc = state[0:3], state[3:12], state[12:15], state[15:18]
    pr, rr, vr, wr = state[18:21], state[21:30], state[30:33], state[33:36]
    out = np.zeros(12)
    fx = fy = fz = tcx = tcy = tcz = trx = try_ = trz = 0.0
    stored = dissipating = supplying = 0.0
    for i in range(strikers.shape[0]):
        if math.isnan(trip_times[i]):
            continue
        s, rate = _closure(now - trip_times[i], closing_time)
        hook, hook_rate = height * (1.0 - s), -height * rate
        sx, sy, sz = strikers[i, 0], strikers[i, 1], strikers[i, 2]
        ax = rc[0] * sx + rc[1] * sy + rc[2] * sz
        ay = rc[3] * sx + rc[4] * sy + rc[5] * sz
        az = rc[6] * sx + rc[7] * sy + rc[8] * sz
        bx, by, bz = pc[0] + ax - pr[0], pc[1] + ay - pr[1], pc[2] + az - pr[2]
        ux = (vc[0] + (wc[1] * az - wc[2] * ay)) - (vr[0] + (wr[1] * bz - wr[2] * by))
        uy = (vc[1] + (wc[2] * ax - wc[0] * az)) - (vr[1] + (wr[2] * bx - wr[0] * bz))
        uz = (vc[2] + (wc[0] * ay - wc[1] * ax)) - (vr[2] + (wr[0] * by - wr[1] * bx))
        lx = rr[0] * bx + rr[3] * by + rr[6] * bz
        ly = rr[1] * bx + rr[4] * by + rr[7] * bz
        lz = rr[2] * bx + rr[5] * by + rr[8] * bz
        qx = rr[0] * ux + rr[3] * uy + rr[6] * uz
        qy = rr[1] * ux + rr[4] * uy + rr[7] * uz
        qz = rr[2] * ux + rr[5] * uy + rr[8] * uz
        dy, dz = ly - anchors[i, 0], lz - anchors[i, 1]
        side = c * _ramp(math.sqrt(dy * dy + dz * dz), depth)
        gy, gz = -(k * dy + side * qy), -(k * dz + side * qz)
        stored += 0.5 * k * (dy * dy + dz * dz)
        dissipating += side * (qy * qy + qz * qz)
        gx = 0.0
        excess = -lx - hook
        if excess > 0.0:
            opening = -qx - hook_rate
            pull = k * excess + c * _ramp(excess, depth) * opening
            if pull > 0.0:
                gx = pull
            else:
                pull = 0.0
            stored += 0.5 * k * excess * excess
            dissipating += (pull - k * excess) * opening
            supplying -= pull * hook_rate
        ex = rr[0] * gx + rr[1] * gy + rr[2] * gz
        ey = rr[3] * gx + rr[4] * gy + rr[5] * gz
        ez = rr[6] * gx + rr[7] * gy + rr[8] * gz
        fx += ex
        fy += ey
        fz += ez
        tcx += ay * ez - az * ey
        tcy += az * ex - ax * ez
        tcz += ax * ey - ay * ex
        trx -= by * ez - bz * ey
        try_ -= bz * ex - bx * ez
        trz -= bx * ey - by * ex
    out[0], out[1], out[2] = -fx, -fy, -fz
    out[3], out[4], out[5] = trx, try_, trz
    out[6], out[7], out[8] = tcx, tcy, tcz
    out[9], out[10], out[11] = stored, dissipating, supplying
    return out



class StrikerOffset(NamedTuple):
    """Where a striker is against its latch, in the target ring frame."""

    gap: float         # in front of the target face (negative: pressed into it), m
    radial: float      # outwards across the ring from the latch, m
    tangential: float  # along the ring from the latch (towards larger angles), m


class Latches:
    """`latch.count` capture latches on the target ring, each with a striker on the chaser
    ring at the same angle (0, 360/n, ... degrees about the docking axis).

    A latch trips when its striker is inside its window: within `window_radial` of it across
    the ring, `window_tangential` along it, and no more than `trigger_height` in front of the
    target face. From then on, at its striker:

    - sideways (in the ring plane), a spring-damper k, c holds the striker where it tripped:
      it starts unstressed, so tripping adds no load at once;
    - along the axis, a hook that only pulls: it comes down from the trigger height to the
      face over `closing_time` (`closure`) and pulls with k e + c de/dt, never pushing, once
      the striker stands e above it. The face contact carries compression beside it.

    Each damper ramps in over the first `damping_depth` of its deflection (`ramp`), so no
    force jumps in when a latch engages.

    Both act at the striker, equal and opposite on the two rings. The springs keep their own
    stiffness throughout, so the stored energy is 1/2 k (e^2 + lateral^2) exactly; the hook's
    motion does work F (-dh/dt) on the striker, which `load` reports as `supplying`. The rings
    are captured once every latch has tripped.
    """

    def __init__(self, config: SimConfig) -> None:
        latch, ring = config.latch, config.ring
        self.count = latch.count
        radius, port = ring.radius, config.chaser.port_offset
        angles = [2.0 * math.pi * i / latch.count for i in range(latch.count)]
        self._directions = tuple((math.cos(a), math.sin(a)) for a in angles)
        # Striker i in the chaser body frame; latch i's seat on the face, ring frame (x = 0).
        self._strikers: tuple[Vec3, ...] = tuple((port, radius * cy, radius * cz)
                                                 for cy, cz in self._directions)
        self._seats = tuple((radius * cy, radius * cz) for cy, cz in self._directions)
        self._k, self._c, self._depth = latch.stiffness, latch.damping, latch.damping_depth
        self._closing_time = latch.closing_time
        self._trigger = latch.trigger_height
        self._window = (latch.window_radial, latch.window_tangential)
        self._port = port
        self._radius = radius
        self.trip_times: list[float | None] = [None] * latch.count
        # Where each striker tripped, ring frame (y, z): its lateral spring's rest point.
        self._anchors: list[tuple[float, float]] = [(0.0, 0.0)] * latch.count
        self._time = 0.0
        # The same as arrays, for the compiled pass (latch_sums); NaN: not tripped.
        self._striker_array = np.array(self._strikers).reshape(-1, 3)
        self._anchor_array = np.zeros((latch.count, 2))
        self._trip_array = np.full(latch.count, math.nan)
        self._params = np.array((self._k, self._c, self._trigger, self._closing_time, 0.0,
                                 self._depth))

    @property
    def engaged(self) -> bool:
        """Whether any latch has tripped (and so acts)."""
        return any(t is not None for t in self.trip_times)

    @property
    def captured(self) -> bool:
        """Whether every latch has tripped (never, without latches)."""
        return self.count > 0 and all(t is not None for t in self.trip_times)

    @property
    def closing_time(self) -> float:
        return self._closing_time

    def states(self, time: float) -> tuple[str, ...]:
        """Each latch's state at sim time `time`, in latch order: names.LATCH_OPEN,
        LATCH_CLOSING or LATCH_CLOSED. The time is explicit: the last `advance` is the start
        of the last inner step, one inner step before the end of an outer step."""
        return tuple(names.LATCH_OPEN if t is None
                     else names.LATCH_CLOSED if time - t >= self._closing_time
                     else names.LATCH_CLOSING for t in self.trip_times)

    def advance(self, time: float) -> None:
        """Set the hooks to where they are at sim time `time`."""
        self._time = time
        self._params[4] = time

    def offsets(self, chaser: BodyKinematics, ring: BodyKinematics) -> list[StrikerOffset]:
        """Each striker against its latch, at this state."""
        return [self._offset(i, *self._local(i, chaser, ring)) for i in range(self.count)]

    def _local(self, i: int, chaser: BodyKinematics,
               ring: BodyKinematics) -> tuple[float, float, float]:
        """Striker i's position in the target ring frame (from the ring's centre)."""
        c0, c1, c2, c3, c4, c5, c6, c7, c8 = chaser.rotation
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = ring.rotation
        sx, sy, sz = self._strikers[i]
        bx = chaser.position[0] + c0 * sx + c1 * sy + c2 * sz - ring.position[0]
        by = chaser.position[1] + c3 * sx + c4 * sy + c5 * sz - ring.position[1]
        bz = chaser.position[2] + c6 * sx + c7 * sy + c8 * sz - ring.position[2]
        return (r0 * bx + r3 * by + r6 * bz, r1 * bx + r4 * by + r7 * bz,
                r2 * bx + r5 * by + r8 * bz)

    def _offset(self, i: int, x: float, y: float, z: float) -> StrikerOffset:
        (cy, cz), (ay, az) = self._directions[i], self._seats[i]
        dy, dz = y - ay, z - az
        # The face normal is the ring's x axis, pointing the way the chaser closes.
        return StrikerOffset(-x, dy * cy + dz * cz, dz * cy - dy * cz)

    def trip(self, chaser: BodyKinematics, ring: BodyKinematics, time: float) -> tuple[int, ...]:
        """Trip every open latch whose striker is inside its window now, at sim time `time`;
        the latches it tripped."""
        if not self.count or self._far(chaser, ring):
            return ()
        tripped = []
        radial, tangential = self._window
        for i, at in enumerate(self.trip_times):
            if at is not None:
                continue
            x, y, z = self._local(i, chaser, ring)
            gap, across, along = self._offset(i, x, y, z)
            if gap <= self._trigger and abs(across) <= radial and abs(along) <= tangential:
                self.trip_times[i] = time
                self._anchors[i] = (y, z)
                self._trip_array[i] = time
                self._anchor_array[i] = (y, z)
                tripped.append(i)
        return tuple(tripped)

    def _far(self, chaser: BodyKinematics, ring: BodyKinematics) -> bool:
        """True when no striker can be within the trigger height of the face: the chaser
        ring's centre is farther from the face plane than the ring's tilt can bring any
        point of it (the contact's cheap test, with the trigger height)."""
        r = ring.rotation
        n0, n1, n2 = r[0], r[3], r[6]  # the face normal
        c = chaser.rotation
        p = self._port
        gap = -(n0 * (chaser.position[0] + c[0] * p - ring.position[0])
                + n1 * (chaser.position[1] + c[3] * p - ring.position[1])
                + n2 * (chaser.position[2] + c[6] * p - ring.position[2]))
        lean = self._radius * math.hypot(n0 * c[1] + n1 * c[4] + n2 * c[7],
                                         n0 * c[2] + n1 * c[5] + n2 * c[8])
        return gap - lean > self._trigger

    def load(self, chaser: BodyKinematics, ring: BodyKinematics,
             port_origin: Vec3) -> InterfaceLoad:
        """The latches' load at this state (RingInterface.load), from the tripped latches,
        compiled (latch_sums; tests/test_loads.py holds it to `reference_load`).

        `supplying` is the power the closing hooks put into the rings (W), `dissipating` the
        dampers' (W), `stored` the springs' energy (J); `bearing` is 0 (a latch bears on no
        polygon vertex).
        """
        v = latch_sums(self._striker_array, self._anchor_array, self._trip_array,
                       to_array((*chaser.position, *chaser.rotation, *chaser.velocity,
                                 *chaser.angular_velocity, *ring.position, *ring.rotation,
                                 *ring.velocity, *ring.angular_velocity)),
                       self._params).tolist()
        ox = ring.position[0] - port_origin[0]
        oy = ring.position[1] - port_origin[1]
        oz = ring.position[2] - port_origin[2]
        gx, gy, gz = v[0], v[1], v[2]
        return InterfaceLoad(
            (gx, gy, gz), (v[3], v[4], v[5]), (v[6], v[7], v[8]),
            (v[3] + (oy * gz - oz * gy), v[4] + (oz * gx - ox * gz), v[5] + (ox * gy - oy * gx)),
            0, v[9], v[10], v[11])

    def reference_load(self, chaser: BodyKinematics, ring: BodyKinematics,
                       port_origin: Vec3) -> InterfaceLoad:
        """`load` in Python floats, latch by latch."""
        k, c, height = self._k, self._c, self._trigger
        pcx, pcy, pcz = chaser.position
        prx, pry, prz = ring.position
        vcx, vcy, vcz = chaser.velocity
        vrx, vry, vrz = ring.velocity
        wcx, wcy, wcz = chaser.angular_velocity
        wrx, wry, wrz = ring.angular_velocity
        c0, c1, c2, c3, c4, c5, c6, c7, c8 = chaser.rotation
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = ring.rotation
        fx = fy = fz = 0.0            # on the chaser, dock_world
        tcx = tcy = tcz = 0.0         # about the chaser's centre of mass
        trx = try_ = trz = 0.0        # of the ring's (opposite) forces about its centre
        stored = dissipating = supplying = 0.0
        for i, tripped_at in enumerate(self.trip_times):
            if tripped_at is None:
                continue
            s, rate = closure(self._time - tripped_at, self._closing_time)
            hook, hook_rate = height * (1.0 - s), -height * rate
            # The striker: its arm from the chaser's centre, its place from the ring's, and
            # its velocity less that of the ring's material point where it is.
            sx, sy, sz = self._strikers[i]
            ax = c0 * sx + c1 * sy + c2 * sz
            ay = c3 * sx + c4 * sy + c5 * sz
            az = c6 * sx + c7 * sy + c8 * sz
            bx, by, bz = pcx + ax - prx, pcy + ay - pry, pcz + az - prz
            ux = (vcx + (wcy * az - wcz * ay)) - (vrx + (wry * bz - wrz * by))
            uy = (vcy + (wcz * ax - wcx * az)) - (vry + (wrz * bx - wrx * bz))
            uz = (vcz + (wcx * ay - wcy * ax)) - (vrz + (wrx * by - wry * bx))
            # In the ring frame: position and the rate of those coordinates.
            lx, ly, lz = (r0 * bx + r3 * by + r6 * bz, r1 * bx + r4 * by + r7 * bz,
                          r2 * bx + r5 * by + r8 * bz)
            qx, qy, qz = (r0 * ux + r3 * uy + r6 * uz, r1 * ux + r4 * uy + r7 * uz,
                          r2 * ux + r5 * uy + r8 * uz)
            # Sideways: the spring-damper about where the striker tripped.
            anchor_y, anchor_z = self._anchors[i]
            dy, dz = ly - anchor_y, lz - anchor_z
            side = c * ramp(math.sqrt(dy * dy + dz * dz), self._depth)
            gy, gz = -(k * dy + side * qy), -(k * dz + side * qz)
            stored += 0.5 * k * (dy * dy + dz * dz)
            dissipating += side * (qy * qy + qz * qz)
            # Along the axis: the hook pulls the striker (gap -lx) back to it, never pushes.
            gx = 0.0
            excess = -lx - hook
            if excess > 0.0:
                opening = -qx - hook_rate
                pull = k * excess + c * ramp(excess, self._depth) * opening
                if pull > 0.0:
                    gx = pull
                else:
                    pull = 0.0
                stored += 0.5 * k * excess * excess
                dissipating += (pull - k * excess) * opening
                supplying -= pull * hook_rate
            # On the chaser at the striker, dock_world; the ring takes the opposite there.
            ex = r0 * gx + r1 * gy + r2 * gz
            ey = r3 * gx + r4 * gy + r5 * gz
            ez = r6 * gx + r7 * gy + r8 * gz
            fx += ex
            fy += ey
            fz += ez
            tcx += ay * ez - az * ey
            tcy += az * ex - ax * ez
            tcz += ax * ey - ay * ex
            trx -= by * ez - bz * ey
            try_ -= bz * ex - bx * ez
            trz -= bx * ey - by * ex
        # The ring's forces about the port origin: about its centre, plus the shift.
        ox, oy, oz = prx - port_origin[0], pry - port_origin[1], prz - port_origin[2]
        return InterfaceLoad(
            (-fx, -fy, -fz), (trx, try_, trz), (tcx, tcy, tcz),
            (trx + (oy * -fz - oz * -fy), try_ + (oz * -fx - ox * -fz),
             trz + (ox * -fy - oy * -fx)),
            0, stored, dissipating, supplying)
