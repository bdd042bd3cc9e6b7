"""TOML text of a configuration, as ``uavtrack tune`` writes it (with :mod:`tomli_w`).

``load_config`` (:mod:`uavtrack.experiments.config`) reads the file back, so a tuned
configuration can be given to ``uavtrack design --config``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import tomli_w

__all__ = ["config_toml"]


def _without_none(data: Mapping[str, Any]) -> dict[str, Any]:
    return {key: _without_none(value) if isinstance(value, Mapping) else value
            for key, value in data.items() if value is not None}


def config_toml(data: Mapping[str, Any]) -> str:
    """The TOML text of a configuration mapping: keys with ``None`` are left out, nested mappings are tables.

    Parameters
    ----------
    data : mapping of str to JSON-like values
        A configuration's ``to_json()`` (numbers, strings, lists, nested mappings, ``None``).

    Returns
    -------
    str
        TOML that :func:`tomllib.loads` parses back to ``data`` less its ``None`` entries.

    Examples
    --------
    >>> import tomllib
    >>> text = config_toml({"w_phi": 87.9, "R_diag": [1.0, 2.0], "tau": None, "prestabilize": {"method": "lqr"}})
    >>> tomllib.loads(text)
    {'w_phi': 87.9, 'R_diag': [1.0, 2.0], 'prestabilize': {'method': 'lqr'}}
    """
    return tomli_w.dumps(_without_none(data))
