"""Discrete generalized plants of the H-infinity problems (the package docstring): the nominal one
around the design model and its extension by the shaped torques and the UDE's model of ``d^``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...._types import FloatArray
from ...._validation import readonly
from ....errors import DimensionError, InvalidValueError
from ....linalg.discretize import zoh
from ....models.linear import LinearSystem
from .weights import HinfWeights

MEASUREMENT_NAMES = ("phi_ref", "p", "r", "phi")
"""Controller inputs ``y`` of the synthesis, in order."""
DISTURBANCE_MEASUREMENT_NAMES = ("phi_ref", "p", "r", "phi", "d_hat_L", "d_hat_N")
"""Controller inputs ``y`` of the disturbance synthesis, in order."""


@dataclass(frozen=True, eq=False)
class GeneralizedPlant:
    """Discrete generalized plant ``P`` of the H-infinity problem (partitioned state space).

    ``x+ = A x + B1 w + B2 u``, ``z = C1 x + D11 w + D12 u``, ``y = C2 x + D21 w + D22 u`` with
    ``B = [B1, B2]``, ``C = [C1; C2]``, ``D = [[D11, D12], [D21, D22]]``. States are the design
    model's, then the ideal model ``T_ry``, then the roll-error weight.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    n_w: int
    n_z: int
    dt: float
    w_names: tuple[str, ...]
    z_names: tuple[str, ...]

    @property
    def n(self) -> int:
        """States of the generalized plant."""
        return int(self.A.shape[0])

    @property
    def n_u(self) -> int:
        """Control inputs."""
        return int(self.B.shape[1]) - self.n_w

    @property
    def n_y(self) -> int:
        """Measurements fed to the controller."""
        return int(self.C.shape[0]) - self.n_z

    @property
    def B1(self) -> FloatArray:
        """Exogenous-input matrix."""
        return self.B[:, : self.n_w]

    @property
    def B2(self) -> FloatArray:
        """Control-input matrix."""
        return self.B[:, self.n_w :]

    @property
    def C1(self) -> FloatArray:
        """Performance-output matrix."""
        return self.C[: self.n_z]

    @property
    def C2(self) -> FloatArray:
        """Measurement matrix."""
        return self.C[self.n_z :]

    @property
    def D11(self) -> FloatArray:
        """``w -> z`` feedthrough."""
        return self.D[: self.n_z, : self.n_w]

    @property
    def D12(self) -> FloatArray:
        """``u -> z`` feedthrough."""
        return self.D[: self.n_z, self.n_w :]

    @property
    def D21(self) -> FloatArray:
        """``w -> y`` feedthrough."""
        return self.D[self.n_z :, : self.n_w]

    @property
    def D22(self) -> FloatArray:
        """``u -> y`` feedthrough (zero by construction)."""
        return self.D[self.n_z :, self.n_w :]

    def closed_loop(self, Ak: FloatArray, Bk: FloatArray, Ck: FloatArray,
                    Dk: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(A, B, C, D)`` of ``w -> z`` with the controller ``u = Ck xk + Dk y`` (lower LFT, ``D22 = 0``).

        States are ``[x_plant; x_controller]``.
        """
        A, B1, B2, C1, C2 = self.A, self.B1, self.B2, self.C1, self.C2
        D11, D12, D21 = self.D11, self.D12, self.D21
        A_cl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
        B_cl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21])
        C_cl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck])
        D_cl = D11 + D12 @ Dk @ D21
        return A_cl, B_cl, C_cl, D_cl


def _validate_system(system: object, measured: tuple[int, ...]) -> tuple[LinearSystem, tuple[int, int, int]]:
    if not isinstance(system, LinearSystem):
        raise InvalidValueError(f"system must be a LinearSystem; got {type(system).__name__}")
    if not system.is_discrete:
        raise InvalidValueError("system must be discrete (dt set); use system.discretize(dt)")
    if system.m != 2:
        raise DimensionError(
            f"system must have m = 2 inputs (aileron and rudder commands); got {system.m}"
        )
    if system.p != 2:
        raise DimensionError(
            f"system must have 2 outputs (the tracked [phi, r_bar], C_r); got {system.p}"
        )
    try:
        indices = tuple(int(i) for i in measured)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"measured must be 3 state indices of [p, r, phi]; got {measured!r}") from exc
    if len(indices) != 3:
        raise DimensionError(f"measured must hold 3 state indices ([p, r, phi]); got {len(indices)}")
    if len(set(indices)) != 3 or not all(0 <= i < system.n for i in indices):
        raise InvalidValueError(
            f"measured must list 3 distinct state indices in 0..{system.n - 1}; got {indices}"
        )
    return system, (indices[0], indices[1], indices[2])


def _generalized_plant(system: LinearSystem, weights: HinfWeights, measured: tuple[int, int, int]) -> GeneralizedPlant:
    """Assemble ``P`` (package docstring) from the design model and the weights."""
    assert system.dt is not None  # checked by _validate_system
    dt = float(system.dt)
    n, m = system.n, system.m
    A, B, C, D = system.A, system.B, system.C, system.D
    # ideal model 1 / (tau s + 1), ZOH: xT+ = aT xT + bT phi_ref, y_T = xT
    aT_m, bT_m = zoh(np.array([[-1.0 / weights.tau]]), np.array([[1.0 / weights.tau]]), dt)
    aT, bT = float(aT_m[0, 0]), float(bT_m[0, 0])
    # roll-error weight k (s/wz + 1)/(s/wp + 1) = d + c wp / (s + wp), ZOH, driven by e1 = xT - phi
    wz, wp, k = weights.We1_zero, weights.We1_pole, weights.We1_gain
    aW_m, bW_m = zoh(np.array([[-wp]]), np.array([[wp]]), dt)
    aW, bW = float(aW_m[0, 0]), float(bW_m[0, 0])
    cW, dW = k * (1.0 - wp / wz), k * wp / wz

    N = n + 2
    iT, iW = n, n + 1
    n_w = 6
    # w = [phi_ref, d_a, d_r, n_p, n_r, n_phi]; u = [delta_a_cmd, delta_r_cmd]
    Ag = np.zeros((N, N))
    Ag[:n, :n] = A
    Ag[iT, iT] = aT
    # e1 = xT - (C[0] x + D[0] u)
    Ag[iW, iW] = aW
    Ag[iW, iT] = bW
    Ag[iW, :n] = -bW * C[0]
    B1 = np.zeros((N, n_w))
    B1[iT, 0] = bT
    B1[:n, 1:3] = B * weights.Wd
    B1[iW, 1:3] = -bW * D[0] * weights.Wd
    B2 = np.zeros((N, m))
    B2[:n] = B
    B2[iW] = -bW * D[0]
    # z = [We1 e1, We2 r_bar, Wp p, Wu u]
    n_z = 3 + m
    C1 = np.zeros((n_z, N))
    C1[0, iW] = cW
    C1[0, iT] = dW
    C1[0, :n] = -dW * C[0]
    C1[1, :n] = weights.We2_gain * C[1]
    C1[2, measured[0]] = weights.Wp
    D11 = np.zeros((n_z, n_w))
    D11[0, 1:3] = -dW * D[0] * weights.Wd
    D11[1, 1:3] = weights.We2_gain * D[1] * weights.Wd
    D12 = np.zeros((n_z, m))
    D12[0] = -dW * D[0]
    D12[1] = weights.We2_gain * D[1]
    D12[3:, :] = np.diag(weights.Wu)
    # y = [phi_ref, p + Wn n_p, r + Wn n_r, phi + Wn n_phi]
    n_y = 4
    C2 = np.zeros((n_y, N))
    for row, state in enumerate(measured, start=1):
        C2[row, state] = 1.0
    D21 = np.zeros((n_y, n_w))
    D21[0, 0] = 1.0
    D21[1:, 3:] = np.diag(weights.Wn)
    D22 = np.zeros((n_y, m))
    return GeneralizedPlant(
        A=readonly(Ag), B=readonly(np.hstack([B1, B2])), C=readonly(np.vstack([C1, C2])),
        D=readonly(np.block([[D11, D12], [D21, D22]])), n_w=n_w, n_z=n_z, dt=dt,
        w_names=("phi_ref", "d_a", "d_r", "n_p", "n_r", "n_phi"),
        z_names=("We1_e_phi", "We2_r_bar", "Wp_p", "Wu_delta_a", "Wu_delta_r"),
    )


def _disturbance_plant(system: LinearSystem, weights: HinfWeights, measured: tuple[int, int, int],
                       shape: tuple[float, float], Wn_d: FloatArray, lowpass_pole: float) -> GeneralizedPlant:
    """The nominal generalized plant extended by the shaped torques and the UDE's model of ``d^``.

    New states ``x_s`` (2, the shaping filter, ``d = x_s``) and ``x_f`` (2, ``d^`` before noise);
    new exogenous inputs ``[w_L, w_N]`` (driving the shaping) and ``[n_dL, n_dN]`` (estimate noise);
    new measurements ``d^ = x_f + Wn_d n_d``.
    """
    nominal = _generalized_plant(system, weights, measured)
    n0, nw0, nz, ny0, m = nominal.n, nominal.n_w, nominal.n_z, nominal.n_y, nominal.n_u
    gain, corner = shape
    a_s_m, b_s_m = zoh(np.array([[-corner]]), np.array([[corner]]), nominal.dt)
    a_s, b_s = float(a_s_m[0, 0]), float(b_s_m[0, 0])
    a_f = float(lowpass_pole)
    q = 2
    N, n_w, n_y = n0 + 2 * q, nw0 + 2 * q, ny0 + q
    i_s, i_f = n0, n0 + q
    I2 = np.eye(q)
    A = np.zeros((N, N))
    A[:n0, :n0] = nominal.A
    A[: system.n, i_s : i_s + q] = system.G  # the shaped torques enter through G
    A[i_s : i_s + q, i_s : i_s + q] = a_s * I2
    A[i_f : i_f + q, i_s : i_s + q] = (1.0 - a_f) * I2  # UDE: d^[k+1] = a_f d^[k] + (1 - a_f) d[k]
    A[i_f : i_f + q, i_f : i_f + q] = a_f * I2
    B1 = np.zeros((N, n_w))
    B1[:n0, :nw0] = nominal.B1
    B1[i_s : i_s + q, nw0 : nw0 + q] = gain * b_s * I2
    B2 = np.zeros((N, m))
    B2[:n0] = nominal.B2
    C1 = np.zeros((nz, N))
    C1[:, :n0] = nominal.C1
    C2 = np.zeros((n_y, N))
    C2[:ny0, :n0] = nominal.C2
    C2[ny0:, i_f : i_f + q] = I2
    D11 = np.zeros((nz, n_w))
    D11[:, :nw0] = nominal.D11
    D21 = np.zeros((n_y, n_w))
    D21[:ny0, :nw0] = nominal.D21
    D21[ny0:, nw0 + q :] = np.diag(Wn_d)
    D12, D22 = np.array(nominal.D12), np.zeros((n_y, m))
    return GeneralizedPlant(
        A=readonly(A), B=readonly(np.hstack([B1, B2])), C=readonly(np.vstack([C1, C2])),
        D=readonly(np.block([[D11, D12], [D21, D22]])), n_w=n_w, n_z=nz, dt=nominal.dt,
        w_names=(*nominal.w_names, "w_L", "w_N", "n_dL", "n_dN"), z_names=nominal.z_names,
    )
