"""The shared status enum, the one ``readonly`` and the one figure writer."""

from __future__ import annotations

import csv
import io
import json
import pickle

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from uavtrack._validation import readonly
from uavtrack.errors import OutputPathError
from uavtrack.status import RunStatus

OLD_STRINGS = {"OK": "ok", "DIVERGED": "diverged", "SINGULAR_ATTITUDE": "SingularAttitude",
               "COMPLETED": "completed", "CRASHED": "crashed", "TIMEOUT": "timeout"}


def test_values_are_the_old_strings():
    assert {member.name: member.value for member in RunStatus} == OLD_STRINGS
    for member in RunStatus:
        assert member == member.value and str(member) == member.value and f"{member}" == member.value


def test_old_names_are_aliases():
    from uavtrack.models.quadrotor.params import Status
    from uavtrack.sim.fixed_wing.record import STATUS_COMPLETED, STATUS_CRASHED, STATUS_TIMEOUT
    from uavtrack.sim.linear.result import STATUS_DIVERGED, STATUS_OK

    assert Status is RunStatus
    assert (STATUS_OK, STATUS_DIVERGED) == (RunStatus.OK, RunStatus.DIVERGED)
    assert (STATUS_COMPLETED, STATUS_CRASHED, STATUS_TIMEOUT) == (RunStatus.COMPLETED, RunStatus.CRASHED,
                                                                  RunStatus.TIMEOUT)


@pytest.mark.parametrize("member", list(RunStatus))
def test_round_trips_write_the_same_bytes(member):
    assert json.dumps({"status": member}) == json.dumps({"status": member.value})
    text = io.StringIO()
    csv.writer(text).writerow(["run", member])
    assert text.getvalue() == f"run,{member.value}\r\n"
    assert pickle.loads(pickle.dumps(member)) is member
    array = np.array([member, RunStatus.OK])
    assert array.dtype.kind == "U" and array.tolist() == [member.value, "ok"]
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, status=array)
    plain = io.BytesIO()
    np.savez(plain, allow_pickle=False, status=np.array([member.value, "ok"]))
    assert buffer.getvalue() == plain.getvalue()
    assert RunStatus(np.load(io.BytesIO(buffer.getvalue()))["status"][0]) is member


def test_flight_summary_json_is_unchanged():
    from uavtrack.sim.fixed_wing.record import FlightSummary

    summary = FlightSummary(lifted_off=True, landed=False, stopped=False, max_sink_rate_mps=float("nan"),
                            waypoints_passed=1, waypoints_total=3, liftoff_s=2.0, touchdown_s=None, stop_s=None,
                            realtime_factor=5.0, duration_s=9.0, status=RunStatus.TIMEOUT, reason="late")
    text = json.dumps(summary.to_json(), indent=2)
    assert '"status": "timeout"' in text
    assert json.loads(text)["status"] == "timeout"


def test_simulation_status_is_the_enum():
    from uavtrack.sim.linear.result import SimulationResult

    result = SimulationResult(t=np.zeros(1), x=np.zeros((1, 1)), y=np.zeros((1, 1)), u=np.zeros((1, 1)),
                              saturated=np.zeros((1, 1), bool), ref=np.zeros((1, 1)), d=np.zeros((1, 1)),
                              status=RunStatus.OK, reason="", output_names=("y",))
    assert result.ok is True
    batch = SimulationResult(t=np.zeros(1), x=np.zeros((2, 1, 1)), y=np.zeros((2, 1, 1)), u=np.zeros((2, 1, 1)),
                             saturated=np.zeros((2, 1, 1), bool), ref=np.zeros((1, 1)), d=np.zeros((1, 1)),
                             status=np.array([RunStatus.OK, RunStatus.DIVERGED]), reason=np.array(["", "x"]),
                             output_names=("y",))
    assert batch.ok.tolist() == [True, False]
    assert pickle.loads(pickle.dumps(result)).status is RunStatus.OK


def test_readonly_copies_casts_or_marks_in_place():
    source = np.arange(4.0)
    copied = readonly(source)
    assert copied is not source and not copied.flags.writeable and source.flags.writeable
    assert copied.dtype == source.dtype
    assert readonly([1, 0, 2], bool).dtype == np.bool_
    ints = np.arange(3)
    assert readonly(ints).dtype == ints.dtype
    assert readonly(ints, float).dtype == np.float64
    in_place = np.ones(2)
    assert readonly(in_place, float, copy=False) is in_place and not in_place.flags.writeable
    cast = np.ones(2)
    assert readonly(cast, int, copy=False) is not cast and cast.flags.writeable


def _figure():
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [0, 1])
    return fig


def test_save_formats_and_return_type(tmp_path):
    from uavtrack.reporting.plots import save

    written = save(_figure(), tmp_path / "a.png")
    assert written == [tmp_path / "a.png"] and written[0].read_bytes()[:4] == b"\x89PNG"
    both = save(_figure(), tmp_path / "b.png", formats=("png", "pdf"))
    assert both == [tmp_path / "b.png", tmp_path / "b.pdf"]
    assert both[1].read_bytes()[:4] == b"%PDF"
    assert save(_figure(), tmp_path / "c.png", tight=True) == [tmp_path / "c.png"]
    assert plt.get_fignums() == []


def test_quadrotor_save_is_the_shared_writer(tmp_path):
    from uavtrack.reporting import plots, quadrotor_plots

    old = quadrotor_plots.save(_figure(), tmp_path / "old.png")
    new = plots.save(_figure(), tmp_path / "new.png", formats=quadrotor_plots.FORMATS)
    assert [p.suffix for p in old] == [p.suffix for p in new] == [".png", ".pdf"]
    assert old[0].read_bytes() == new[0].read_bytes()


def test_save_failure_leaves_no_file(tmp_path):
    from uavtrack.reporting.plots import save

    (tmp_path / "a.pdf").mkdir()  # a folder in the way of the PDF
    with pytest.raises(OutputPathError):
        save(_figure(), tmp_path / "a.png", formats=("png", "pdf"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pdf"]
    assert plt.get_fignums() == []
