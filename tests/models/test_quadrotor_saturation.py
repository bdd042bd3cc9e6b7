"""Rotor clipping (docs/theory/quadrotor-experiments.md)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavtrack.models.quadrotor import LUUKKONEN_2011, hover_input, mixer_inverse, rotor_speeds, saturate_rotors


def test_no_clipping_returns_the_command_bit_for_bit():
    command = hover_input() + np.array([0.3, 0.001, -0.002, 0.0005])
    applied, saturated = saturate_rotors(command)
    assert not saturated
    assert applied.tobytes() == command.tobytes()


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-20.0, 20.0), min_size=4, max_size=4), st.floats(300.0, 1200.0))
def test_rotor_speeds_stay_within_limits(values, omega_max):
    command = hover_input() + np.array(values) * np.array([1.0, 0.05, 0.05, 0.01])
    applied, saturated = saturate_rotors(command, LUUKKONEN_2011, omega_max)
    w = mixer_inverse(LUUKKONEN_2011) @ applied
    assert np.all(w >= -1e-6 * omega_max**2) and np.all(w <= omega_max**2 * (1 + 1e-9))
    assert np.all(rotor_speeds(applied) <= omega_max * (1 + 1e-9))
    w_command = mixer_inverse(LUUKKONEN_2011) @ command
    assert saturated == bool(np.any(w_command < 0) or np.any(w_command > omega_max**2))
