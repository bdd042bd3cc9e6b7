"""Prescribed attitude and speed histories for the kinematic flight generator
(docs/theory/attitude-filters.md, kinematic generator).

A :class:`KinematicProfile` samples the Euler angles, the forward speed, the ground contact and the
throttle on a time grid; :func:`uavtrack.sim.logs.kinematic_flight.generate_log` turns it into ideal sensor
streams. The builders below give the thesis' manoeuvres (Secs. 4.4-4.5) with smooth (C2) quintic ramps, so
that the cubic-spline interpolation of the generator differentiates them accurately.

Kinematic model (our choice, [O]): the aircraft moves along ``u = (cos γ cos ψ, cos γ sin ψ, −sin γ)``
at the forward ``speed`` s, relative to the ground while on the ground and relative to the air in flight,
with the flight-path angle ``γ = λ θ`` (no angle of attack, no sideslip in flight). The air fraction λ
is 0 on the ground and 1 in the air, with quintic ramps of :data:`AIR_BLEND_S` just after each liftoff and
just before each touchdown, so that the velocity ``v_n = s u + λ w`` stays continuous for any wind w.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._types import FloatArray
from ..._validation import as_matrix, as_vector, positive_scalar, readonly, whole_number
from ...conventions import DEG, STANDARD_GRAVITY
from ...errors import DimensionError, InvalidValueError

__all__ = [
    "AIR_BLEND_S",
    "KinematicProfile",
    "coordinated_turn",
    "ground_rotation_test",
    "smoothstep",
    "still",
    "thesis_flight",
]

AIR_BLEND_S = 2.0
"""Duration [s] of the ground-to-air blend of the flight-path angle and the wind after liftoff (and before
touchdown); shortened to half the airborne time for short hops."""

MAX_PITCH_DEG = 80.0
"""Largest |pitch| a profile may hold [deg]: the Euler-rate kinematics are singular at ±90°."""

TAKEOFF_MEAN_ACCEL = 2.8
"""Mean acceleration of the take-off roll of :func:`thesis_flight` [m/s²]; the quintic speed ramp peaks at
15/8 of it (5.25 m/s² = 0.54 g), above the take-off threshold of 0.32 g (thesis Sec. 4.2)."""


def smoothstep(x: ArrayLike) -> FloatArray:
    """Quintic smoothstep ``10x³ − 15x⁴ + 6x⁵`` clipped to [0, 1]: a C2 ramp from 0 to 1 on ``x ∈ [0, 1]``."""
    s = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def smoothstep_rate(x: ArrayLike) -> FloatArray:
    """Derivative ``30 x² (1 − x)²`` of :func:`smoothstep` with respect to ``x`` (0 outside [0, 1])."""
    s = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return 30.0 * s * s * (1.0 - s) ** 2


@dataclass(frozen=True, eq=False)
class KinematicProfile:
    """A prescribed attitude and speed history (docs/theory/attitude-filters.md, kinematic generator).

    Attributes
    ----------
    t : ndarray (N,)
        Strictly increasing sample times [s], N >= 4.
    euler : ndarray (N, 3)
        ZYX Euler angles ``(φ, θ, ψ)`` [rad] (docs/conventions.md); the yaw is unwrapped on construction and
        |θ| must stay below :data:`MAX_PITCH_DEG`.
    speed : ndarray (N,)
        Forward speed s >= 0 [m/s] along the flight path: the ground speed on the ground, the true airspeed
        in the air (after the :data:`AIR_BLEND_S` blend).
    on_ground : ndarray (N,) of bool
        Ground contact, held from each sample to the next: a liftoff is the first airborne sample.
    throttle : ndarray (N,)
        Normalized throttle command (1 = full).
    pos0_ned : ndarray (3,)
        NED position [m] at ``t[0]``.
    phases : mapping of str to float
        Named phase times [s] (``"liftoff"``, ``"touchdown"``, ...); the generator copies them to the log's
        events.
    """

    t: FloatArray
    euler: FloatArray
    speed: FloatArray
    on_ground: NDArray[np.bool_]
    throttle: FloatArray
    pos0_ned: FloatArray = field(default_factory=lambda: np.zeros(3))
    phases: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = as_vector("t", self.t)
        if t.size < 4:
            raise DimensionError(f"t must hold at least 4 samples (the cubic spline needs them); got {t.size}")
        if np.any(np.diff(t) <= 0.0):
            k = int(np.argmax(np.diff(t) <= 0.0))
            raise InvalidValueError(f"t must be strictly increasing; t[{k + 1}] = {t[k + 1]} <= t[{k}] = {t[k]}")
        n = t.size
        euler = as_matrix("euler", self.euler, (n, 3), f"(N, 3) = ({n}, 3) Euler angles (phi, theta, psi)")
        if np.any(np.abs(euler[:, 1]) >= MAX_PITCH_DEG * DEG):
            worst = float(np.max(np.abs(euler[:, 1]))) / DEG
            raise InvalidValueError(f"euler pitch must stay within ±{MAX_PITCH_DEG}°; found |theta| = {worst:.3g}°")
        euler[:, 2] = np.unwrap(euler[:, 2])
        speed = as_vector("speed", self.speed, n, f"(N,) = ({n},) forward speeds in m/s")
        if np.any(speed < 0.0):
            raise InvalidValueError(f"speed must be >= 0 m/s; found {float(np.min(speed)):.6g}")
        on_ground = _bool_vector("on_ground", self.on_ground, n)
        throttle = as_vector("throttle", self.throttle, n, f"(N,) = ({n},) normalized throttle commands")
        pos0 = as_vector("pos0_ned", self.pos0_ned, 3, "(3,) NED position in m")
        phases: dict[str, float] = {}
        for name, value in dict(self.phases).items():
            number = float(as_vector(f"phases[{name!r}]", value, 1)[0])
            phases[str(name)] = number
        object.__setattr__(self, "t", readonly(t))
        object.__setattr__(self, "euler", readonly(euler))
        object.__setattr__(self, "speed", readonly(speed))
        object.__setattr__(self, "on_ground", readonly(on_ground))
        object.__setattr__(self, "throttle", readonly(throttle))
        object.__setattr__(self, "pos0_ned", readonly(pos0))
        object.__setattr__(self, "phases", phases)

    @property
    def liftoff_times(self) -> tuple[float, ...]:
        """Times [s] of the first airborne sample after each ground sample."""
        og = self.on_ground
        return tuple(float(x) for x in self.t[1:][og[:-1] & ~og[1:]])

    @property
    def touchdown_times(self) -> tuple[float, ...]:
        """Times [s] of the first ground sample after each airborne sample."""
        og = self.on_ground
        return tuple(float(x) for x in self.t[1:][~og[:-1] & og[1:]])

    def ground_at(self, times: ArrayLike) -> NDArray[np.bool_]:
        """Ground contact at ``times``, held from each profile sample to the next."""
        index = np.clip(np.searchsorted(self.t, np.asarray(times, dtype=float), side="right") - 1, 0, None)
        return np.asarray(self.on_ground[index], dtype=bool)

    def air_fraction(self, times: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """The air fraction λ of the kinematic model and its time derivative at ``times``.

        λ is 0 on the ground and 1 in the air, with quintic ramps of :data:`AIR_BLEND_S` (at most half the
        airborne interval) after a liftoff and before a touchdown; an interval that starts or ends with the
        profile has no ramp there.
        """
        t = np.asarray(times, dtype=float)
        lam = np.zeros_like(t)
        lam_dot = np.zeros_like(t)
        og = self.on_ground
        starts = ([-np.inf] if not og[0] else []) + list(self.liftoff_times)
        ends = list(self.touchdown_times) + ([np.inf] if not og[-1] else [])
        for a, b in zip(starts, ends, strict=True):
            blend = AIR_BLEND_S if not (np.isfinite(a) and np.isfinite(b)) else min(AIR_BLEND_S, 0.5 * (b - a))
            inside = (t >= a) & (t < b)
            up, up_dot = np.ones_like(t), np.zeros_like(t)
            down, down_dot = np.ones_like(t), np.zeros_like(t)
            if np.isfinite(a):
                up, up_dot = smoothstep((t - a) / blend), smoothstep_rate((t - a) / blend) / blend
            if np.isfinite(b):
                down, down_dot = smoothstep((b - t) / blend), -smoothstep_rate((b - t) / blend) / blend
            lam = np.where(inside, up * down, lam)
            lam_dot = np.where(inside, up_dot * down + up * down_dot, lam_dot)
        return lam, lam_dot


def _bool_vector(name: str, value: Any, size: int) -> NDArray[np.bool_]:
    array = np.asarray(value)
    if array.shape != (size,):
        raise DimensionError(f"{name} must be (N,) = ({size},) booleans; got shape {array.shape}")
    if array.dtype != bool:
        numeric = np.asarray(array, dtype=float) if np.issubdtype(array.dtype, np.number) else None
        if numeric is None or not np.all((numeric == 0.0) | (numeric == 1.0)):
            raise InvalidValueError(f"{name} must hold booleans (or 0/1); found dtype {array.dtype}")
    return np.asarray(array, dtype=bool)


class _Channel:
    """A signal built from quintic ramps: ``x(t) = x0 + Σ Δ_i smoothstep((t − t_i) / d_i)`` (builder helper).

    Ramps are added in order of their ends; after a ramp the value is exactly its target (no round-off).
    """

    def __init__(self, value0: float) -> None:
        self.value0 = value0
        self.level = value0
        self.ramps: list[tuple[float, float, float, float]] = []

    def to(self, start: float, duration: float, target: float) -> None:
        """Ramp from the current level to ``target`` over ``[start, start + duration]``."""
        self.ramps.append((start, duration, target - self.level, target))
        self.level = target

    def value(self, t: FloatArray) -> FloatArray:
        out = np.full_like(t, self.value0)
        for start, duration, delta, target in self.ramps:
            x = (t - start) / duration
            out = np.where(x >= 1.0, target, out + delta * smoothstep(x))
        return out

    def rate(self, t: FloatArray) -> FloatArray:
        out = np.zeros_like(t)
        for start, duration, delta, _ in self.ramps:
            out = out + delta * smoothstep_rate((t - start) / duration) / duration
        return out


_FINE = 8
"""Sub-steps per profile step of the heading quadrature."""


def _grid(duration: float, dt: float) -> FloatArray:
    return np.arange(int(round(duration / dt)) + 1) * dt


def _coordinated_heading(t: FloatArray, phi: _Channel, speed: _Channel, psi0: float) -> FloatArray:
    """Heading of a coordinated turn, ``ψ̇ = g tan φ / s`` (zero where the speed is zero).

    With the velocity along the body x-axis and a constant pitch this rate makes the lateral specific force
    vanish. It is integrated by the trapezoidal rule on a grid eight times finer than ``t``.
    """
    fine = t[0] + np.arange(_FINE * (t.size - 1) + 1) * ((t[-1] - t[0]) / (_FINE * (t.size - 1)))
    bank, s = phi.value(fine), speed.value(fine)
    rate = STANDARD_GRAVITY * np.tan(bank) * np.divide(1.0, s, out=np.zeros_like(s), where=s > 0.0)
    heading = psi0 + np.concatenate([[0.0], np.cumsum(0.5 * np.diff(fine) * (rate[1:] + rate[:-1]))])
    return heading[::_FINE]


def _turn_time(bank: float, angle: float, speed: float, roll_s: float) -> float:
    """Hold time at ``bank`` so that roll-in, hold and roll-out of a level turn at ``speed`` turn by ``angle``."""
    x = np.linspace(0.0, 1.0, 4001)
    rates = STANDARD_GRAVITY * np.tan(bank * smoothstep(x)) / speed
    ramp = float(np.sum(0.5 * np.diff(x) * (rates[1:] + rates[:-1]))) * roll_s
    steady = STANDARD_GRAVITY * np.tan(abs(bank)) / speed
    hold = (abs(angle) - 2.0 * abs(ramp)) / steady
    if hold < 0.0:
        raise InvalidValueError(
            f"bank_deg = {bank / DEG:.3g}° turns by more than {abs(angle) / DEG:.3g}° in its roll-in and roll-out "
            f"alone at {speed:.3g} m/s; use a smaller bank"
        )
    return hold


def _angle(name: str, value: float, limit_deg: float) -> float:
    number = float(as_vector(name, value, 1)[0])
    if abs(number) >= limit_deg:
        raise InvalidValueError(f"{name} must lie within ±{limit_deg}°; got {number}")
    return number * DEG


def still(duration: float, euler0: ArrayLike = (0.0, 0.0, 0.0), dt: float = 0.02) -> KinematicProfile:
    """Stand still on the ground at the attitude ``euler0`` (rad) for ``duration`` s (mode-1 initialization,
    thesis eqs. 4.3-4.4).

    Parameters
    ----------
    duration : float
        Length [s]; rounded to a whole number of steps ``dt`` (at least 3).
    euler0 : array_like (3,)
        ZYX Euler angles ``(φ, θ, ψ)`` [rad].
    dt : float
        Sample time [s].

    Returns
    -------
    KinematicProfile
        Speed 0, on the ground, throttle 0.
    """
    step = positive_scalar("dt", dt)
    t = _grid(positive_scalar("duration", duration), step)
    angles = as_vector("euler0", euler0, 3, "(3,) Euler angles (phi, theta, psi) in rad")
    zeros = np.zeros(t.size)
    return KinematicProfile(
        t, np.tile(angles, (t.size, 1)), zeros, np.ones(t.size, dtype=bool), zeros, phases={"end": float(t[-1])}
    )


def ground_rotation_test(
    n_steps: int = 8,
    step_deg: float = 45.0,
    still_s: float = 10.0,
    turn_s: float = 2.0,
    init_s: float = 15.0,
    dt: float = 0.02,
    *,
    pitch_deg: float = 0.0,
    roll_deg: float = 0.0,
    heading0_deg: float = 0.0,
) -> KinematicProfile:
    """The thesis' ground rotation test (its Sec. 4.4.2): yaw steps on the ground.

    The aircraft stands still for ``init_s``, then turns in place by ``step_deg`` in ``turn_s`` (a quintic
    ramp) and stands still for ``still_s``, ``n_steps`` times. ``pitch_deg`` and ``roll_deg`` hold a
    constant ground attitude (a taildragger stands about 10° nose-up).

    Returns
    -------
    KinematicProfile
        On the ground throughout, speed 0; phases ``init_end``, ``turn_{k}_start``, ``turn_{k}_end``
        (k = 1..n_steps) and ``end``.
    """
    count = whole_number("n_steps", n_steps, minimum=1)
    step = _angle("step_deg", step_deg, 180.0)
    hold, turn = positive_scalar("still_s", still_s), positive_scalar("turn_s", turn_s)
    init = positive_scalar("init_s", init_s)
    pitch = _angle("pitch_deg", pitch_deg, MAX_PITCH_DEG)
    roll = _angle("roll_deg", roll_deg, 90.0)
    psi0 = float(as_vector("heading0_deg", heading0_deg, 1)[0]) * DEG
    t = _grid(init + count * (turn + hold), positive_scalar("dt", dt))
    psi = _Channel(psi0)
    phases = {"init_end": init}
    start = init
    for k in range(1, count + 1):
        psi.to(start, turn, psi0 + k * step)
        phases[f"turn_{k}_start"], phases[f"turn_{k}_end"] = start, start + turn
        start += turn + hold
    phases["end"] = float(t[-1])
    euler = np.column_stack([np.full(t.size, roll), np.full(t.size, pitch), psi.value(t)])
    zeros = np.zeros(t.size)
    return KinematicProfile(t, euler, zeros, np.ones(t.size, dtype=bool), zeros, phases=phases)


def coordinated_turn(
    bank_deg: float = 30.0,
    airspeed: float = 17.0,
    duration: float = 120.0,
    dt: float = 0.02,
    still_s: float = 15.0,
    *,
    roll_in_s: float = 2.0,
    heading0_deg: float = 0.0,
    altitude: float = 100.0,
) -> KinematicProfile:
    """A coordinated level turn in the air: ``ψ̇ = g tan φ / V``.

    The coordinated-turn sign check of the airspeed-corrected accelerometer (docs/theory/attitude-filters.md)
    flies it.

    The aircraft flies straight and level at ``airspeed`` for ``still_s`` (steady sensors: the gyro reads
    zero and the accelerometer ``(0, 0, −g)``), rolls into ``bank_deg`` over ``roll_in_s`` and holds the
    bank until ``duration``. It is airborne throughout, at ``altitude`` m above the origin.

    Returns
    -------
    KinematicProfile
        Phases ``roll_in_start``, ``steady_turn_start`` and ``end``.
    """
    bank = _angle("bank_deg", bank_deg, 80.0)
    speed_value = positive_scalar("airspeed", airspeed)
    straight, roll_in = positive_scalar("still_s", still_s), positive_scalar("roll_in_s", roll_in_s)
    total = positive_scalar("duration", duration)
    if total <= straight + roll_in:
        raise InvalidValueError(
            f"duration must exceed still_s + roll_in_s = {straight + roll_in:.6g} s; got {total:.6g} s"
        )
    psi0 = float(as_vector("heading0_deg", heading0_deg, 1)[0]) * DEG
    height = float(as_vector("altitude", altitude, 1)[0])
    t = _grid(total, positive_scalar("dt", dt))
    phi, theta, speed = _Channel(0.0), _Channel(0.0), _Channel(speed_value)
    phi.to(straight, roll_in, bank)
    euler = np.column_stack([phi.value(t), theta.value(t), _coordinated_heading(t, phi, speed, psi0)])
    phases = {"roll_in_start": straight, "steady_turn_start": straight + roll_in, "end": float(t[-1])}
    airborne, throttle = np.zeros(t.size, dtype=bool), np.full(t.size, 0.6)
    return KinematicProfile(t, euler, speed.value(t), airborne, throttle, np.array([0.0, 0.0, -height]), phases)


_FLIGHT_PITCH = {"climb": 8.0, "descent": -6.0}
"""Climb and descent pitch of :func:`thesis_flight` [deg] (flight-path angle = pitch in the air)."""
_DOUBLET = (1.0, 1.5, 4.0)
"""Roll doublet of :func:`thesis_flight`: ramp [s], hold at each side [s], level gap after it [s]."""


def _doublets(phi: _Channel, start: float, amplitude: float, count: int) -> float:
    ramp, hold, gap = _DOUBLET
    for _ in range(count):
        phi.to(start, ramp, amplitude)
        phi.to(start + ramp + hold, ramp, -amplitude)
        phi.to(start + 2 * ramp + 2 * hold, ramp, 0.0)
        start += 3 * ramp + 2 * hold + gap
    return start


def _turn(phi: _Channel, start: float, bank: float, angle: float, speed: float, roll_s: float = 2.0) -> float:
    hold = _turn_time(bank, angle, speed, roll_s)
    phi.to(start, roll_s, bank)
    phi.to(start + roll_s + hold, roll_s, 0.0)
    return start + 2 * roll_s + hold


def _flight_plan(
    dt: float, airspeed: float, bank: float, doublet: float, still_s: float, final_still_s: float, descent_hold: float
) -> tuple[dict[str, _Channel], dict[str, float]]:
    """Channels (phi, theta, speed, throttle) and phase times of :func:`thesis_flight`."""

    def snap(time: float) -> float:
        return round(time / dt) * dt

    phi, theta, speed, throttle = _Channel(0.0), _Channel(0.0), _Channel(0.0), _Channel(0.0)
    phases: dict[str, float] = {}
    t = snap(still_s)
    phases["still_end"] = phases["roll_start"] = t
    throttle.to(t, 0.5, 1.0)
    roll_s = snap(airspeed / TAKEOFF_MEAN_ACCEL)
    speed.to(t, roll_s, airspeed)
    t_lo = t + roll_s
    theta.to(t_lo - 1.0, 2.0, _FLIGHT_PITCH["climb"] * DEG)
    phases["liftoff"] = t_lo
    t = t_lo + 25.0
    theta.to(t, 2.0, 0.0)
    throttle.to(t, 1.0, 0.6)
    phases["climb_end"] = t = t + 2.0
    phases["turn_start"] = t = t + 3.0
    phases["turn_end"] = t = _turn(phi, t, bank, np.pi, airspeed)
    phases["doublets_1_start"] = t = t + 5.0
    phases["doublets_1_end"] = t = _doublets(phi, t, doublet, 3)
    phases["figure_eight_start"] = t = t + 3.0
    t = _turn(phi, t, bank, 2 * np.pi, airspeed)
    phases["figure_eight_end"] = t = _turn(phi, t, -bank, 2 * np.pi, airspeed)
    phases["doublets_2_start"] = t = t + 5.0
    phases["doublets_2_end"] = t = _doublets(phi, t, doublet, 3)
    phases["approach_start"] = t = t + 5.0
    speed.to(t, 4.0, 0.85 * airspeed)
    throttle.to(t, 1.0, 0.1)
    t += 4.0
    theta.to(t, 2.0, _FLIGHT_PITCH["descent"] * DEG)
    t += 2.0 + descent_hold
    theta.to(t, 3.0, 0.0)
    t_td = snap(t + 3.0)
    phases["touchdown"] = t_td
    speed.to(t_td, 8.0, 0.0)
    throttle.to(t_td, 0.5, 0.0)
    phases["stop"] = t_td + 8.0
    phases["end"] = snap(t_td + 8.0 + final_still_s)
    return {"phi": phi, "theta": theta, "speed": speed, "throttle": throttle}, phases


def _assemble(channels: dict[str, _Channel], phases: dict[str, float], dt: float, psi0: float) -> KinematicProfile:
    t = _grid(phases["end"], dt)
    on_ground = (t < phases["liftoff"] - 0.5 * dt) | (t >= phases["touchdown"] - 0.5 * dt)
    psi = _coordinated_heading(t, channels["phi"], channels["speed"], psi0)  # the bank is zero on the ground
    euler = np.column_stack([channels["phi"].value(t), channels["theta"].value(t), psi])
    speed = np.maximum(channels["speed"].value(t), 0.0)
    return KinematicProfile(t, euler, speed, on_ground, channels["throttle"].value(t), phases=phases)


def _touchdown_depth(profile: KinematicProfile) -> float:
    """Down position [m] at touchdown of the kinematic model without wind (fine trapezoidal quadrature)."""
    t = profile.t
    end = profile.phases["touchdown"]
    fine = np.linspace(t[0], end, _FINE * int(np.searchsorted(t, end)) + 1)
    lam, _ = profile.air_fraction(fine)
    down_rate = -np.interp(fine, t, profile.speed) * np.sin(lam * np.interp(fine, t, profile.euler[:, 1]))
    return float(np.sum(0.5 * np.diff(fine) * (down_rate[1:] + down_rate[:-1])))


def thesis_flight(
    dt: float = 0.02,
    *,
    airspeed: float = 17.0,
    bank_deg: float = 30.0,
    doublet_deg: float = 15.0,
    heading_deg: float = 0.0,
    still_s: float = 20.0,
    final_still_s: float = 20.0,
) -> KinematicProfile:
    """The thesis' synthetic HIL flight (Sec. 4.5) as a kinematic profile.

    Stand still for ``still_s``; take-off roll at full throttle with a quintic speed ramp to ``airspeed``
    (peak acceleration 0.54 g, so f_x > 0.32 g with throttle 1 on the ground, thesis Sec. 4.2), rotation to 8° and
    liftoff at ``airspeed``; climb at 8° pitch for 25 s; a right turn by 180° at ``bank_deg``; level flight
    with three roll doublets of ``±doublet_deg``; a horizontal figure eight (a right and a left 360° turn at
    ``bank_deg``); three doublets again; slow down to 0.85 ``airspeed``, descend at −6° pitch and level the
    nose to 0° at touchdown; roll out to a stop in 8 s; stand still for ``final_still_s``. Turns are
    coordinated (``ψ̇ = g tan φ / V`` in level flight). The descent is long enough to touch down at the
    take-off height (within the quadrature error, about a millimetre).

    Returns
    -------
    KinematicProfile
        Phases ``still_end``, ``roll_start``, ``liftoff``, ``climb_end``, ``turn_start``, ``turn_end``,
        ``doublets_1_start``/``_end``, ``figure_eight_start``/``_end``, ``doublets_2_start``/``_end``,
        ``approach_start``, ``touchdown``, ``stop`` and ``end``.
    """
    step = positive_scalar("dt", dt)
    speed_value = positive_scalar("airspeed", airspeed)
    bank = _angle("bank_deg", bank_deg, 80.0)
    doublet = _angle("doublet_deg", doublet_deg, 80.0)
    psi0 = float(as_vector("heading_deg", heading_deg, 1)[0]) * DEG
    first, last = positive_scalar("still_s", still_s), positive_scalar("final_still_s", final_still_s)
    channels, phases = _flight_plan(step, speed_value, bank, doublet, first, last, 0.0)
    depth = _touchdown_depth(_assemble(channels, phases, step, psi0))
    descent_rate = 0.85 * speed_value * np.sin(-_FLIGHT_PITCH["descent"] * DEG)
    hold = max(-depth / descent_rate, 0.0)  # the climb gains more height than the fixed descent ramps lose
    channels, phases = _flight_plan(step, speed_value, bank, doublet, first, last, hold)
    return _assemble(channels, phases, step, psi0)
