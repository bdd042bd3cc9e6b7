"""Flight-plan files of ``uavtrack fly``: the plan is a TOML file users can edit (docs/theory/nonlinear-flight.md).

The packaged :data:`DEFAULT_PLAN_NAME` (``default_plan.toml`` next to this module) spells out
:func:`uavtrack.sim.fixed_wing.plan.default_plan`; a user copies and edits it. :func:`load_plan` reads
a file with :mod:`tomllib` and validates it with
:func:`~uavtrack.sim.fixed_wing.plan.plan_from_mapping`; every error names the file and the key.
The packaged plans of :data:`PACKAGED_PLANS` are also flown by name (``uavtrack fly --plan identification``:
the identification flight, ``identification_plan.toml``).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from ..._files import atomic_write_text
from ...errors import InvalidValueError
from ...sim.fixed_wing.plan import FlightPlan, plan_from_mapping

__all__ = ["DEFAULT_PLAN_NAME", "PACKAGED_PLANS", "default_plan_text", "load_plan", "packaged_plan_text", "parse_plan",
           "write_default_plan"]

DEFAULT_PLAN_NAME = "default_plan.toml"
"""File name of the packaged default plan."""
PACKAGED_PLANS = {"default": DEFAULT_PLAN_NAME, "identification": "identification_plan.toml"}
"""Name -> file of the plans packaged next to this module; ``--plan NAME`` flies one (a file of that name in
the working directory takes precedence)."""


def default_plan_text() -> str:
    """Text of the packaged default plan file."""
    return resources.files(__package__).joinpath(DEFAULT_PLAN_NAME).read_text(encoding="utf-8")


def packaged_plan_text(name: str) -> str:
    """Text of the packaged plan ``name`` (a key of :data:`PACKAGED_PLANS`).

    Raises
    ------
    InvalidValueError
        An unknown name.
    """
    if name not in PACKAGED_PLANS:
        raise InvalidValueError(f"packaged plan {name!r} does not exist; the packaged plans are "
                                f"{', '.join(PACKAGED_PLANS)}")
    return resources.files(__package__).joinpath(PACKAGED_PLANS[name]).read_text(encoding="utf-8")


def write_default_plan(path: Path | str, *, force: bool = False) -> Path:
    """Write the packaged default plan to ``path`` to edit (``uavtrack fly --write-plan``), atomically.

    Parameters
    ----------
    path : Path or str
        The TOML file to write.
    force : bool
        Overwrite an existing file (``--force``); without it an existing file is refused.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InvalidValueError
        ``path`` exists and ``force`` is false, or is a directory.
    OutputPathError
        The file cannot be written (its folder is missing or a file, a full disk).
    """
    target = Path(path)
    if target.is_dir():
        raise InvalidValueError(f"--write-plan {target}: is a directory; name the TOML file to write")
    if target.exists() and not force:
        raise InvalidValueError(f"--write-plan {target}: the file exists; add --force to overwrite it")
    if not target.parent.is_dir():
        raise InvalidValueError(f"--write-plan {target}: its folder {target.parent} does not exist or is a file")
    return atomic_write_text(target, default_plan_text())


def parse_plan(text: str, *, source: str = "<plan>") -> FlightPlan:
    """Parse and validate the TOML ``text`` of a plan; ``source`` names it in errors.

    Raises
    ------
    InvalidValueError
        Not TOML, or a key with a bad value (the message names ``source`` and the key).
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidValueError(f"plan file {source} is not valid TOML: {exc}") from exc
    try:
        return plan_from_mapping(data)
    except InvalidValueError as exc:
        raise InvalidValueError(f"plan file {source}: {exc}") from exc


def load_plan(path: Path | str | None = None) -> FlightPlan:
    """Read the plan file at ``path`` (``None``: the packaged default plan; a name of :data:`PACKAGED_PLANS`
    with no such file in the working directory: that packaged plan).

    Keys left out of the file keep the default plan's values.

    Examples
    --------
    >>> plan = load_plan("identification")
    >>> plan.identifies, [i for i, w in enumerate(plan.waypoints) if w.identification]
    (True, [1, 4])

    Raises
    ------
    InvalidValueError
        A missing or unreadable file, invalid TOML or a bad key (named with the file).
    """
    if path is None:
        return parse_plan(default_plan_text(), source=DEFAULT_PLAN_NAME)
    file = Path(path)
    if str(path) in PACKAGED_PLANS and not file.exists():
        return parse_plan(packaged_plan_text(str(path)), source=PACKAGED_PLANS[str(path)])
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InvalidValueError(f"plan file {file} does not exist") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidValueError(f"plan file {file} cannot be read as UTF-8 text: {exc}") from exc
    return parse_plan(text, source=str(file))
