"""Aircraft model files: the packaged Ultrastick 25e models and the loader (docs/theory/aircraft-models.md).

A model file is TOML with a ``format_version``; its tables are checked by the schema of
:mod:`uavtrack.models.aircraft_schema` and turned into an
:class:`~uavtrack.models.aircraft_model.AircraftModel`. This module is one of the documented loaders
below ``experiments`` (docs/architecture.md): it reads the package's own model files and a file the
user names, and writes nothing.

Examples
--------
>>> import numpy as np
>>> from uavtrack.models import ultrastick as us
>>> model = load_aircraft_model("MOD1")
>>> model.parameters == us.MOD1
True
>>> bool(np.array_equal(model.design_model().A, us.design_model(us.MOD1).A))
True
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from ..errors import InvalidValueError, UavtrackError
from .aircraft_model import Actuator, AircraftModel, Provenance, beta_to_v_form
from .aircraft_schema import FORMAT_VERSION, FourStateBetaTable, FourStateTable, ModelFile
from .ultrastick import LateralParameters

__all__ = ["PACKAGED_MODELS", "load_aircraft_model", "model_from_text", "packaged_model_text"]

PACKAGED_MODELS: dict[str, str] = {
    "NOMINAL": "ultrastick-nominal.toml",
    "MOD1": "ultrastick-mod1.toml",
    "MOD2": "ultrastick-mod2.toml",
    "MOD3": "ultrastick-mod3.toml",
}
"""Name (case-insensitive) -> the packaged file under ``uavtrack/models/data/``."""


def packaged_model_text(name: str) -> str:
    """The TOML text of a packaged model.

    Parameters
    ----------
    name : str
        One of :data:`PACKAGED_MODELS`, in any case.

    Returns
    -------
    str
        The file's text.

    Examples
    --------
    >>> packaged_model_text("nominal").splitlines()[0].startswith("#")
    True
    """
    key = str(name).upper()
    if key not in PACKAGED_MODELS:
        raise InvalidValueError(f"model: expected one of {', '.join(PACKAGED_MODELS)} or a model file "
                                f"(.toml), found {name!r}")
    return (resources.files("uavtrack.models") / "data" / PACKAGED_MODELS[key]).read_text(encoding="utf-8")


def load_aircraft_model(model: str | Path) -> AircraftModel:
    """A packaged model by name, or a model file by path, validated.

    Parameters
    ----------
    model : str or pathlib.Path
        A packaged name (``NOMINAL``, ``MOD1``, ``MOD2``, ``MOD3``, any case) or the path of a model file.
        A ``Path`` is always a file; a string is a name when it is one, otherwise a path.

    Returns
    -------
    AircraftModel
        The model; its ``parameters`` are what :func:`~uavtrack.models.ultrastick.design_model` and
        :func:`~uavtrack.models.ultrastick.truth_plant` take.

    Raises
    ------
    InvalidValueError
        Unknown name, a file that is missing, a folder, unreadable, not TOML, or a refused value
        (one line naming the key, the expected value and the one found).
    DimensionError
        A covariance whose size does not match its names.
    NotStabilizableError
        A model whose (A, B) is not stabilizable.

    Examples
    --------
    >>> from uavtrack.models.ultrastick import NOMINAL
    >>> model = load_aircraft_model("nominal")
    >>> model.name, model.parameters == NOMINAL, model.trim_airspeed, model.input_delay_steps
    ('NOMINAL', True, 17.0, 5)
    >>> try:
    ...     load_aircraft_model("MOD9")
    ... except InvalidValueError as exc:
    ...     print(exc)
    model: expected one of NOMINAL, MOD1, MOD2, MOD3 or a model file (.toml), found 'MOD9'
    """
    if isinstance(model, str) and model.upper() in PACKAGED_MODELS:
        key = model.upper()
        return model_from_text(packaged_model_text(key), f"packaged model {key}", origin=f"package:{key}")
    path = Path(model)
    if isinstance(model, str) and path.suffix.lower() != ".toml" and not path.exists():
        raise InvalidValueError(f"model: expected one of {', '.join(PACKAGED_MODELS)} or a model file "
                                f"(.toml), found {model!r}")
    return model_from_text(_read_text(path), f"model file {path}", origin=str(path))


def model_from_text(text: str, label: str = "model", *, origin: str = "") -> AircraftModel:
    """Parse and validate the TOML ``text`` of a model file; ``label`` starts every error message.

    Examples
    --------
    >>> text = packaged_model_text("NOMINAL").replace("Lp = -16.0933", "Lp = nan")
    >>> model_from_text(text, "my.toml")
    Traceback (most recent call last):
    ...
    uavtrack.errors.InvalidValueError: my.toml: three_state.Lp: expected a finite number, found nan
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidValueError(f"{label} is not valid TOML: {exc}") from None
    version = data.get("format_version")
    if version != FORMAT_VERSION or isinstance(version, bool):
        found = "no value" if "format_version" not in data else repr(version)
        raise InvalidValueError(f"{label}: format_version: expected {FORMAT_VERSION}, found {found}")
    try:
        parsed = ModelFile.model_validate(data)
    except ValidationError as exc:
        raise InvalidValueError(f"{label}: " + "; ".join(_problem(ModelFile, e) for e in exc.errors())) from None
    try:
        return _build(parsed, origin)
    except UavtrackError as exc:
        raise type(exc)(f"{label}: {exc}") from None


def _read_text(path: Path) -> str:
    """The UTF-8 text of a user's model file, or a one-line :class:`InvalidValueError` naming it."""
    if path.is_dir():
        raise InvalidValueError(f"model file {path} is a folder, not a file")
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InvalidValueError(f"model file {path} does not exist") from None
    except UnicodeDecodeError as exc:
        raise InvalidValueError(f"model file {path} cannot be read as UTF-8 text: {exc.reason}") from None


def _build(parsed: ModelFile, origin: str) -> AircraftModel:
    """The :class:`AircraftModel` of a validated file, in the package's signs and the v form."""
    flip_a = -1.0 if parsed.conventions.aileron == "negative_roll" else 1.0
    flip_r = -1.0 if parsed.conventions.rudder == "trailing_edge_right" else 1.0
    V = parsed.trim.airspeed_mps
    A4 = B4 = None
    if parsed.four_state is not None or parsed.four_state_beta is not None:
        A4, B4 = _four_state(parsed.four_state or parsed.four_state_beta, V)  # type: ignore[arg-type]
        B4 = B4 * np.array([flip_a, flip_r]) if (flip_a, flip_r) != (1.0, 1.0) else B4
    if parsed.three_state is not None:
        values = parsed.three_state.model_dump()
    else:
        assert A4 is not None and B4 is not None
        values = {"Lp": A4[1, 1], "Lr": A4[1, 2], "Np": A4[2, 1], "Nr": A4[2, 2],
                  "Lda": B4[1, 0], "Ldr": B4[1, 1], "Nda": B4[2, 0], "Ndr": B4[2, 1]}
        flip_a = flip_r = 1.0  # already in the package's signs
    for key in ("Lda", "Nda"):
        values[key] = flip_a * values[key] if flip_a != 1.0 else values[key]
    for key in ("Ldr", "Ndr"):
        values[key] = flip_r * values[key] if flip_r != 1.0 else values[key]
    disturbance = parsed.disturbance
    inertia = None
    if disturbance.inertia_kg_m2 is not None:
        Ix, Iz, Ixz = disturbance.inertia_kg_m2.Ix, disturbance.inertia_kg_m2.Iz, disturbance.inertia_kg_m2.Ixz
        gamma = Ix * Iz - Ixz**2
        G = np.array([[Iz, Ixz], [Ixz, Ix]]) / gamma
        inertia = {"Ix": Ix, "Iz": Iz, "Ixz": Ixz}
    else:
        G = np.array(disturbance.matrix_per_kg_m2, dtype=float)
    covariance, names = _uncertainty(parsed)
    act = parsed.actuator
    return AircraftModel(
        name=parsed.name, description=parsed.description,
        parameters=LateralParameters(**{key: float(value) for key, value in values.items()}),
        disturbance_matrix=G, trim_airspeed=V, sample_time=parsed.sampling.sample_time_s,
        input_delay=parsed.delay.input_delay_s, washout_corner=parsed.washout.corner_rad_s,
        actuator=Actuator(order=act.order, natural_frequency_hz=act.natural_frequency_hz, damping=act.damping,
                          aileron_limit_deg=act.aileron_limit_deg, rudder_limit_deg=act.rudder_limit_deg,
                          rate_limit_deg_s=act.rate_limit_deg_s),
        provenance=Provenance(source=parsed.provenance.source, citation=parsed.provenance.citation,
                              date=parsed.provenance.date.isoformat(), notes=parsed.provenance.notes),
        conventions=parsed.conventions.model_dump(), three_state_given=parsed.three_state is not None,
        sideslip_A=A4, sideslip_B=B4, inertia_kg_m2=inertia, covariance=covariance, covariance_names=names,
        origin=origin, format_version=parsed.format_version,
    )


def _four_state(table: FourStateTable | FourStateBetaTable, airspeed: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of ``[v, p, r, phi]`` from either 4-state table (the beta form converted with ``airspeed``)."""
    t = table
    first = (t.Yv, t.Lv, t.Nv) if isinstance(t, FourStateTable) else (t.Ybeta, t.Lbeta, t.Nbeta)
    A = np.array([[first[0], t.Yp, t.Yr, t.Yphi],
                  [first[1], t.Lp, t.Lr, 0.0],
                  [first[2], t.Np, t.Nr, 0.0],
                  [0.0, 1.0, t.phi_r, 0.0]])
    B = np.array([[t.Yda, t.Ydr], [t.Lda, t.Ldr], [t.Nda, t.Ndr], [0.0, 0.0]])
    return (A, B) if isinstance(t, FourStateTable) else beta_to_v_form(A, B, airspeed)


def _uncertainty(parsed: ModelFile) -> tuple[np.ndarray | None, tuple[str, ...]]:
    """The covariance and its names (standard errors become a diagonal covariance)."""
    table = parsed.uncertainty
    if table is None:
        return None, ()
    if table.standard_errors is not None:
        names = tuple(table.standard_errors)
        return np.diag([table.standard_errors[n] ** 2 for n in names]), names
    assert table.names is not None and table.covariance is not None
    rows = table.covariance
    if any(len(row) != len(rows) for row in rows):
        raise InvalidValueError(f"uncertainty.covariance must be square; got rows of lengths "
                                f"{[len(row) for row in rows]}")
    return np.array(rows, dtype=float).reshape(len(rows), len(rows)), tuple(table.names)


_TYPE_WORDS = {
    "finite_number": "a finite number", "float_type": "a number", "float_parsing": "a number",
    "int_type": "a whole number", "string_type": "a text string", "date_type": "a TOML date (YYYY-MM-DD)",
    "date_parsing": "a TOML date (YYYY-MM-DD)", "list_type": "a list", "dict_type": "a table",
    "model_type": "a table", "bool_type": "true or false", "string_too_short": "a non-empty text",
    "string_pattern_mismatch": "letters, digits, '_', '-' or '.'", "string_too_long": "at most 64 characters",
    "too_short": "a list of the right length", "too_long": "a list of the right length",
}


def _problem(model: type[BaseModel], error: Any) -> str:
    """One clause ``key: expected ..., found ...`` for one pydantic error (never pydantic's own text)."""
    loc = tuple(error.get("loc", ()))
    key = ".".join(str(part) for part in loc) or "file"
    kind = error.get("type", "")
    ctx = error.get("ctx") or {}
    found = error.get("input")
    if kind == "value_error" and "error" in ctx:
        return str(ctx["error"]).removeprefix("Value error, ")
    if kind == "missing":
        return f"{key}: expected a value, found no value (missing key)"
    if kind == "extra_forbidden":
        known = _known_keys(model, loc[:-1])
        return f"{key}: unknown key; expected one of {', '.join(known)}"
    if kind == "literal_error":
        return f"{key}: expected one of {ctx.get('expected', '')}, found {found!r}"
    for bound, word in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if bound in ctx:
            return f"{key}: expected a number {word} {ctx[bound]:g}, found {found!r}"
    return f"{key}: expected {_TYPE_WORDS.get(kind, 'a valid value')}, found {found!r}"


def _known_keys(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """The keys of the table at ``loc`` of ``model`` (for the message about an unknown key)."""
    current: type[BaseModel] | None = model
    for part in loc:
        if current is None or not isinstance(part, str) or part not in current.model_fields:
            return ["(see docs/theory/aircraft-models.md)"]
        annotation = current.model_fields[part].annotation
        candidates = [annotation, *getattr(annotation, "__args__", ())]
        current = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None)
    return list(current.model_fields) if current is not None else ["(see docs/theory/aircraft-models.md)"]
