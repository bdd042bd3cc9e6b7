"""The text of a C99 module that runs a controller's linear form (docs/theory/c-export.md).

:func:`c_module` returns the header ``NAME.h``, the source ``NAME.c`` and a demonstration program
``NAME_demo.c`` as strings. The module holds every matrix as a ``static const`` array, runs fixed-size loops,
allocates nothing and calls no library function: the command is clamped by two comparisons, which leave a NaN
demand NaN, as ``numpy.clip`` does.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._types import FloatArray
from ..errors import DimensionError, InvalidValueError
from ..sim.robust.linear_form import LinearForm
from .piecewise import FORM_FIELDS, TEST_FIELDS, PiecewiseForm
from .steady import BumplessStart

__all__ = ["C_KEYWORDS", "CModule", "DemoPlant", "Precision", "Signal", "c_literal", "c_module", "check_prefix"]

Precision = Literal["double", "float"]
"""The C floating type of the generated module."""

C_KEYWORDS = frozenset((
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum", "extern",
    "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return", "short", "signed",
    "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void", "volatile", "while", "_Bool",
    "_Complex", "_Imaginary"
))
"""Reserved words of C99."""

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class Signal:
    """A named signal of the interface: ``name``, ``unit`` and a short description."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True, eq=False)
class DemoPlant:
    """The discrete plant the demonstration flies: ``x+ = A x + B u``, ``y = x[measured]``."""

    A: FloatArray
    B: FloatArray
    measured: tuple[int, ...]


@dataclass(frozen=True)
class CModule:
    """The generated files by name (``NAME.h``, ``NAME.c``, ``NAME_demo.c``)."""

    prefix: str
    header: str
    source: str
    demo: str

    def files(self) -> dict[str, str]:
        """File name -> text."""
        return {f"{self.prefix}.h": self.header, f"{self.prefix}.c": self.source,
                f"{self.prefix}_demo.c": self.demo}


def check_prefix(prefix: str) -> str:
    """``prefix`` when it is a C identifier that is no C keyword and not reserved (``_X``, ``__``).

    Examples
    --------
    >>> check_prefix("lq_tracker")
    'lq_tracker'
    >>> check_prefix("lq-tracker")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: --prefix must be a C identifier ...; got 'lq-tracker'
    """
    if not _IDENTIFIER.fullmatch(prefix):
        raise InvalidValueError(f"--prefix must be a C identifier (letters, digits, _; no digit first); got {prefix!r}")
    if prefix in C_KEYWORDS or prefix.startswith("__") or re.match(r"_[A-Z]", prefix):
        raise InvalidValueError(f"--prefix must not be a C keyword or a reserved name (__x, _X); got {prefix!r}")
    return prefix


def c_literal(value: float, precision: Precision) -> str:
    """A C literal of ``value``: ``%.17g`` for double; the nearest float, ``%.9g`` and ``f`` for float.

    Both round-trip exactly; a literal always has a point or an exponent, so that ``f`` may follow.

    Examples
    --------
    >>> c_literal(0.1, "double"), c_literal(0.1, "float"), c_literal(2.0, "float"), c_literal(-1e-20, "double")
    ('0.10000000000000001', '0.100000001f', '2.0f', '-9.9999999999999995e-21')
    """
    number = float(value)
    if not np.isfinite(number):
        raise InvalidValueError(f"a matrix entry of the controller is not finite ({number!r}); nothing to export")
    text = f"{number:.17g}" if precision == "double" else f"{float(np.float32(number)):.9g}"
    if not any(c in text for c in ".e"):
        text += ".0"
    return text + ("f" if precision == "float" else "")


def _array(name: str, matrix: FloatArray, precision: Precision, ctype: str) -> str:
    rows = np.atleast_2d(np.asarray(matrix, dtype=float))
    if rows.size == 0:
        raise DimensionError(f"{name} is empty ({rows.shape}); the export needs at least one memory state")
    body = ",\n".join("    {" + ", ".join(c_literal(v, precision) for v in row) + "}" for row in rows)
    return f"static const {ctype} {name}[{rows.shape[0]}][{rows.shape[1]}] = {{\n{body}\n}};\n"


def _vector(name: str, vector: FloatArray, precision: Precision, ctype: str, *, static: bool = True) -> str:
    values = ", ".join(c_literal(v, precision) for v in np.ravel(vector))
    return f"{'static ' if static else ''}const {ctype} {name}[{np.size(vector)}] = {{{values}}};\n"


def _signal_lines(label: str, signals: Sequence[Signal]) -> str:
    return "".join(f" *   {label}[{i}] {s.name} [{s.unit}]: {s.description}\n" for i, s in enumerate(signals))


def _dot(target: str | None, terms: Sequence[tuple[str, str, str]], indent: str) -> str:
    """``s = sum over terms (matrix, vector, size) of matrix[i][j] * vector[j]`` in fixed loops, then
    ``target = s`` (none for ``None``)."""
    lines = [f"{indent}s = 0;\n"]
    for matrix, vector, size in terms:
        lines.append(f"{indent}for (j = 0; j < {size}; ++j) s += {matrix}[i][j] * {vector}[j];\n")
    if target is not None:
        lines.append(f"{indent}{target} = s;\n")
    return "".join(lines)


def _touched(target: str, terms: Sequence[tuple[str, FloatArray, str]], row: int, indent: str) -> str:
    """``target = sum of matrix[row][j] * vector[j]`` over the touched ``j`` of each term (mask, name, vector),
    unrolled; the sum starts at 0 and adds the products in order, as the loops of the linear form do."""
    lines = [f"{indent}s = 0;\n"]
    for matrix, mask, vector in terms:
        lines.extend(f"{indent}s += {matrix}[{row}][{j}] * {vector}[{j}];\n" for j in np.flatnonzero(mask[row]))
    lines.append(f"{indent}{target} = s;\n")
    return "".join(lines)


def _branch_code(P: str, tag: str, touch: dict[str, FloatArray], nu: int, nc: int, indent: str) -> str:
    """The command (demand, clamp) and the memory update of one branch of a piecewise form."""
    names = dict(zip(FORM_FIELDS, ("memory->m", "y", "r_now", "r_next", "memory->m", "y", "r_now", "r_next", "u"),
                     strict=True))
    command = [(f"{P}_{tag}_{n}", touch[n], names[n]) for n in FORM_FIELDS[:4]]
    update = [(f"{P}_{tag}_{n}", touch[n], names[n]) for n in FORM_FIELDS[4:]]
    code = []
    for i in range(nu):
        code.append(_touched("d", command, i, indent))
        code.append(f"{indent}if (d < -{P}_limit[{i}]) d = -{P}_limit[{i}];\n"
                    f"{indent}if (d > {P}_limit[{i}]) d = {P}_limit[{i}];\n{indent}u[{i}] = d;\n")
    code.extend(_touched(f"next[{i}]", update, i, indent) for i in range(nc))
    return "".join(code)


def _piecewise_step(form: PiecewiseForm, P: str, up: str, real: str, precision: Precision) -> tuple[str, str]:
    """The arrays and ``NAME_step`` of a piecewise form: the test, then the frozen or the integrating branch."""
    nc, nu, nt = form.n_memory, form.limits.size, form.tests.caps.size
    # only the arrays the step reads (an unused static const array is an error under -Wall -Werror)
    arrays = "".join(_array(f"{P}_{tag}_{name}", getattr(branch, name), precision, real)
                     for tag, branch, touch in (("int", form.integrating, form.touch_integrating),
                                                ("frz", form.frozen, form.touch_frozen))
                     for name in FORM_FIELDS if np.any(touch[name]))
    arrays += "".join(_array(f"{P}_{name}", getattr(form.tests, name), precision, real) for name in TEST_FIELDS
                      if np.any(form.tests.touch[name]))
    arrays += _vector(f"{P}_cap", form.tests.caps, precision, real)
    tests = [(f"{P}_{n}", form.tests.touch[n], v) for n, v in zip(TEST_FIELDS, ("memory->m", "y", "r_now", "r_next"),
                                                                  strict=True)]
    if form.tests.nan_freezes:
        rule = ("    /* frozen unless every test value lies in [-cap, cap] (a NaN freezes) */\n",
                "!(s >= -{cap} && s <= {cap})")
    else:
        rule = ("    /* frozen when a test value is beyond its cap (a NaN does not freeze: |z| > cap is false) */\n",
                "s > {cap} || s < -{cap}")
    test_code = rule[0] + "".join(
        _touched("z", tests, j, "    ").replace("    z = s;\n", "") +
        f"    if ({rule[1].format(cap=f'{P}_cap[{j}]')}) frozen = 1;\n" for j in range(nt))
    reads_next = any(np.any(t["D_next"]) or np.any(t["B_next"]) for t in (form.touch_integrating, form.touch_frozen))
    unused = "" if reads_next or np.any(form.tests.touch["H_next"]) else "    (void)r_next; /* not read */\n"
    step = (
        f"void {P}_step({P}_memory *memory, const {real} y[{up}_N_MEASURED], const {real} r_now[{up}_N_REFERENCE],\n"
        f"    const {real} r_next[{up}_N_REFERENCE], {real} u_out[{up}_N_COMMAND])\n"
        f"{{\n    {real} u[{up}_N_COMMAND];\n    {real} next[{up}_N_MEMORY];\n    {real} s, d;\n"
        "    int i, frozen = 0;\n"
        + unused + test_code +
        "    if (frozen) {\n        /* the integrator holds its value */\n"
        + _branch_code(P, "frz", form.touch_frozen, nu, nc, "        ") +
        "    } else {\n        /* the integrator integrates */\n"
        + _branch_code(P, "int", form.touch_integrating, nu, nc, "        ") +
        "    }\n"
        f"    for (i = 0; i < {up}_N_MEMORY; ++i) memory->m[i] = next[i];\n"
        f"    for (i = 0; i < {up}_N_COMMAND; ++i) u_out[i] = u[i];\n}}\n")
    return arrays, step


def c_module(form: LinearForm | PiecewiseForm, start: BumplessStart, *, prefix: str, precision: Precision,
             dt: float,
             measured: Sequence[Signal], reference: Sequence[Signal], commands: Sequence[Signal],
             provenance: Sequence[str], plant: DemoPlant, demo_reference: FloatArray) -> CModule:
    """The C99 files of ``form`` (module docstring; the API in docs/theory/c-export.md).

    Parameters
    ----------
    form : LinearForm or PiecewiseForm
        The controller: ``u = sat(C m + D_y y + D_now r + D_next r')``, ``m' = A m + B_y y + B_now r +
        B_next r' + B_u u``; or two such branches and the switching test of a conditional-integration
        anti-windup (:mod:`uavtrack.export.piecewise`).
    start : BumplessStart
        What ``NAME_init`` sets the memory to.
    prefix : str
        The C name of the module and the prefix of every symbol (a C identifier).
    precision : {"double", "float"}
        The C type of every number.
    dt : float
        Sample time [s] (a constant of the header).
    measured, reference, commands : sequence of Signal
        The signals of ``y``, ``r`` and ``u`` in order (comments of the header).
    provenance : sequence of str
        Lines for the header comment (controller, configuration, version).
    plant : DemoPlant
        The plant the demonstration program closes the loop on.
    demo_reference : array (T, 2)
        The reference the demonstration flies (sample ``k`` sees rows ``k`` and ``k + 1``).

    Returns
    -------
    CModule
        The three files as text.

    Examples
    --------
    >>> from uavtrack.experiments.config import CONFIGS
    >>> from uavtrack.sim.robust.linear_form import linear_form
    >>> from uavtrack.export.steady import bumpless_start
    >>> form = linear_form(CONFIGS["simple-lq"]().controller(), n_measured=3)
    >>> sig = [Signal("a", "rad", "a")]
    >>> module = c_module(form, bumpless_start(form), prefix="slq", precision="float", dt=0.04, measured=sig * 3,
    ...                   reference=sig * 2, commands=sig * 2, provenance=["demo"],
    ...                   plant=DemoPlant(np.eye(3), np.zeros((3, 2)), (0, 1, 2)), demo_reference=np.zeros((3, 2)))
    >>> sorted(module.files())
    ['slq.c', 'slq.h', 'slq_demo.c']
    >>> "typedef float slq_real;" in module.header, "static const slq_real slq_A[5][5]" in module.source
    (True, True)
    """
    check_prefix(prefix)
    if precision not in ("double", "float"):
        raise InvalidValueError(f"--precision must be double or float; got {precision!r}")
    piecewise = form if isinstance(form, PiecewiseForm) else None
    linear = form.integrating if isinstance(form, PiecewiseForm) else form
    nc, p, nu = linear.A.shape[0], linear.D_y.shape[1], linear.limits.size
    nr = linear.D_now.shape[1]
    if (len(measured), len(reference), len(commands)) != (p, nr, nu):
        raise DimensionError(f"signals must name {p} measurements, {nr} references and {nu} commands; got "
                             f"{len(measured)}, {len(reference)} and {len(commands)}")
    P = prefix
    up = prefix.upper()
    real = f"{P}_real"
    comment = "".join(f" * {line}\n" for line in provenance)
    if piecewise is not None:
        init_rule = (f"m = M_y y + M_r r_now: the integrator m[{piecewise.integrator}] at its value in\n"
                     " *   the closed-loop steady state of the design model at r_now, the other states at the\n"
                     " *   controller's own steady state with the integrator held (docs: c-export, bumpless start);"
                     if start.steady else "zero: the design model's closed loop has no unique steady state;")
        law = (" * The integrator is frozen in a sample whose switching test fails (conditional integration):\n"
               " * the step evaluates the test, then the frozen or the integrating branch.\n")
    else:
        init_rule = ("the steady state of the operating point (y, r_now): m = M_y y + M_r r_now solves\n"
                     " *   m = A m + B_y y + (B_now + B_next) r + B_u u with u the unsaturated command;"
                     if start.steady else
                     "zero: this controller has no unique steady state (I - A - B_u C is singular);")
        law = ""
    header = (
        f"/* {P}.h: C99 module of a controller exported by uavtrack.\n{comment} *\n"
        f" * Signals, in order (SI units, radians):\n"
        f"{_signal_lines('y', measured)}{_signal_lines('r', reference)}{_signal_lines('u', commands)}"
        f" * Signs: u = u_ff - K x feedback; delta_a > 0 gives p > 0.\n"
        f" * Call {P}_step once per sample ({dt:g} s) with the reference of this sample (r_now) and of the\n"
        f" * next one (r_next). {P}_init sets the memory to {init_rule}\n"
        f" * the first command is then the steady command (bumpless engagement).\n"
        f"{law} * No heap, no library calls; a NaN input gives NaN commands, as in Python.\n */\n"
        f"#ifndef {up}_H\n#define {up}_H\n\n"
        f"#define {up}_N_MEMORY {nc}\n#define {up}_N_MEASURED {p}\n#define {up}_N_REFERENCE {nr}\n"
        f"#define {up}_N_COMMAND {nu}\n#define {up}_SAMPLE_TIME {dt!r}\n"
        f"#define {up}_INIT_STEADY {1 if start.steady else 0}\n\n"
        f"typedef {precision} {real};\n\n"
        f"/* The controller's memory (internal model states, integrators, estimates, stored commands). */\n"
        f"typedef struct {{\n    {real} m[{up}_N_MEMORY];\n}} {P}_memory;\n\n"
        f"/* Command limits [rad]: |u[i]| <= {P}_limit[i]. */\n"
        f"extern const {real} {P}_limit[{up}_N_COMMAND];\n\n"
        f"void {P}_init({P}_memory *memory, const {real} y[{up}_N_MEASURED], const {real} r_now[{up}_N_REFERENCE]);\n"
        f"void {P}_step({P}_memory *memory, const {real} y[{up}_N_MEASURED], const {real} r_now[{up}_N_REFERENCE],\n"
        f"    const {real} r_next[{up}_N_REFERENCE], {real} u_out[{up}_N_COMMAND]);\n\n"
        f"#endif /* {up}_H */\n")
    arrays = "" if piecewise is not None else "".join(_array(f"{P}_{name}", getattr(linear, name), precision, real)
                                                         for name in FORM_FIELDS)
    arrays += _array(f"{P}_M_y", start.M_y, precision, real) + _array(f"{P}_M_r", start.M_r, precision, real)
    terms_u = [(f"{P}_C", "memory->m", f"{up}_N_MEMORY"), (f"{P}_D_y", "y", f"{up}_N_MEASURED"),
               (f"{P}_D_now", "r_now", f"{up}_N_REFERENCE"), (f"{P}_D_next", "r_next", f"{up}_N_REFERENCE")]
    terms_m = [(f"{P}_A", "memory->m", f"{up}_N_MEMORY"), (f"{P}_B_y", "y", f"{up}_N_MEASURED"),
               (f"{P}_B_now", "r_now", f"{up}_N_REFERENCE"), (f"{P}_B_next", "r_next", f"{up}_N_REFERENCE"),
               (f"{P}_B_u", "u", f"{up}_N_COMMAND")]
    terms_init = [(f"{P}_M_y", "y", f"{up}_N_MEASURED"), (f"{P}_M_r", "r_now", f"{up}_N_REFERENCE")]
    if piecewise is not None:
        branch_arrays, step = _piecewise_step(piecewise, P, up, real, precision)
        arrays = branch_arrays + arrays
    else:
        step = (
            f"void {P}_step({P}_memory *memory, const {real} y[{up}_N_MEASURED], "
            f"const {real} r_now[{up}_N_REFERENCE],\n"
            f"    const {real} r_next[{up}_N_REFERENCE], {real} u_out[{up}_N_COMMAND])\n"
            f"{{\n    {real} u[{up}_N_COMMAND];\n    {real} next[{up}_N_MEMORY];\n    {real} s;\n    int i, j;\n"
            f"    for (i = 0; i < {up}_N_COMMAND; ++i) {{\n" + _dot(None, terms_u, "        ") +
            f"        /* clamp by comparisons: a NaN demand stays NaN (numpy.clip does the same) */\n"
            f"        if (s < -{P}_limit[i]) s = -{P}_limit[i];\n"
            f"        if (s > {P}_limit[i]) s = {P}_limit[i];\n"
            f"        u[i] = s;\n    }}\n"
            f"    for (i = 0; i < {up}_N_MEMORY; ++i) {{\n" + _dot("next[i]", terms_m, "        ") + "    }\n"
            f"    for (i = 0; i < {up}_N_MEMORY; ++i) memory->m[i] = next[i];\n"
            f"    for (i = 0; i < {up}_N_COMMAND; ++i) u_out[i] = u[i];\n}}\n")
    source = (
        f"/* {P}.c: the controller of {P}.h (C99; no heap, no library calls). */\n"
        f'#include "{P}.h"\n\n'
        + _vector(f"{P}_limit", linear.limits, precision, real, static=False) + "\n" + arrays + "\n"
        f"void {P}_init({P}_memory *memory, const {real} y[{up}_N_MEASURED], const {real} r_now[{up}_N_REFERENCE])\n"
        f"{{\n    {real} s;\n    int i, j;\n"
        f"    for (i = 0; i < {up}_N_MEMORY; ++i) {{\n" + _dot("memory->m[i]", terms_init, "        ") + "    }\n}\n\n"
        + step)
    demo = _demo(P, up, real, precision, plant, np.asarray(demo_reference, dtype=float), dt, commands)
    return CModule(prefix=prefix, header=header, source=source, demo=demo)


def _demo(P: str, up: str, real: str, precision: Precision, plant: DemoPlant, reference: FloatArray, dt: float,
          commands: Sequence[Signal]) -> str:
    n = plant.B.shape[0]
    steps = reference.shape[0]
    changes = [0, *(k for k in range(1, steps) if np.any(reference[k] != reference[k - 1]))]
    segments = ", ".join("{" + f"{k}, " + ", ".join(c_literal(v, precision) for v in reference[k]) + "}"
                         for k in changes)
    measured = ", ".join(str(i) for i in plant.measured)
    return (
        f"/* {P}_demo.c: the roll doublet flown by {P}.c on the discrete design model\n"
        f" * (x+ = A x + B u, y = x[measured]); prints metrics. cc -std=c99 -O2 {P}_demo.c {P}.c -o {P}_demo */\n"
        f'#include <stdio.h>\n#include "{P}.h"\n\n'
        f"#define N_STATE {n}\n#define STEPS {steps}\n#define SEGMENTS {len(changes)}\n\n"
        + _array("plant_A", plant.A, precision, real) + _array("plant_B", plant.B, precision, real)
        + f"static const int measured[{up}_N_MEASURED] = {{{measured}}};\n"
        f"/* the reference changes: {{first sample, r[0], r[1], ...}} */\n"
        f"static const {real} segment[SEGMENTS][1 + {up}_N_REFERENCE] = {{{segments}}};\n\n"
        f"static void reference_at(int k, {real} r[{up}_N_REFERENCE])\n{{\n    int s, j;\n"
        f"    if (k >= STEPS) k = STEPS - 1;\n"
        f"    for (s = 0; s < SEGMENTS; ++s)\n        if (k >= (int)segment[s][0])\n"
        f"            for (j = 0; j < {up}_N_REFERENCE; ++j) r[j] = segment[s][1 + j];\n}}\n\n"
        f"static double magnitude(double v) {{ return v < 0 ? -v : v; }}\n\n"
        f"int main(void)\n{{\n"
        f"    {P}_memory memory;\n    {real} x[N_STATE] = {{0}}, x_next[N_STATE], y[{up}_N_MEASURED];\n"
        f"    {real} r_now[{up}_N_REFERENCE], r_next[{up}_N_REFERENCE], u[{up}_N_COMMAND];\n"
        f"    double peak[{up}_N_COMMAND] = {{0}}, sum_abs_error = 0.0, deg = 57.295779513082323;\n"
        f"    int k, i, j, saturated = 0;\n"
        f"    for (i = 0; i < {up}_N_MEASURED; ++i) y[i] = x[measured[i]];\n"
        f"    reference_at(0, r_now);\n    {P}_init(&memory, y, r_now);\n"
        f"    for (k = 0; k < STEPS; ++k) {{\n"
        f"        for (i = 0; i < {up}_N_MEASURED; ++i) y[i] = x[measured[i]];\n"
        f"        reference_at(k, r_now);\n        reference_at(k + 1, r_next);\n"
        f"        {P}_step(&memory, y, r_now, r_next, u);\n"
        f"        sum_abs_error += magnitude((double)(y[{up}_N_MEASURED - 1] - r_now[0]));\n"
        f"        for (i = 0; i < {up}_N_COMMAND; ++i) {{\n"
        f"            if (magnitude((double)u[i]) > peak[i]) peak[i] = magnitude((double)u[i]);\n"
        f"            if (u[i] == {P}_limit[i] || u[i] == -{P}_limit[i]) ++saturated;\n        }}\n"
        f"        for (i = 0; i < N_STATE; ++i) {{\n            {real} s = 0;\n"
        f"            for (j = 0; j < N_STATE; ++j) s += plant_A[i][j] * x[j];\n"
        f"            for (j = 0; j < {up}_N_COMMAND; ++j) s += plant_B[i][j] * u[j];\n"
        f"            x_next[i] = s;\n        }}\n"
        f"        for (i = 0; i < N_STATE; ++i) x[i] = x_next[i];\n    }}\n"
        f'    printf("steps %d dt %g\\n", STEPS, {up}_SAMPLE_TIME);\n'
        f'    printf("mean_abs_e_phi_deg %.12g\\n", deg * sum_abs_error / STEPS);\n'
        f'    printf("phi_end_deg %.12g\\n", deg * (double)x[measured[{up}_N_MEASURED - 1]]);\n'
        + "".join(f'    printf("peak_{s.name}_deg %.12g\\n", deg * peak[{i}]);\n' for i, s in enumerate(commands))
        + '    printf("saturated_samples %d\\n", saturated);\n'
        "    return 0;\n}\n")
