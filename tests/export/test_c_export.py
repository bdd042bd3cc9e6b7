"""The C99 export: generated code against the Python controllers, bumpless start, NaN, float bound, bad input."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from typer.testing import CliRunner

from uavtrack.cli import app
from uavtrack.experiments.config import CONFIGS
from uavtrack.experiments.export import (
    CompiledController,
    CompiledModule,
    check_export,
    compile_module,
    export_controller,
    find_compiler,
)
from uavtrack.experiments.export.compiled import STRICT_FLAGS
from uavtrack.experiments.export.job import (
    DOUBLE_TOLERANCE,
    doublet_inputs,
    export_form,
    frozen_samples,
    memory_size,
    python_run,
    random_inputs,
    saturating_scale,
)
from uavtrack.export.float_bound import float_command_bound, piecewise_float_bound
from uavtrack.export.piecewise import FORM_FIELDS, PiecewiseForm, piecewise_form
from uavtrack.export.steady import bumpless_start

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler found (cc, gcc, clang or $CC)")

LINEAR = ("lq-tracker", "ff", "simple-lq", "mpc", "hinf", "minimax")
PIECEWISE = ("integral-ff", "pid", "lq-servo")
EXPORTABLE = LINEAR + PIECEWISE
runner = CliRunner()


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Each exportable controller in double and float: (controller, form, compiled module)."""
    cache = {}

    def get(name, precision):
        if (name, precision) not in cache:
            folder = tmp_path_factory.mktemp(f"{name}-{precision}")
            prefix = name.replace("-", "_")
            export_controller(name, None, precision=precision, prefix=prefix, out=folder / "out")
            library = compile_module(folder / "out", prefix, folder / f"lib{prefix}.so")
            controller = CONFIGS[name]().controller()
            form = export_form(name, controller)
            module = CompiledModule(library, prefix, precision=precision, n_memory=memory_size(form), n_measured=3,
                                    n_reference=2, n_command=2)
            cache[name, precision] = controller, form, module
        return cache[name, precision]

    return get


def _cases(name, form):
    return {"doublet": doublet_inputs(CONFIGS[name]().controller(), CONFIGS[name]()),
            "random": random_inputs(7, scale=saturating_scale(form))}


@pytest.mark.parametrize("name", EXPORTABLE)
def test_double_commands_equal_python(built, name):
    controller, form, module = built(name, "double")
    for label, (y, r_now, r_next) in _cases(name, form).items():
        u_py, _ = python_run(controller, y, r_now, r_next)
        module.reset()
        u_c, _ = module.run(y, r_now, r_next)
        assert np.max(np.abs(u_c - u_py)) <= DOUBLE_TOLERANCE, label
    saturated = np.any(np.abs(python_run(controller, *_cases(name, form)["random"])[0]) >= form.limits, axis=1)
    assert 0.0 < saturated.mean() < 1.0  # the random inputs drive the commands into the limits, partly


@pytest.mark.parametrize("name", PIECEWISE)
def test_piecewise_random_inputs_switch_the_branch_often(built, name):
    controller, form, _ = built(name, "double")
    assert isinstance(form, PiecewiseForm)
    y, r_now, r_next = _cases(name, form)["random"]
    _, memory = python_run(controller, y, r_now, r_next)
    frozen = frozen_samples(form, memory, y, r_now, r_next)
    assert 0.0 < frozen.mean() < 1.0
    assert np.count_nonzero(frozen[1:] != frozen[:-1]) >= 50  # the branch changes often, not once


@pytest.mark.parametrize("name", PIECEWISE)
def test_piecewise_branches_reproduce_the_controller_step(name):
    """Both branches against controller.step on one sample each, forced by where the inputs sit."""
    controller = CONFIGS[name]().controller()
    form = piecewise_form(controller)
    rng = np.random.default_rng(5)
    memory, y = rng.normal(scale=0.3, size=(400, form.n_memory)), rng.normal(scale=0.3, size=(400, 3))
    r_now, r_next = rng.normal(scale=0.3, size=2), rng.normal(scale=0.3, size=2)
    u_ref, m_ref = controller.step(memory, y, r_now, r_next)
    u, m, frozen = form.step(memory, y, np.tile(r_now, (400, 1)), np.tile(r_next, (400, 1)))
    assert 0 < frozen.sum() < 400
    np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(m, m_ref, rtol=0, atol=1e-13)
    differ = [n for n in FORM_FIELDS if not np.array_equal(getattr(form.integrating, n), getattr(form.frozen, n))]
    assert differ  # the branches differ, in the integrator's row and (PID) its command only
    for n in differ:
        rows = np.flatnonzero(np.any(getattr(form.integrating, n) != getattr(form.frozen, n), axis=1))
        assert set(rows) <= ({0} if n in FORM_FIELDS[:4] else {form.integrator}), n


def test_piecewise_form_refuses_other_controllers():
    assert piecewise_form(CONFIGS["lq-tracker"]().controller()) is None
    assert piecewise_form(CONFIGS["ff"]().controller()) is None  # no integrator: a linear form instead


@pytest.mark.parametrize("name", EXPORTABLE)
def test_float_commands_within_the_bound_at_every_sample(built, name):
    controller, form, module = built(name, "float")
    for label, (y, r_now, r_next) in _cases(name, form).items():
        u_py, memory = python_run(controller, y, r_now, r_next)
        module.reset()
        u_c, _ = module.run(y, r_now, r_next)
        if isinstance(form, PiecewiseForm):
            bound, _ = piecewise_float_bound(form, memory, y, r_now, r_next, u_py)
            assert np.all(bound[:100] < 1e-2), label  # informative over the first 100 samples at least
        else:
            bound = float_command_bound(form, memory, y, r_now, r_next, u_py)
        for horizon in (10, 100, len(y)):
            assert np.all(np.abs(u_c - u_py)[:horizon] <= bound[:horizon]), (label, horizon)
        assert np.max(np.abs(u_c - u_py)) > 0.0  # it is float: the test sees a difference


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("name", PIECEWISE)
@pytest.mark.parametrize("column", range(7))
def test_piecewise_nan_in_any_input_gives_what_python_gives(built, name, precision, column):
    """A NaN in one measurement or reference: the same NaN commands and NaN memory as Python, else equal."""
    controller, _, module = built(name, precision)
    y, r_now, r_next = random_inputs(3, steps=40)
    inputs = np.hstack([y, r_now, r_next])
    inputs[10, column] = np.nan
    if column in (3, 4):
        inputs[9, column + 2] = np.nan  # r_next of sample 9 is r_now of sample 10
    y, r_now, r_next = inputs[:, :3], inputs[:, 3:5], inputs[:, 5:]
    u_py, m_py = python_run(controller, y, r_now, r_next)
    module.reset()
    u_c, m_c = module.run(y, r_now, r_next)
    np.testing.assert_array_equal(np.isnan(u_c), np.isnan(u_py))
    np.testing.assert_array_equal(np.isnan(m_c), np.isnan(m_py))
    tolerance = DOUBLE_TOLERANCE if precision == "double" else 1e-5
    for got, want in ((u_c, u_py), (m_c, m_py)):
        finite = ~np.isnan(want)
        assert np.max(np.abs(got - want)[finite]) <= tolerance


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("name", ["lq-tracker", "mpc", "minimax"])
def test_nan_measurement_gives_what_python_gives(built, name, precision):
    controller, _, module = built(name, precision)
    y, r_now, r_next = random_inputs(3, steps=40)

    y[10, 1] = np.nan
    u_py, _ = python_run(controller, y, r_now, r_next)
    module.reset()
    u_c, _ = module.run(y, r_now, r_next)
    np.testing.assert_array_equal(np.isnan(u_c), np.isnan(u_py))
    assert np.isnan(u_py[10:]).all()
    finite = ~np.isnan(u_py)
    assert np.max(np.abs(u_c - u_py)[finite]) <= (DOUBLE_TOLERANCE if precision == "double" else 1e-5)


def test_nan_clamp_matches_numpy_clip():
    assert np.isnan(np.clip(np.nan, -1.0, 1.0))  # what the generated comparisons reproduce


def _steady_state(model, linear, reference):
    """Measurement ``y`` and controller memory of the design model's closed-loop steady state for ``reference``."""
    n, nc = model.n, linear.A.shape[0]
    C_p = np.eye(n)[:3]
    A_cl = np.block([[model.A + model.B @ linear.D_y @ C_p, model.B @ linear.C],
                     [(linear.B_y + linear.B_u @ linear.D_y) @ C_p, linear.A + linear.B_u @ linear.C]])
    D = linear.D_now + linear.D_next
    rhs = np.concatenate([model.B @ D @ reference, (linear.B_now + linear.B_next + linear.B_u @ D) @ reference])
    steady = np.linalg.solve(np.eye(n + nc) - A_cl, rhs)
    return C_p @ steady[:n], steady[n:]


@pytest.mark.parametrize("name", ["lq-tracker", "ff", "mpc", "hinf"])  # simple-lq's steady memory is zero here
def test_bumpless_start_at_a_trimmed_operating_point(built, name):
    """Engaged at the closed loop's steady state of a constant reference, the first command is the steady one."""
    controller, form, module = built(name, "double")
    model = CONFIGS[name]().model()
    reference = np.array([np.deg2rad(5.0), 0.02])
    y, memory = _steady_state(model, form, reference)
    D = form.D_now + form.D_next
    u_steady = form.C @ memory + form.D_y @ y + D @ reference
    assert np.all(np.abs(u_steady) < form.limits) and np.abs(memory).max() > 1e-4
    start = module.init(y, reference)
    np.testing.assert_allclose(start, memory, atol=1e-10)
    u_c, _ = module.run(y[None], reference[None], reference[None])
    np.testing.assert_allclose(u_c[0], u_steady, atol=1e-12)
    u_py, _ = python_run(controller, y[None], reference[None], reference[None], memory=memory)
    np.testing.assert_allclose(u_c[0], u_py[0], atol=1e-12)
    module.reset()
    u_zero, _ = module.run(y[None], reference[None], reference[None])
    assert np.abs(u_zero[0] - u_steady).max() > 1e-6  # without init the engagement bumps


@pytest.mark.parametrize("name", PIECEWISE)
def test_piecewise_bumpless_start_at_a_trimmed_operating_point(built, name):
    """The integrator from the design model's closed-loop steady state: the first command is the steady one."""
    controller, form, module = built(name, "double")
    linear = form.integrating
    model = CONFIGS[name]().model()
    reference = np.array([np.deg2rad(5.0), 0.0])
    assert linear.A.shape[0] == form.n_memory
    y, memory = _steady_state(model, linear, reference)
    D = linear.D_now + linear.D_next
    assert abs(y[2] - reference[0]) < 1e-12  # phi = phi_ref
    # the design model holds a bank angle without aileron trim: the PID's steady integrator is 0 there (and its
    # steady command too), the state-feedback integrators are not
    trivial = form.kind == "pid"
    assert trivial or abs(memory[form.integrator]) > 1e-6
    np.testing.assert_allclose(module.init(y, reference), memory, atol=1e-10)
    u_steady = linear.C @ memory + linear.D_y @ y + D @ reference
    assert np.all(np.abs(u_steady) < form.limits)
    u_c, _ = module.run(y[None], reference[None], reference[None])
    u_py, _ = python_run(controller, y[None], reference[None], reference[None], memory=memory)
    np.testing.assert_allclose(u_c[0], u_steady, atol=1e-12)
    np.testing.assert_allclose(u_c[0], u_py[0], atol=1e-12)
    module.reset()
    u_zero, _ = module.run(y[None], reference[None], reference[None])
    assert trivial or np.abs(u_zero[0] - u_steady).max() > 1e-6


CLOSED_LOOP_TOLERANCE = 1e-10
"""Largest difference of plant state and command [SI] between the loop closed on C (double) and on Python."""


@pytest.mark.parametrize("amplitude", [1.0, 2.5])
@pytest.mark.parametrize("name", ["lq-tracker", "minimax", "integral-ff", "pid"])
def test_closed_loop_on_the_thesis_plant_equals_python(built, name, amplitude):
    """The roll doublet of ``uavtrack compare`` on the "thesis" plant, once with the Python controller and once
    with the compiled step; at 2.5 times the doublet the commands saturate and the integrators freeze."""
    import dataclasses

    from uavtrack.models.ultrastick import truth_plant
    from uavtrack.sim import roll_doublet, simulate

    controller, form, module = built(name, "double")
    plant = truth_plant("thesis")
    base = roll_doublet(plant.dt)
    scenario = dataclasses.replace(base, reference=amplitude * base.reference)
    python = simulate(plant, controller, scenario)
    compiled = simulate(plant, CompiledController(module), scenario)
    assert python.status == compiled.status
    assert np.max(np.abs(python.x - compiled.x)) <= CLOSED_LOOP_TOLERANCE
    assert np.max(np.abs(python.u - compiled.u)) <= CLOSED_LOOP_TOLERANCE
    if amplitude > 1.0:
        assert python.saturated.any()
    if amplitude > 1.0 and isinstance(form, PiecewiseForm):
        reference = scenario.reference
        ahead = np.vstack([reference[1:], reference[-1:]])
        _, memory = python_run(controller, python.y, reference, ahead)
        frozen = frozen_samples(form, memory, python.y, reference, ahead)
        assert 0.0 < frozen.mean() < 1.0


@pytest.mark.parametrize("name", ["mpc", "hinf"])
def test_disturbance_variants_export_and_check(tmp_path, name):
    out = tmp_path / name
    result = export_controller(name, None, precision="double", prefix=None, out=out, variant="disturbance")
    assert result.comparison is not None and result.comparison["ok"]
    assert result.comparison["random"]["max_abs_diff"] <= DOUBLE_TOLERANCE
    meta = json.loads((out / "meta.json").read_text())
    assert meta["config"]["variant"] == "disturbance"
    nominal = CONFIGS[name]().controller().initial_memory(()).size
    assert f"N_MEMORY {nominal}" not in (out / f"{name}.h").read_text()  # the larger disturbance design
    assert check_export(out)["ok"]


def test_a_controller_without_a_unique_steady_state_starts_from_zero(built):
    _, form, module = built("minimax", "double")
    assert not bumpless_start(form).steady
    np.testing.assert_array_equal(module.init(np.array([0.1, 0.0, 0.2]), np.array([0.2, 0.0])), 0.0)


def test_demo_runs_under_address_and_undefined_sanitizers(tmp_path):
    folder = tmp_path / "out"
    export_controller("lq-tracker", None, precision="double", prefix="lqt", out=folder)
    executable = compile_module(folder, "lqt", tmp_path / "demo", extra=("-fsanitize=address,undefined", "-g"))
    completed = subprocess.run([str(executable)], capture_output=True, text=True, check=False, timeout=60)
    assert completed.returncode == 0, completed.stderr
    assert completed.stderr == ""
    values = dict(line.split(" ", 1) for line in completed.stdout.splitlines())
    assert abs(float(values["phi_end_deg"]) + 20.0) < 0.1  # the doublet ends at -20 deg
    controller = CONFIGS["lq-tracker"]().controller()
    y, _, _ = doublet_inputs(controller, CONFIGS["lq-tracker"]())
    assert float(values["phi_end_deg"]) == pytest.approx(np.rad2deg(y[-1, 2]), abs=0.05)


def test_generated_files_compile_strictly_and_format_numbers(tmp_path):
    export_controller("simple-lq", None, precision="float", prefix="slq", out=tmp_path)
    source = (tmp_path / "slq.c").read_text()
    assert "static const slq_real slq_A[5][5]" in source and "f," in source
    assert "malloc" not in source and "#include <math.h>" not in source
    subprocess.run([find_compiler(), *STRICT_FLAGS, "-c", str(tmp_path / "slq_demo.c"), "-o",
                    str(tmp_path / "demo.o")], check=True)


def test_cli_export_then_check(tmp_path):
    out = tmp_path / "mpc"
    result = runner.invoke(app, ["export", "mpc", "--precision", "float", "--out", str(out)])
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "meta.json").read_text())
    assert meta["command"] == "export mpc" and meta["config"]["precision"] == "float"
    assert "uavtrack robustness export" in (out / "README.md").read_text()
    checked = runner.invoke(app, ["export", "--check", str(out)])
    assert checked.exit_code == 0, checked.output
    assert "roll_doublet: max |u_C - u_Python|" in checked.output
    again = runner.invoke(app, ["export", "mpc", "--out", str(out)])  # an export folder may be written again
    assert again.exit_code == 0, again.output


def test_cli_exports_a_piecewise_controller(tmp_path):
    out = tmp_path / "pid"
    result = runner.invoke(app, ["export", "pid", "--precision", "float", "--out", str(out)])
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "meta.json").read_text())
    assert meta["config"]["form"] == "piecewise" and meta["config"]["comparison"]["ok"]
    assert 0.0 < meta["config"]["comparison"]["random"]["frozen_fraction"] < 1.0
    source = (out / "pid.c").read_text()
    assert "if (frozen)" in source and "static const pid_real pid_cap[2]" in source
    assert runner.invoke(app, ["export", "--check", str(out)]).exit_code == 0


def test_check_exits_1_on_a_mismatch(tmp_path):
    out = tmp_path / "ff"
    assert runner.invoke(app, ["export", "ff", "--out", str(out)]).exit_code == 0
    source = (out / "ff.c").read_text()
    line = next(row for row in source.splitlines() if row.startswith("    {") and "ff_C" not in row)
    (out / "ff.c").write_text(source.replace(line, line.replace("{", "{1e-3 + ", 1), 1))
    result = runner.invoke(app, ["export", "--check", str(out)])
    assert result.exit_code == 1, result.output
    assert "MISMATCH" in result.output


@pytest.mark.parametrize(("args", "message"), [
    (["export", "nope", "--out", "{tmp}/a"], "controller must be one of"),
    (["export", "ff", "--variant", "disturbance", "--out", "{tmp}/a"], "two saturations in series"),
    (["export", "pid", "--variant", "disturbance", "--out", "{tmp}/a"], "pid (disturbance) has no linear"),
    (["export", "ff", "--variant", "gusty", "--out", "{tmp}/a"], "--variant must be one of nominal, disturbance"),
    (["export", "--check", "{tmp}/other", "--variant", "disturbance"], "--check DIR takes no CONTROLLER"),
    (["export", "ff", "--prefix", "2fast", "--out", "{tmp}/a"], "--prefix must be a C identifier"),
    (["export", "ff", "--prefix", "static", "--out", "{tmp}/a"], "--prefix must not be a C keyword"),
    (["export", "ff", "--config", "{tmp}/bad.toml", "--out", "{tmp}/a"], "config file"),
    (["export", "ff", "--out", "{tmp}/other"], "exists and is not an export folder"),
    (["export", "ff"], "--out DIR is required"),
    (["export", "--check", "{tmp}/other"], "no meta.json there"),
])
def test_bad_input_is_one_typed_line_and_exit_2(tmp_path, args, message):
    (tmp_path / "bad.toml").write_text("poles = 'many'\n")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    result = runner.invoke(app, [a.replace("{tmp}", str(tmp_path)) for a in args])
    assert result.exit_code == 2, result.output
    assert message in result.output and result.output.startswith("error:")
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "a").exists()  # nothing written before the arguments are checked
