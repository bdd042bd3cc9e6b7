"""Surface positions from logged surface commands: the known actuator and the input delay.

Logs such as Thor's hold the commanded, not the measured, surface positions. The servo lag (thesis
eq. 1.4, the model file's ``[actuator]``) and the input delay are known or estimated; ignoring them biases
the damping and control derivatives of an equation-error fit (docs/theory/identification.md). The
commands are held between log samples, so the actuator is discretized exactly with a zero-order hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import cont2discrete, lfilter

from ..._types import FloatArray
from ...errors import InvalidValueError

__all__ = ["ActuatorSpec", "actuator_run", "actuator_system", "delayed", "surface_positions"]


@dataclass(frozen=True)
class ActuatorSpec:
    """The known surface actuator: ``order`` 1 or 2, ``natural_frequency`` [rad/s], ``damping`` (order 2)."""

    order: int
    natural_frequency: float
    damping: float | None

    def __post_init__(self) -> None:
        if self.order not in (1, 2):
            raise InvalidValueError(f"actuator order must be 1 or 2; got {self.order}")
        if not (np.isfinite(self.natural_frequency) and self.natural_frequency > 0):
            raise InvalidValueError(f"actuator natural frequency must be a positive number of rad/s; "
                                    f"got {self.natural_frequency}")
        if self.order == 2 and (self.damping is None or not (np.isfinite(self.damping) and self.damping > 0)):
            raise InvalidValueError(f"a second-order actuator needs a positive damping ratio; got {self.damping}")


def actuator_system(actuator: ActuatorSpec, inputs: int = 2) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(A, B, C)`` of one unit-DC-gain actuator per input (block diagonal), position ``= C x``.

    Order 2: states ``[position, rate]`` with ``position'' = w^2 (u - position) - 2 zeta w rate``; order 1:
    ``position' = w (u - position)``.

    Examples
    --------
    >>> A, B, C = actuator_system(ActuatorSpec(2, 10.0, 0.7), inputs=1)
    >>> float((-C @ np.linalg.solve(A, B))[0, 0])  # unit DC gain
    1.0
    """
    w = actuator.natural_frequency
    if actuator.order == 2:
        a = np.array([[0.0, 1.0], [-w * w, -2.0 * float(actuator.damping or 0.0) * w]])
        b, c = np.array([[0.0], [w * w]]), np.array([[1.0, 0.0]])
    else:
        a, b, c = np.array([[-w]]), np.array([[w]]), np.array([[1.0]])
    eye = np.eye(inputs)
    return np.kron(eye, a), np.kron(eye, b), np.kron(eye, c)


def actuator_run(commands: FloatArray, dt: float, actuator: ActuatorSpec, delay_samples: int = 0
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Delayed commands, actuator states and positions of ``commands`` (N, m) held over each ``dt``.

    The actuators start at rest on the first (delayed) command; the discretization is exact for held
    commands.

    Returns
    -------
    (ndarray, ndarray, ndarray)
        The delayed commands (N, m), the actuator states (N, n_a) at the sample times and the positions (N, m).
    """
    u = delayed(commands, delay_samples)
    A, B, C = actuator_system(actuator, u.shape[1])
    n = A.shape[0]
    block = np.zeros((n + u.shape[1], n + u.shape[1]))
    block[:n, :n], block[:n, n:] = A, B
    F = expm(block * dt)
    Ad, Bd = F[:n, :n], F[:n, n:]
    x = -np.linalg.solve(A, B @ u[0])
    states = np.empty((u.shape[0], n))
    for k in range(u.shape[0]):
        states[k] = x
        x = Ad @ x + Bd @ u[k]
    return u, states, states @ C.T


def delayed(commands: FloatArray, samples: int) -> FloatArray:
    """``commands`` (N, m) delayed by ``samples`` whole samples, the first row held before the start.

    Examples
    --------
    >>> import numpy as np
    >>> delayed(np.arange(5.0)[:, None], 2).ravel().tolist()
    [0.0, 0.0, 0.0, 1.0, 2.0]
    """
    if samples < 0:
        raise InvalidValueError(f"delay must be >= 0 samples; got {samples}")
    u = np.asarray(commands, dtype=float)
    if samples == 0:
        return u.copy()
    return np.concatenate([np.repeat(u[:1], samples, axis=0), u[:-samples]])


def surface_positions(commands: FloatArray, dt: float, *, order: int, natural_frequency: float,
                      damping: float | None = None, delay_samples: int = 0) -> FloatArray:
    """Surface positions (N, m) of unit-DC-gain actuators driven by the held ``commands`` (N, m).

    ``order`` 2: ``w^2 / (s^2 + 2 zeta w s + w^2)``; 1: ``w / (s + w)`` (``w = natural_frequency`` in rad/s),
    after a delay of ``delay_samples``. The actuators start at rest on the first command.

    Examples
    --------
    >>> import numpy as np
    >>> u = np.r_[np.zeros(10), np.ones(400)][:, None]
    >>> x = surface_positions(u, 0.01, order=2, natural_frequency=25.0, damping=0.7)
    >>> bool(abs(x[-1, 0] - 1.0) < 1e-6 and x[10, 0] == 0.0 and x[11, 0] > 0.0)
    True
    """
    if order == 2:
        if damping is None:
            raise InvalidValueError("a second-order actuator needs a damping ratio")
        num, den = [natural_frequency**2], [1.0, 2.0 * damping * natural_frequency, natural_frequency**2]
    elif order == 1:
        num, den = [natural_frequency], [1.0, natural_frequency]
    else:
        raise InvalidValueError(f"actuator order must be 1 or 2; got {order}")
    b, a, _ = cont2discrete((num, den), dt, method="zoh")
    b = np.ravel(b)
    u = delayed(commands, delay_samples)
    start = u[:1]
    return np.asarray(lfilter(b, a, u - start, axis=0) + start)
