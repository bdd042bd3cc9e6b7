"""``to_json()``: every serialisable result gives plain JSON types whose values equal its arrays."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from uavtrack.experiments.config import CONFIGS
from uavtrack.experiments.design_output import design_json
from uavtrack.experiments.quadrotor import QuadrotorConfig
from uavtrack.experiments.toml_output import config_toml
from uavtrack.models.flight.sensors import SensorConfig
from uavtrack.sim.fixed_wing.record import FlightSummary


def _round_trip(data):
    """``data`` after json.dumps / json.loads; equal to ``data`` when it holds plain JSON types only."""
    text = json.dumps(data)
    assert json.loads(text) == data
    return json.loads(text)


@pytest.mark.parametrize("controller", list(CONFIGS))
def test_every_design_round_trips_through_json(controller):
    config = CONFIGS[controller]()
    design = config.design()  # make test installs every extra a design needs: no skip
    data = _round_trip(design.to_json())
    if "gains" in data:  # the baselines: every gain by name
        for name, value in design.gains().items():
            np.testing.assert_array_equal(np.array(data["gains"][name]), np.asarray(value))
    for name in ("K_x", "K_x1", "K_S2", "K_r", "K_d"):
        if name in data and hasattr(design, name):
            np.testing.assert_array_equal(np.array(data[name]), getattr(design, name))
    eigenvalues = np.asarray(getattr(design, "closed_loop_eigenvalues", []), dtype=complex)
    np.testing.assert_array_equal(np.array([complex(re, im) for re, im in data["closed_loop_eigenvalues"]]),
                                  eigenvalues)
    payload = design_json(config, design)
    assert list(payload)[:4] == ["dt", "A", "B", "C_r"] and {k: payload[k] for k in data} == data


def test_lq_tracker_and_minimax_keys():
    lq = CONFIGS["lq-tracker"]().design()
    assert list(lq.to_json()) == ["Q1", "Q2", "R", "K_x1", "K_x", "K_S2", "K_r", "dare_residual",
                                  "closed_loop_eigenvalues"]
    np.testing.assert_array_equal(np.array(lq.to_json()["Q1"]), lq.weights.Q1)
    mm = CONFIGS["minimax"]().design()
    data = _round_trip(mm.to_json())
    assert data["gamma"] == mm.gamma and data["dare_residual"] == mm.game_dare_residual
    np.testing.assert_array_equal(np.array(data["G"]), mm.system.G)


def test_sensor_and_quadrotor_configs_and_flight_summary():
    sensors = SensorConfig()
    assert SensorConfig(**_round_trip(sensors.to_json())) == sensors
    quad = QuadrotorConfig(scenario="lqr-steady")
    assert _round_trip(quad.to_json())["steps"] == quad.steps
    summary = FlightSummary(lifted_off=True, landed=False, stopped=False, max_sink_rate_mps=math.nan,
                            waypoints_passed=1, waypoints_total=3, liftoff_s=2.0, touchdown_s=None, stop_s=None,
                            realtime_factor=5.0, duration_s=9.0)
    data = _round_trip(summary.to_json())
    assert data["max_sink_rate_mps"] is None and data["events"] == {"liftoff": 2.0} and data["status"] == "completed"
    assert type(summary.to_json()["status"]) is str


def test_old_names_warn_and_agree():
    sensors = SensorConfig()
    with pytest.warns(DeprecationWarning, match="use to_json"):
        assert sensors.to_dict() == sensors.to_json()
    quad = QuadrotorConfig(scenario="lqr-steady")
    with pytest.warns(DeprecationWarning, match="use to_json"):
        assert quad.as_dict() == quad.to_json()


def test_config_toml_parses_back_without_none():
    data = {"w_phi": 87.9, "R_diag": [1.0, 2.0], "tau": None, "name": "x\u00b0", "inner": {"a": [[1.0], [2.0]],
                                                                                            "b": None}}
    assert tomllib.loads(config_toml(data)) == {"w_phi": 87.9, "R_diag": [1.0, 2.0], "name": "x\u00b0",
                                                "inner": {"a": [[1.0], [2.0]]}}
    for controller in ("simple-lq", "lq-tracker", "ff"):
        config = CONFIGS[controller]()
        parsed = tomllib.loads(config_toml(config.model_dump()))
        assert type(config).model_validate(parsed) == config


@pytest.mark.parametrize("controller", list(CONFIGS))
def test_every_controller_config_round_trips_and_writes_the_same_toml(controller):
    config = CONFIGS[controller]()
    data = _round_trip(config.to_json())
    assert type(config).model_validate(data) == config
    assert json.dumps(data) == json.dumps(config.model_dump())  # the meta.json bytes of model_dump()
    assert config_toml(data) == config_toml(config.model_dump())
    assert tomllib.loads(config_toml(data)) == {k: v for k, v in data.items() if v is not None}


def test_campaign_fly_and_attitude_configs():
    from uavtrack.estimation.attitude import AttitudeEKFConfig
    from uavtrack.experiments.fly.runner import FlyConfig
    from uavtrack.experiments.robustness import campaign_hash
    from uavtrack.experiments.robustness.campaign import RobustnessConfig

    campaign = RobustnessConfig(levels_pct=(0.0, 50.0), limit_corners=4)
    data = _round_trip(campaign.to_json())
    assert RobustnessConfig(**data) == campaign and data["levels_pct"] == [0.0, 50.0]
    hashed = campaign.hashed()
    assert {k: v for k, v in hashed.items() if k not in ("engine_version", "kernel")} == {
        k: v for k, v in data.items() if k != "kernel"}
    assert campaign_hash(hashed) == campaign_hash(campaign.hashed())
    ekf = AttitudeEKFConfig(init_bias=(0.01, 0.0, 0.0))
    data = _round_trip(ekf.to_json())
    assert AttitudeEKFConfig(**data) == ekf and json.dumps(data) == json.dumps(ekf.model_dump())
    fly = FlyConfig(gps_dropouts=((100.0, 130.0),))
    data = _round_trip(fly.to_json())
    assert FlyConfig(**data) == fly and data["gps_dropouts"] == [[100.0, 130.0]]


def test_default_campaign_hash_is_unchanged():
    """A campaign folder resumes only under the same hash: the default campaign's must stay this value (it changes
    with ``ENGINE_VERSION`` or a new campaign field, and then old folders no longer resume)."""
    from uavtrack.experiments.robustness import campaign_hash
    from uavtrack.experiments.robustness.campaign import ENGINE_VERSION, RobustnessConfig

    config = RobustnessConfig(kernel="numpy")
    assert ENGINE_VERSION == "5"
    assert campaign_hash(config.hashed()) == "af2d46a591f5c9c563b8192a27fecd75c3a1f1e8b7688110ba6c49d4713940fe"


def test_a_design_result_without_gains_cannot_be_made() -> None:
    from uavtrack.design.json_values import GainsJson

    class NoGains(GainsJson):
        pass

    with pytest.raises(TypeError, match=r"abstract method '?gains"):
        NoGains()
