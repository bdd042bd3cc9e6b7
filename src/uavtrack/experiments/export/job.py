"""What ``uavtrack export`` does: design, linear form, the C files, ``meta.json``; and the comparison with Python.

The comparison (run by ``uavtrack export --check DIR`` and by the tests) feeds the compiled module and the Python
controller the same inputs, sample by sample, from the same memory: the roll doublet flown by the Python
controller on the design model, then 2,000 samples of seeded random measurements and references that drive the
commands into their limits now and then. Double precision must agree to :data:`DOUBLE_TOLERANCE`; single
precision to the bound of :mod:`uavtrack.export.float_bound`, sample by sample.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ... import __version__
from ..._files import atomic_write_text, prepare_output_dir
from ..._types import FloatArray
from ...design.controller import Controller
from ...errors import InvalidValueError, OutputPathError
from ...export.c_code import CModule, DemoPlant, Precision, Signal, c_module, check_prefix
from ...export.float_bound import float_command_bound, piecewise_float_bound
from ...export.piecewise import PiecewiseForm, piecewise_form
from ...export.steady import BumplessStart, bumpless_start, piecewise_start
from ...sim.linear.scenario import roll_doublet
from ...sim.robust.linear_form import LinearForm, linear_form
from ..config import MEASURED_STATES, ControllerConfig, config_class, load_config, model_label, model_record, on_model
from ..outputs import git_revision, write_meta
from ..registry import disturbance_exportable, piecewise_ids
from .compiled import CompiledModule, compile_module

__all__ = ["DOUBLE_TOLERANCE", "MEASURED", "PIECEWISE", "RANDOM_STEPS", "VARIANTS", "ExportResult", "check_export",
           "compare_with_python", "export_controller", "export_form", "python_run"]

DOUBLE_TOLERANCE = 1e-12
"""Largest command difference [rad] allowed between the double C module and Python."""
RANDOM_STEPS = 2000
"""Samples of the random comparison."""
MEASURED = (Signal("p", "rad/s", "roll rate"), Signal("r", "rad/s", "yaw rate"), Signal("phi", "rad", "roll angle"))
"""The measurement ``y`` of every lateral controller (design-model states 0, 1, 2)."""
REFERENCE = (Signal("phi_ref", "rad", "roll-angle reference"),
             Signal("r_bar_ref", "rad/s", "reference of the washed-out yaw rate (0 in a coordinated turn)"))
"""The reference ``r``."""
COMMANDS = (Signal("delta_a", "rad", "aileron command"), Signal("delta_r", "rad", "rudder command"))
"""The commands ``u``."""
PIECEWISE = frozenset(piecewise_ids())
"""Controllers whose anti-windup freezes an integrator: exported as a piecewise-linear form (from the registry)."""
VARIANTS = ("nominal", "disturbance")
"""``--variant``: the nominal controller or the variant of the disturbance runs (``disturbance_controller``)."""
Form = LinearForm | PiecewiseForm
COMMAND = "export"
"""The ``command`` field of the ``meta.json`` of an export folder."""


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote and how it compared: ``files``, ``comparison`` (None without a compiler)."""

    files: tuple[Path, ...]
    steady_start: bool
    comparison: dict[str, Any] | None


def export_form(name: str, controller: Controller, variant: str = "nominal") -> Form:
    """The linear form of ``controller``, else its piecewise form; a typed error when it has neither."""
    form: Form | None = linear_form(controller, n_measured=len(MEASURED))
    if form is None:
        form = piecewise_form(controller)
    if form is None:
        if variant == "disturbance" and hasattr(controller, "udeb"):
            why = ("its UDEB cancellation clamps the base controller's command and then clamps it again after "
                   "subtracting the estimate: two saturations in series, not one")
        else:
            why = "its steps are neither linear apart from the command saturation nor piecewise linear"
        raise InvalidValueError(f"{name} ({variant}) has no linear or piecewise-linear form ({why}), so it cannot "
                                "be exported; --variant disturbance exports for: "
                                f"{', '.join(DISTURBANCE_EXPORTABLE)}")
    return form


DISTURBANCE_EXPORTABLE = disturbance_exportable()
"""The controllers whose disturbance variant has a linear form (the UDEB variants do not; from the registry)."""


def _controller(settings: ControllerConfig, variant: str) -> Controller:
    if variant not in VARIANTS:
        raise InvalidValueError(f"--variant must be one of {', '.join(VARIANTS)}; got {variant!r}")
    return settings.disturbance_controller() if variant == "disturbance" else settings.controller()


def memory_size(form: Form) -> int:
    """``n_c`` of a linear or piecewise form."""
    return form.n_memory if isinstance(form, PiecewiseForm) else int(form.A.shape[0])


def _linear_part(form: Form) -> LinearForm:
    return form.integrating if isinstance(form, PiecewiseForm) else form


def export_start(form: Form, settings: ControllerConfig) -> BumplessStart:
    """The bumpless start: the own steady state of a linear form; for a piecewise form the integrator of the
    design model's closed-loop steady state (:func:`uavtrack.export.steady.piecewise_start`)."""
    if isinstance(form, PiecewiseForm):
        model = settings.model()
        return piecewise_start(form, model.A, model.B, MEASURED_STATES)
    return bumpless_start(form)


def _check_out(out: Path) -> None:
    if not out.is_dir() or not any(out.iterdir()):
        return
    meta = out / "meta.json"
    try:
        command = json.loads(meta.read_text()).get("command", "")
    except (OSError, ValueError, AttributeError):
        command = ""
    if not str(command).startswith(f"{COMMAND} "):
        raise OutputPathError(f"--out {out}: exists and is not an export folder (no meta.json of uavtrack export); "
                              "give a new or empty folder")


def _model_sentence(settings: ControllerConfig) -> str:
    """The README's sentence on a model that is not the default (empty for the default)."""
    record = settings.model_record()
    if record is None:
        return ""
    return f" Aircraft model {record['name']} from `{record['source']}` (sha256 `{record['sha256']}`)."


def _readme(name: str, settings: ControllerConfig, module: CModule, precision: str, steady_reason: str) -> str:
    P = module.prefix
    revision = git_revision()
    rows = "".join(f"| `{label}[{i}]` | `{s.name}` | {s.unit} | {s.description} |\n"
                   for label, signals in (("y", MEASURED), ("r_now, r_next", REFERENCE), ("u_out", COMMANDS))
                   for i, s in enumerate(signals))
    return (
        f"# `{P}`: the {name} controller in C99\n\n"
        f"Exported by `uavtrack export {name}` (uavtrack {__version__}"
        f"{f', git revision {revision}' if revision else ''}) from the {model_label(settings)} design model; the "
        f"configuration is in `meta.json`.{_model_sentence(settings)} Files: `{P}.h` (API, sizes, signal names), "
        f"`{P}.c` (the controller), "
        f"`{P}_demo.c` (the roll doublet on the discrete design model).\n\n"
        f"Numbers are `{precision}`. Sample time {settings.dt:g} s: call `{P}_step` once per sample with the "
        "reference of this sample (`r_now`) and of the next one (`r_next`).\n\n"
        "| argument | signal | unit | meaning |\n| --- | --- | --- | --- |\n" + rows + "\n"
        "Signs: feedback `u = u_ff - K x`; `delta_a > 0` gives `p > 0`, `delta_r > 0` the uavtrack sign of the "
        f"rudder. Commands are clamped to `{P}_limit` "
        f"({', '.join(f'{np.rad2deg(v):g} deg' for v in settings.input_limits())}).\n\n"
        f"`{P}_init(&memory, y, r_now)`: {steady_reason}.\n\n"
        "Build and run the demonstration:\n\n"
        f"    cc -std=c99 -Wall -Wextra -pedantic -O2 {P}_demo.c {P}.c -o {P}_demo && ./{P}_demo\n\n"
        "The C code is the Python controller's linear (or piecewise-linear) form, nothing more: it checks no "
        "input, validates nothing "
        "beyond what the Python design does, and a NaN measurement gives NaN commands as in Python. "
        f"`uavtrack export --check DIR` recompiles it and compares it with the Python design again.\n\n"
        "Not to be confused with `uavtrack robustness export`, which writes a robustness campaign's per-corner "
        "results as a CSV table; this command writes code.\n")


def export_controller(name: str, config: Path | None, *, precision: Precision, prefix: str | None, out: Path,
                      variant: str = "nominal", model: str | Path | None = None) -> ExportResult:
    """Design ``name``, write its C module into ``out`` and, when a compiler is found, compare it with Python.

    Every argument is checked before any work or any file: the controller id, the configuration, the variant,
    the prefix (default: the id with ``_`` for ``-``) and ``out`` (new, empty or an earlier export folder).
    ``model`` (a packaged name or a model file) replaces the configuration's model; a model that is not the
    default is named in the README and recorded (name, source, sha256) in ``meta.json``.
    """
    settings = on_model(load_config(name, config), model)
    if precision not in ("double", "float"):
        raise InvalidValueError(f"--precision must be double or float; got {precision!r}")
    if variant not in VARIANTS:
        raise InvalidValueError(f"--variant must be one of {', '.join(VARIANTS)}; got {variant!r}")
    chosen = check_prefix(prefix if prefix is not None else name.replace("-", "_"))
    _check_out(out)
    controller = _controller(settings, variant)
    form = export_form(name, controller, variant)
    prepare_output_dir(out)
    start = export_start(form, settings)
    system = settings.model()
    scenario = roll_doublet(dt=settings.dt)
    provenance = [f"controller {name}{' (disturbance variant)' if variant == 'disturbance' else ''} "
                  f"({model_label(settings)} design model, dt = {settings.dt:g} s), "
                  f"uavtrack {__version__}", "configuration: meta.json of the export folder"]
    module = c_module(form, start, prefix=chosen, precision=precision, dt=settings.dt, measured=MEASURED,
                      reference=REFERENCE, commands=COMMANDS, provenance=provenance,
                      plant=DemoPlant(system.A, system.B, MEASURED_STATES), demo_reference=scenario.reference)
    files = [atomic_write_text(out / file, text) for file, text in module.files().items()]
    files.append(atomic_write_text(out / "README.md", _readme(name, settings, module, precision, start.reason)))
    comparison = None
    from .compiled import find_compiler

    if find_compiler() is not None:
        comparison = _compare_folder(out, chosen, precision, controller, form, settings)
    recorded: dict[str, Any] = {
        "controller": name, "controller_config": settings.to_json(), "precision": precision, "prefix": chosen,
        "variant": variant, "form": "piecewise" if isinstance(form, PiecewiseForm) else "linear",
        "steady_start": start.steady, "comparison": comparison}
    record = settings.model_record()
    if record is not None:
        recorded["model"] = record
    files.append(write_meta(out, f"{COMMAND} {name}", recorded))
    return ExportResult(files=tuple(files), steady_start=start.steady, comparison=comparison)


def _compare_folder(folder: Path, prefix: str, precision: str, controller: Controller, form: Form,
                    settings: ControllerConfig) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="uavtrack-export-") as scratch:
        library = compile_module(folder, prefix, Path(scratch) / f"lib{prefix}.so")
        module = CompiledModule(library, prefix, precision=precision, n_memory=memory_size(form),
                                n_measured=len(MEASURED), n_reference=len(REFERENCE), n_command=len(COMMANDS))
        return compare_with_python(module, controller, form, precision=precision, settings=settings)


def python_run(controller: Controller, y: FloatArray, r_now: FloatArray, r_next: FloatArray,
               memory: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
    """The Python controller over ``T`` samples (one system): commands ``(T, m)`` and the memory before each
    sample ``(T, n_c)``."""
    state = controller.initial_memory((1,)) if memory is None else np.asarray(memory, dtype=float)[None].copy()
    commands, memories = [], []
    for k in range(y.shape[0]):
        memories.append(state[0])
        u, state = controller.step(state, y[k][None], r_now[k], r_next[k])
        commands.append(u[0])
    return np.array(commands), np.array(memories)


def doublet_inputs(controller: Controller, settings: ControllerConfig) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(y, r_now, r_next)`` of the roll doublet flown by the Python controller on the design model."""
    model = settings.model()
    reference = roll_doublet(dt=settings.dt).reference
    r_next = np.vstack([reference[1:], reference[-1:]])
    x = np.zeros(model.n)
    memory = controller.initial_memory((1,))
    ys = []
    for k in range(reference.shape[0]):
        y = x[list(MEASURED_STATES)]
        ys.append(y)
        u, memory = controller.step(memory, y[None], reference[k], r_next[k])
        x = model.A @ x + model.B @ u[0]
    return np.array(ys), reference, r_next


RANDOM_SCALE = np.array([1.0, 0.5, 0.6])
"""Standard deviations of the random ``p, r, phi`` before :func:`saturating_scale`."""


def saturating_scale(form: Form) -> float:
    """A factor on :data:`RANDOM_SCALE` at which the measurement alone drives a command to its limit now and then
    (its typical demand is 0.6 of the limit, at least the factor 1)."""
    form = _linear_part(form)
    typical = np.sqrt(((form.D_y * RANDOM_SCALE) ** 2).sum(axis=1))
    return float(max(1.0, 0.6 * np.min(form.limits / np.maximum(typical, 1e-12))))


def random_inputs(seed: int, steps: int = RANDOM_STEPS, scale: float = 1.0) -> tuple[FloatArray, FloatArray,
                                                                                        FloatArray]:
    """Seeded measurements and references ``(y, r_now, r_next)``; ``scale`` multiplies the measurements."""
    rng = np.random.default_rng(seed)
    y = scale * rng.normal(scale=RANDOM_SCALE, size=(steps, len(MEASURED)))
    holds = rng.integers(10, 60, size=steps)
    levels = rng.uniform(-0.8, 0.8, size=(steps, len(REFERENCE)))
    reference = np.empty((steps + 1, len(REFERENCE)))
    k = j = 0
    while k <= steps:
        reference[k:k + holds[j]] = levels[j]
        k, j = k + holds[j], j + 1
    return y, reference[:-1], reference[1:]


def frozen_samples(form: Form, memory: FloatArray, y: FloatArray, r_now: FloatArray, r_next: FloatArray
                   ) -> FloatArray:
    """Per sample, whether the Python run froze the integrator (all False for a linear form)."""
    if not isinstance(form, PiecewiseForm):
        return np.zeros(y.shape[0], dtype=bool)
    return np.asarray(form.tests.frozen(form.test_values(memory, y, r_now, r_next)))


def compare_with_python(module: CompiledModule, controller: Controller, form: Form, *, precision: str,
                        settings: ControllerConfig | None = None, seed: int = 0) -> dict[str, Any]:
    """Largest command differences between ``module`` and ``controller`` on the doublet and on random inputs.

    Returns ``{"roll_doublet": {...}, "random": {...}, "ok": bool}``; each case gives ``max_abs_diff`` [rad],
    the saturated fraction of the samples, for a piecewise form the fraction of frozen samples and, for float,
    the largest ratio of difference to bound (and the samples where the branch was ambiguous).
    """
    settings = settings if settings is not None else config_class(controller.name)()
    cases = {"roll_doublet": doublet_inputs(controller, settings),
             "random": random_inputs(seed, scale=saturating_scale(form))}
    report: dict[str, Any] = {"precision": precision}
    ok = True
    for label, (y, r_now, r_next) in cases.items():
        u_py, memory = python_run(controller, y, r_now, r_next)
        module.reset()
        u_c, _ = module.run(y, r_now, r_next)
        diff = np.abs(u_c - u_py)
        case: dict[str, Any] = {"max_abs_diff": float(np.max(diff)),
                                "saturated_fraction": float(np.mean(np.any(np.abs(u_py) >= form.limits, axis=1)))}
        if isinstance(form, PiecewiseForm):
            case["frozen_fraction"] = float(np.mean(frozen_samples(form, memory, y, r_now, r_next)))
        if precision == "double":
            case["passed"] = bool(np.all(diff <= DOUBLE_TOLERANCE))
        else:
            if isinstance(form, PiecewiseForm):
                bound, case["ambiguous_samples"] = piecewise_float_bound(form, memory, y, r_now, r_next, u_py)
            else:
                bound = float_command_bound(form, memory, y, r_now, r_next, u_py)
            case["max_bound"] = float(np.max(bound))
            ratio = np.divide(diff, bound, out=np.zeros_like(diff), where=bound > 0)
            case["max_diff_over_bound"] = float(np.max(ratio))
            case["passed"] = bool(np.all(diff <= bound))
        ok = ok and case["passed"]
        report[label] = case
    report["ok"] = ok
    return report


def check_export(folder: Path) -> dict[str, Any]:
    """Recompile ``folder`` and compare it again with the Python design of the configuration in its ``meta.json``."""
    meta_path = Path(folder) / "meta.json"
    try:
        meta = json.loads(meta_path.read_text())
        recorded = meta["config"]
        name, prefix, precision = recorded["controller"], recorded["prefix"], recorded["precision"]
        config_json = recorded["controller_config"]
        variant = str(recorded.get("variant", "nominal"))
    except FileNotFoundError as exc:
        raise InvalidValueError(f"--check {folder}: no meta.json there (not an export folder)") from exc
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InvalidValueError(f"--check {folder}: meta.json is not that of uavtrack export ({exc})") from exc
    if not str(meta.get("command", "")).startswith(f"{COMMAND} "):
        raise InvalidValueError(f"--check {folder}: meta.json is that of {meta.get('command')!r}, not of export")
    try:
        settings = config_class(name).model_validate(config_json)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors())
        raise InvalidValueError(f"--check {folder}: the recorded configuration cannot be rebuilt: {problems}") from exc
    expected = recorded.get("model")
    if expected is not None and model_record(settings.parameters) != expected:
        raise InvalidValueError(f"--check {folder}: the recorded model {expected.get('source')} has changed since "
                                f"the export (sha256 {expected.get('sha256')})")
    check_prefix(prefix)
    controller = _controller(settings, variant)
    form = export_form(name, controller, variant)
    with tempfile.TemporaryDirectory(prefix="uavtrack-check-") as scratch:
        library = compile_module(Path(folder), prefix, Path(scratch) / f"lib{prefix}.so")
        module = CompiledModule(library, prefix, precision=precision, n_memory=memory_size(form),
                                n_measured=len(MEASURED), n_reference=len(REFERENCE), n_command=len(COMMANDS))
        report = compare_with_python(module, controller, form, precision=precision, settings=settings)
    report["controller"] = name
    return report
