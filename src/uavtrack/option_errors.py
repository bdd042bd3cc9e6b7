"""One-line messages for command-line options that a pydantic settings model refused.

pydantic's own text spans several lines and ends in a link; a command line wants ``--option: expected
<allowed values or range>, found <value>``. :func:`option_error` builds that from the model's field
(its ``Literal`` values, its ``ge``/``gt``/``le``/``lt`` bounds) and the value given.
"""

from __future__ import annotations

import typing
from collections.abc import Mapping

from annotated_types import Ge, Gt, Le, Lt
from pydantic import BaseModel, ValidationError

from .errors import InvalidValueError

__all__ = ["allowed_text", "option_error"]


def _literal_values(annotation: object) -> tuple[object, ...]:
    if typing.get_origin(annotation) is typing.Literal:
        return typing.get_args(annotation)
    values: tuple[object, ...] = ()
    for argument in typing.get_args(annotation):
        values += _literal_values(argument)
    return values


def allowed_text(model: type[BaseModel], field: str) -> str:
    """What ``model.field`` accepts, in words: ``"one of a, b"`` or a range such as ``"0 <= value <= 20"``.

    Parameters
    ----------
    model : type of pydantic.BaseModel
        The settings model.
    field : str
        One of its fields.

    Returns
    -------
    str
        The allowed values or range; ``"a valid value"`` when the field states neither.

    Examples
    --------
    >>> from uavtrack.estimation.attitude import AttitudeEKFConfig
    >>> allowed_text(AttitudeEKFConfig, "variant"), allowed_text(AttitudeEKFConfig, "declination_deg")
    ('one of additive, mekf', '-180 <= value <= 180')
    """
    info = model.model_fields.get(field)
    if info is None:
        return "a valid value"
    values = _literal_values(info.annotation)
    if values:
        return "one of " + ", ".join(str(v) for v in values)
    low = high = ""
    for item in info.metadata:
        if isinstance(item, Ge):
            low = f"{item.ge:g} <= "
        elif isinstance(item, Gt):
            low = f"{item.gt:g} < "
        elif isinstance(item, Le):
            high = f" <= {item.le:g}"
        elif isinstance(item, Lt):
            high = f" < {item.lt:g}"
    return f"{low}value{high}" if low or high else "a valid value"


def option_error(exc: ValidationError, model: type[BaseModel], options: Mapping[str, str]) -> InvalidValueError:
    """The one-line error for the options behind a :class:`pydantic.ValidationError` of ``model``.

    Parameters
    ----------
    exc : pydantic.ValidationError
        What ``model(...)`` raised.
    model : type of pydantic.BaseModel
        The settings model.
    options : Mapping of str to str
        Field name -> the command-line option it came from (``{"wind_speed_mps": "--wind-speed"}``).

    Returns
    -------
    InvalidValueError
        ``"--option: expected <allowed>, found <value>"``, one clause per refused field, joined by ``"; "``.
    """
    parts = []
    for error in exc.errors():
        field = str(error["loc"][0]) if error["loc"] else ""
        name = options.get(field, field or model.__name__)
        parts.append(f"{name}: expected {allowed_text(model, field)}, found {error.get('input')!r}")
    return InvalidValueError("; ".join(parts))
