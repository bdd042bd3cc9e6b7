"""The float path of an affine controller (:class:`AffineStep`) against its array ``step``.

The LQ tracker's law (thesis eq. 2.47) and the reconstruction of its Padé and washout states run
on tuples of floats in a one-aircraft loop; on the same inputs they must give the array path's
commands and next memory to rounding, with and without saturation, over a closed-loop sequence.
"""

from __future__ import annotations

import numpy as np
import pytest

from uavtrack.design.affine_step import AffineStep
from uavtrack.errors import DimensionError
from uavtrack.experiments.config import CONFIGS, MEASURED_STATES
from uavtrack.models.ultrastick import INPUT_LIMITS


@pytest.mark.parametrize("limits", [None, INPUT_LIMITS])
def test_float_path_equals_array_path_over_a_sequence(limits: np.ndarray | None) -> None:
    controller = CONFIGS["lq-tracker"]().design().controller(measured=MEASURED_STATES, input_limits=limits)
    affine = controller.affine_step()
    assert affine is not None
    rng = np.random.default_rng(11)
    memory = controller.initial_memory(())
    floats = tuple(memory.tolist())
    saturated = 0
    for _ in range(200):
        measurement = rng.normal(scale=[0.5, 0.3, 0.4])
        ref_now, ref_next = np.array([rng.normal(scale=0.5), 0.0]), np.array([rng.normal(scale=0.5), 0.0])
        u, memory = controller.step(memory, measurement, ref_now, ref_next)
        u_float, floats = affine.step(floats, tuple(measurement.tolist()), tuple(ref_now.tolist()),
                                      tuple(ref_next.tolist()))
        scale = 1.0 + np.abs(u).max()
        assert np.allclose(u_float, u, rtol=0.0, atol=1e-12 * scale)
        assert np.allclose(floats, memory, rtol=0.0, atol=1e-12 * (1.0 + np.abs(memory).max()))
        floats = tuple(memory.tolist())  # both paths go on from the same memory
        if limits is not None:
            saturated += int(np.any(np.abs(u) >= limits))
    if limits is not None:
        assert saturated > 0  # the sequence reaches the limits, so the saturation is compared too


def test_controllers_with_own_memory_have_no_float_path() -> None:
    assert CONFIGS["minimax"]().controller().affine_step() is None  # estimator memory: the array path


def test_shapes_are_checked() -> None:
    eye = np.eye(2)
    with pytest.raises(DimensionError, match="L_x must have shape"):
        AffineStep.from_matrices(measured=(0,), internal=(1,), L_x=np.ones((1, 3)), L_now=np.zeros((1, 1)),
                                 L_next=np.zeros((1, 1)), A_internal=eye[1:], B_internal=np.ones((1, 1)))
    with pytest.raises(DimensionError, match="measured and internal must split"):
        AffineStep.from_matrices(measured=(0,), internal=(0,), L_x=np.ones((1, 2)), L_now=np.zeros((1, 1)),
                                 L_next=np.zeros((1, 1)), A_internal=eye[1:], B_internal=np.ones((1, 1)))
    step = AffineStep.from_matrices(measured=(0,), internal=(1,), L_x=np.ones((1, 2)), L_now=np.zeros((1, 1)),
                                    L_next=np.zeros((1, 1)), A_internal=eye[1:], B_internal=np.ones((1, 1)))
    with pytest.raises(DimensionError, match="must have 4 entries together; got 3"):
        step.step((0.0,), (1.0,), (0.0,), ())
