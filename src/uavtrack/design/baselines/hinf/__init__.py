"""Discrete H-infinity tracker through an ideal model (thesis Section 2.5; docs/theory/baseline-controllers.md).

The roll reference drives an ideal model ``T_ry = 1 / (tau s + 1)``; the weighted errors and
inputs form the performance output ``z`` of a discrete generalized plant built around the
augmented design model (Padé delay and washout included)::

    w = [phi_ref, W_d d_a, W_d d_r, W_n n_p, W_n n_r, W_n n_phi]      (exogenous inputs)
    z = [W_e1 (T_ry phi_ref - phi), W_e2 r_bar, W_p p, W_u1 u_a, W_u2 u_r]
    y = [phi_ref, p + W_n n_p, r + W_n n_r, phi + W_n n_phi]            (controller inputs)
    u = [delta_a_cmd, delta_r_cmd]

``W_e1(s) = k (s / w_z + 1) / (s / w_p + 1)`` is a low-pass error weight of the
``k (0.5 s + 1) / (5 s + 1)`` type (that one is ``w_z = 2``, ``w_p = 0.2`` rad/s), with its zero
near the open-loop bandwidth of about 2 rad/s; the tuned default is ``10 (s / 3.1 + 1) /
(s / 0.09 + 1)``, whose higher DC gain keeps the steady roll error small. ``W_e2``, ``W_p``,
``W_u``, ``W_n`` are constants. With a constant noise weight on ``phi`` the achievable level is
at least ``k W_n,phi`` (at DC the controller cannot tell sensor offset from roll error); the
defaults sit at that floor, where the central controller has near-integral action.

``d`` is an input disturbance added to the surface commands (through ``B``): a small one is
needed for the synthesis, since without it the roll integrator would be a unit-circle mode
untouched by ``w`` (assumption A4 of ``sb10dd``).
The ideal model and ``W_e1`` are ZOH-discretized at the model's sample time.

The central controller comes from SLICOT ``sb10dd`` (slycot, the ``robust`` extra, imported
lazily), with gamma found by bisection; a gamma is accepted only when the closed loop of the
generalized plant and the controller is Schur stable by its eigenvalues and its H-infinity norm
is at most gamma, since the routine may report success below the true optimum. The controller
is then reduced by square-root balanced truncation of its stable part when the reduced closed
loop stays stable and its norm grows by at most ``max_norm_increase``.

Reference timing: the synthesis treats ``phi_ref`` at sample ``k`` as an input known at that
sample; the controller on the protocol feeds it ``ref_next[..., 0]``, the reference of the coming
sample (one sample of preview, as the LQ tracker uses), so the ideal-model output ``T_ry``, which
is strictly proper after ZOH, starts to move one sample after the reference changes.

Disturbance variant (:func:`design_hinf_disturbance`, the disturbance runs of thesis Chapter 3)
---------------------------------------------------------------------------------------------
The torques ``d = [d_L, d_N]`` enter as a known, low-pass-shaped input: two more exogenous inputs
``w_d`` drive ``W_d(s) = k_d / (s / w_d + 1)`` (ZOH, one state per torque, ``d = x_s``), which acts
on the design model through its ``G``. "Known" means that the controller also measures the
disturbance estimate of the inversion UDE (:mod:`uavtrack.estimation.inversion_ude`) and that the
generalized plant holds the UDE's own model of that estimate: on the model it estimates from, the
UDE returns ``d^[k] = a d^[k-1] + (1 - a) d[k-1]`` (its low-pass pole ``a = exp(-dt / 0.32 s)``,
one sample late), so two more states ``x_f`` with ``x_f+ = a x_f + (1 - a) x_s`` are appended and
the estimate is measured as ``x_f`` plus weighted noise::

    w = [phi_ref, W_d d_a, W_d d_r, W_n n_p, W_n n_r, W_n n_phi, w_L, w_N, W_nd n_dL, W_nd n_dN]
    z = [W_e1 (T_ry phi_ref - phi), W_e2 r_bar, W_p p, W_u1 u_a, W_u2 u_r]            (as above)
    y = [phi_ref, p + W_n n_p, r + W_n n_r, phi + W_n n_phi, d^_L + W_nd n_dL, d^_N + W_nd n_dN]

The noise weight ``W_nd`` says how far the controller may trust ``d^``: on the truth plants the
estimate also carries what the UDE does not model (the actuator lag), most at high frequency,
and a controller that trusts it too much (small ``W_nd``, or a large ``k_d``) closes an unstable
loop through the estimator. The central controller then combines feedforward of ``d^`` with the
near-integral action of ``W_e1`` to reject steps. On the protocol
(:class:`HinfDisturbanceController`) the controller runs the UDE itself: its memory is the
controller state followed by the UDE memory; each sample it updates the UDE with the measured
``p, r``, feeds ``[phi_ref, p, r, phi, d^]`` to the H-infinity controller and records the (clipped)
command in the UDE's command buffer, a delay line of the known 5-sample input delay.

Modules (imports run one way, top to bottom): :mod:`.weights` (weights, defaults, validation),
:mod:`.plant` (generalized plants), :mod:`.synthesis` (slycot, ``sb10dd`` at one gamma, bisection),
:mod:`.reduction` (balanced truncation), :mod:`.search` (gamma search then reduction),
:mod:`.nominal` (:func:`design_hinf`) and :mod:`.disturbance` (:func:`design_hinf_disturbance`).
"""

from .disturbance import HinfDisturbanceController, HinfDisturbanceDesign, design_hinf_disturbance
from .nominal import HinfController, HinfDesign, design_hinf
from .plant import DISTURBANCE_MEASUREMENT_NAMES as DISTURBANCE_MEASUREMENT_NAMES
from .plant import MEASUREMENT_NAMES as MEASUREMENT_NAMES
from .plant import GeneralizedPlant
from .plant import _generalized_plant as _generalized_plant
from .reduction import _balanced_truncation as _balanced_truncation
from .synthesis import GAMMA_SEARCH_MAX as GAMMA_SEARCH_MAX
from .synthesis import GAMMA_SEARCH_MIN as GAMMA_SEARCH_MIN
from .synthesis import NORM_RTOL as NORM_RTOL
from .synthesis import SLYCOT_MISSING as SLYCOT_MISSING
from .synthesis import _import_slycot as _import_slycot
from .synthesis import _synthesize as _synthesize
from .weights import DEFAULT_WD_SHAPE as DEFAULT_WD_SHAPE
from .weights import DEFAULT_WEIGHTS as DEFAULT_WEIGHTS
from .weights import DEFAULT_WN as DEFAULT_WN
from .weights import DEFAULT_WN_D as DEFAULT_WN_D
from .weights import DEFAULT_WU as DEFAULT_WU
from .weights import DISTURBANCE_DEFAULT_WEIGHTS as DISTURBANCE_DEFAULT_WEIGHTS
from .weights import DISTURBANCE_DEFAULT_WN as DISTURBANCE_DEFAULT_WN
from .weights import DISTURBANCE_DEFAULT_WU as DISTURBANCE_DEFAULT_WU
from .weights import HinfWeights

__all__ = [
    "GeneralizedPlant",
    "HinfController",
    "HinfDesign",
    "HinfDisturbanceController",
    "HinfDisturbanceDesign",
    "HinfWeights",
    "design_hinf",
    "design_hinf_disturbance",
]
