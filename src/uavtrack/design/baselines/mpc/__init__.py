"""Static-gain, unconstrained MPC in Maciejowski's Delta-u form (thesis Section 2.5; id ``mpc``).

See docs/theory/baseline-controllers.md (MPC).

Controlled outputs ``z = C_z x = [p, phi, r_bar]`` of the design model with references
``T = [0, phi_ref, r_bar_ref]``; the decision variable is ``DeltaU = [du[k]; ...; du[k+Hu-1]]``
(J. M. Maciejowski, *Predictive Control with Constraints*, Prentice Hall, 2002, Sections 2.6 and 3.1).

Index alignment (decided here): from the state ``x[k]`` and the previous command ``u[k-1]`` the
prediction covers ``z[k+1] .. z[k+Hp]``; the inputs are ``u[k+j] = u[k-1] + du[k] + ... + du[k+j]``
for ``j < Hu`` and are held at ``u[k+Hu-1]`` beyond. Stacked::

    Z = Psi x[k] + Upsilon u[k-1] + Theta DeltaU
    Psi_i = C_z A^i,   Upsilon_i = C_z E_i,   Theta_ij = C_z E_(i-j) (j < i, else 0),   E_i = sum_(l<i) A^l B

for block rows ``i = 1..Hp`` and block columns ``j = 0..Hu-1``. Only ``r[k]`` and ``r[k+1]`` are
known (the controller protocol gives ``ref_now`` and ``ref_next``), so the target is
``T[k+1] = r[k+1]`` and ``T[k+i] = 2 r[k+1] - r[k]`` for ``i >= 2`` (linear extrapolation to
``k+2``, held beyond). The cost::

    V = sum_(i=1..Hp) |z[k+i] - T[k+i]|_Q^2 + sum_(j=0..Hu-1) |du[k+j]|_R^2 + sum_(j=0..Hu-1) |u[k+j]|_S^2

is minimized by ``DeltaU* = H^-1 (Theta^T Q eps - L^T S 1 u[k-1])``, ``H = Theta^T Q Theta + R +
L^T S L`` (``Q``, ``R``, ``S`` block-diagonal over the horizons, ``L`` the lower block-triangular
matrix of identities that sums the moves, ``1`` the stacked identities) and
``eps = T - Psi x[k] - Upsilon u[k-1]``. For ``S = 0`` this is the thesis' textbook
``(Theta^T Q Theta + R)^-1 Theta^T Q eps``. The first block gives ``u[k] = u[k-1] + M1 eps - N1 u[k-1]``
(``M1``, ``N1`` the first ``m`` rows of ``H^-1 Theta^T Q`` and ``H^-1 L^T S 1``), which collapses
into the static gains::

    u[k] = -K_x x[k] + K_u u[k-1] + K_r1 r[k+1] - K_r2 r[k]

``K_x = M1 Psi``, ``K_u = I - M1 Upsilon - N1``, ``K_r1 = M1 Lambda_1``, ``K_r2 = M1 Lambda_2``,
where ``T = Lambda_1 r[k+1] - Lambda_2 r[k]`` and ``r = [phi_ref, r_bar_ref]``.

Why the input-level weight ``S`` (an addition to the thesis' design; ``S = 0`` is the literal
design):

- With ``S = 0`` the loop on the augmented state ``[x, u[k-1]]`` has an eigenvalue at exactly 1,
  whatever ``Q``, ``R`` and the horizons. The 3-state airframe has a one-parameter family of
  equilibria with ``p = 0`` and a constant yaw rate held by a constant aileron / rudder pair;
  there ``p = phi = r_bar = 0`` (the washout removes the constant ``r``) and ``du = 0``, so the
  cost is zero and the controller keeps whatever trim it has. :func:`design_mpc` rejects it.
- At ``Hp = 2`` (80 ms) the prediction ends inside the 0.2 s Padé delay, whose step response is
  negative there (1, -0.29, -0.33 at 0, 40, 80 ms): a move's predicted effect on ``p`` and
  ``r`` has the wrong sign, so a weight on the raw yaw rate destabilizes that trim mode, and the
  pure Delta-u gains are stable only when very slow (spectral radius about 0.985 besides the
  eigenvalue at 1, in a random search of 20000 weight sets).
- A weight on the input levels (Maciejowski's penalty on the distance of the inputs from their
  resting values, here 0) acts without that lag: it removes the trim mode and gives the aileron
  a proportional action on the predicted roll error. With the tuned defaults the loop settles
  the roll doublet in about 1.3-1.6 s.

The price: integral action only where the steady state needs no surface deflection. A constant
roll reference on the 3-state plant needs none (the steady roll error is zero), but a constant
disturbance torque or the sideslip plant's steady turn do, and leave a steady roll error
(about 2.3 deg for the 20 s disturbance step of the roll doublet, 0.4 deg on the sideslip
plant at 20 deg bank). Weighting only the rudder level would keep the aileron free, but no
stable, well-damped rudder-only design was found at ``Hp = 2``. (The pure Delta-u form has no
disturbance integral action either: without a disturbance term in the prediction the trim mode
at 1 drifts under a constant torque.)

The disturbance variant (:func:`design_mpc_disturbance`; thesis Section 3.4, MPC)
----------------------------------------------------------------------------------

Prediction model, state ``xi = [p, r, phi, x_w, u[k-D], ..., u[k-1]]`` (``D = 5`` at 25 Hz): the
ZOH 3-state aircraft driven by the oldest slot of an exact delay line (a shift register of the past
commands fed by ``u[k]``), the digital washout of the sampled yaw rate
``x_w[k+1] = e^(-a dt) x_w[k] + (1 - e^(-a dt)) / a r[k]``, ``r_bar = r - a x_w`` (the filter of
:func:`uavtrack.analysis.metrics.washout`), and the disturbance through the ZOH ``G``. No Padé model:
the thesis found that it made this design oscillate. With ``d^`` held over the horizon (``A_d = I``)::

    Z = Psi xi[k] + Upsilon u[k-1] + Theta DeltaU + Omega d^[k],   Omega_i = C_z sum_(l<i) A^l G

Horizon window (decided here): ``Z`` covers ``z[k+D+1] .. z[k+D+Hp]`` (Maciejowski's window start
``H_w = D + 1``). The first ``D`` predicted samples do not depend on the moves, so adding them to the
cost adds only a constant and leaves the gains unchanged, while ``Hp = 2`` counted from ``k + 1`` would
lie inside the delay (``Theta = 0``). Targets as above: ``r[k+1]`` at ``k + 1``, ``2 r[k+1] - r[k]``
beyond.

Input-level weight relative to the disturbance's steady input (decided here)::

    V = sum_i |z[k+i] - T[k+i]|_Q^2 + sum_j |du[k+j]|_R^2 + sum_j |u[k+j] - u_ss(d^)|_S^2,
    u_ss(d) = N_d d = -B_pr^+ G_pr d

``u_ss`` holds the aircraft at rest (``p = r = 0``; ``B_pr``, ``G_pr`` the ``p, r`` rows of the ZOH
model) against a constant ``d``. With ``|u|_S^2`` as in the nominal design the loop's rest point under
a constant torque is a compromise between the level cost and the roll error, even with ``Omega d^``
in the prediction: with the default weights the disturbed roll doublet on the thesis plant kept a
roll error of 1.4 deg at 31 s and -1.6 deg at the end (2.1 and -2.5 deg without any ``d^``). Relative to
``u_ss(d^)`` the point ``phi = phi_ref``, ``p = r = 0``, ``u = u_ss(d^)`` has zero cost and is the
fixed point of the law whenever ``d^ = d``; the inversion UDE returns ``d^ = d`` at every steady state
(its model is exact for constant inputs, also behind actuators or a Padé model of unit DC gain), so the
steady roll error is zero. ``S`` keeps removing the yaw-rate trim mode. The first block of
``DeltaU* = H^-1 (Theta^T Q eps - L^T S 1 (u[k-1] - u_ss(d^)))``,
``eps = T - Psi xi - Upsilon u[k-1] - Omega d^``, collapses into::

    u[k] = -K_x xi[k] + K_u u[k-1] + K_r1 r[k+1] - K_r2 r[k] + K_d d^[k],   K_d = -M1 Omega + N1 N_d

with ``K_x``, ``K_u``, ``K_r1``, ``K_r2`` as above. The controller measures ``[p, r, phi]``, runs the
washout and the delay line as internal model states (exact: the delay line holds the commands sent),
keeps ``u[k-1]`` and runs the inversion UDE (:func:`uavtrack.estimation.inversion_ude.design_inversion_ude`
on the ZOH aircraft with ``input_delay = D``) for ``d^``.

Modules (imports run one way): :mod:`.prediction` (stacked prediction matrices, loop matrix),
:mod:`.nominal` (:func:`design_mpc`) and :mod:`.disturbance` (:func:`design_mpc_disturbance`).
"""

from .disturbance import (
    DISTURBANCE_DEFAULT_Q,
    DISTURBANCE_DEFAULT_R,
    DISTURBANCE_DEFAULT_S,
    DISTURBANCE_HORIZON,
    DISTURBANCE_WASHOUT_CORNER,
    MPCDisturbanceController,
    MPCDisturbanceDesign,
    design_mpc_disturbance,
)
from .nominal import DEFAULT_HORIZON, DEFAULT_Q, DEFAULT_R, DEFAULT_S, MPCController, MPCDesign, design_mpc
from .prediction import CONTROLLED_OUTPUTS, prediction_matrices

__all__ = [
    "CONTROLLED_OUTPUTS",
    "DEFAULT_HORIZON",
    "DEFAULT_Q",
    "DEFAULT_R",
    "DEFAULT_S",
    "DISTURBANCE_DEFAULT_Q",
    "DISTURBANCE_DEFAULT_R",
    "DISTURBANCE_DEFAULT_S",
    "DISTURBANCE_HORIZON",
    "DISTURBANCE_WASHOUT_CORNER",
    "MPCController",
    "MPCDesign",
    "MPCDisturbanceController",
    "MPCDisturbanceDesign",
    "design_mpc",
    "design_mpc_disturbance",
    "prediction_matrices",
]
