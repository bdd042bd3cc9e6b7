"""The identified model as an aircraft model file (docs/theory/aircraft-models.md, format version 1).

The derivatives, the trim airspeed, the standard errors and the servo the identification assumed come from
the identification; the surface limits, the washout, the sample time and the disturbance matrix (inertias)
from the base model; the input delay
is the identified one rounded to whole samples of the sample time (at least one, as the format asks).
The file is validated by the package's own loader before it is written.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

import numpy as np
import tomli_w

from ...estimation.identification.actuator import ActuatorSpec
from ...estimation.identification.lateral import LateralIdentification
from ...estimation.identification.structure import THREE_STATE_NAMES
from ...models.aircraft_file import model_from_text
from ...models.aircraft_model import AircraftModel

__all__ = ["base_values", "file_delay", "identified_model_text"]

def base_values(model: AircraftModel, sideslip: bool) -> dict[str, float]:
    """The base model's value of every derivative a fit may hold (4-state names when ``sideslip``).

    A base without a 4-state form gives its 3-state derivatives and zero for ``Yv, Yda, Ydr, Lv, Nv``.
    """
    p = model.parameters
    values = {name: float(getattr(p, name)) for name in THREE_STATE_NAMES}
    if not sideslip:
        return values
    if model.sideslip_A is None or model.sideslip_B is None:
        return {**values, "Yv": 0.0, "Yda": 0.0, "Ydr": 0.0, "Lv": 0.0, "Nv": 0.0}
    A, B = model.sideslip_A, model.sideslip_B
    return {"Yv": float(A[0, 0]), "Yda": float(B[0, 0]), "Ydr": float(B[0, 1]), "Lv": float(A[1, 0]),
            "Lp": float(A[1, 1]), "Lr": float(A[1, 2]), "Lda": float(B[1, 0]), "Ldr": float(B[1, 1]),
            "Nv": float(A[2, 0]), "Np": float(A[2, 1]), "Nr": float(A[2, 2]), "Nda": float(B[2, 0]),
            "Ndr": float(B[2, 1])}


def file_delay(delay_s: float, sample_time: float) -> float:
    """The identified delay rounded to whole samples of ``sample_time`` (at least one) [s].

    Examples
    --------
    >>> file_delay(0.0, 0.04), file_delay(0.13, 0.04)
    (0.04, 0.12)
    """
    return max(1, int(round(delay_s / sample_time))) * sample_time


def _three_state_covariance(result: LateralIdentification) -> list[list[float]]:
    names = result.fitted_names
    C = result.covariance.coloured
    out = np.zeros((len(THREE_STATE_NAMES), len(THREE_STATE_NAMES)))
    for i, a in enumerate(THREE_STATE_NAMES):
        for j, b in enumerate(THREE_STATE_NAMES):
            if a in names and b in names:
                out[i, j] = C[names.index(a), names.index(b)]
    out = 0.5 * (out + out.T)
    return [[float(v) for v in row] for row in out]


def identified_model_text(result: LateralIdentification, base: AircraftModel, actuator: ActuatorSpec, *, name: str,
                          log_name: str, log_sha256: str, date: str | None = None) -> tuple[str, AircraftModel]:
    """TOML text of the identified model and the model the package's loader reads from it.

    Parameters
    ----------
    result : LateralIdentification
        The identification.
    base : AircraftModel
        Supplies the surface limits, washout, sample time and disturbance matrix.
    actuator : ActuatorSpec
        The servo the identification assumed (the base model's unless ``--servo-hz``/``--servo-damping``).
    name : str
        The model's name.
    log_name, log_sha256 : str
        The log, for the provenance.
    date : str or None
        ISO date of the data (default today).

    Returns
    -------
    (str, AircraftModel)
    """
    e = result.estimates
    kin = result.structure.kinematics
    segments = ", ".join(f"{a:g}-{b:g} s" for a, b in result.segments)
    held = "; ".join(f"{k}: {v}" for k, v in result.held.items()) or "none"
    data: dict[str, Any] = {
        "format_version": 1,
        "name": name,
        "description": (f"Lateral-directional model identified by uavtrack identify from {log_name} "
                        f"({segments}); surface limits, washout, sample time and inertias from the base model "
                        f"{base.name}."),
        "provenance": {
            "source": f"uavtrack identify {log_name}",
            "citation": (f"identified from the flight log {log_name} (sha256 {log_sha256}) by equation-error start "
                         "values and an output-error fit on re-initialised windows (V. Klein and E. A. Morelli, "
                         "Aircraft System Identification, AIAA, 2006; docs/theory/identification.md)"),
            "date": dt.date.fromisoformat(date) if date else dt.date.today(),
            "notes": (f"identified input delay {result.delay_s:.3f} s (file: whole samples); held at the base "
                      f"values: {held}"),
        },
        "conventions": {"aileron": "positive_roll", "rudder": "trailing_edge_left"},
        "trim": {"airspeed_mps": float(result.structure.airspeed)},
        "sampling": {"sample_time_s": float(base.sample_time)},
        "delay": {"input_delay_s": float(file_delay(result.delay_s, base.sample_time))},
        "washout": {"corner_rad_s": float(base.washout_corner)},
        "actuator": {key: value for key, value in {
            "order": actuator.order, "natural_frequency_hz": float(actuator.natural_frequency / (2.0 * np.pi)),
            "damping": None if actuator.damping is None else float(actuator.damping),
            "aileron_limit_deg": float(base.actuator.aileron_limit_deg),
            "rudder_limit_deg": float(base.actuator.rudder_limit_deg),
            "rate_limit_deg_s": base.actuator.rate_limit_deg_s}.items() if value is not None},
        "disturbance": ({"inertia_kg_m2": dict(base.inertia_kg_m2)} if base.inertia_kg_m2 is not None else
                        {"matrix_per_kg_m2": [[float(v) for v in row] for row in base.disturbance_matrix]}),
    }
    if result.structure.sideslip:
        data["four_state"] = {
            "Yv": e["Yv"], "Yp": kin["Yp"], "Yr": kin["Yr"], "Yphi": kin["Yphi"], "Lv": e["Lv"], "Lp": e["Lp"],
            "Lr": e["Lr"], "Nv": e["Nv"], "Np": e["Np"], "Nr": e["Nr"], "phi_r": kin["phi_r"], "Yda": e["Yda"],
            "Ydr": e["Ydr"], "Lda": e["Lda"], "Ldr": e["Ldr"], "Nda": e["Nda"], "Ndr": e["Ndr"]}
    else:
        data["three_state"] = {key: e[key] for key in THREE_STATE_NAMES}
    data["uncertainty"] = {"names": list(THREE_STATE_NAMES), "covariance": _three_state_covariance(result)}
    header = ("# Identified by uavtrack identify (aircraft model file, format version 1; "
              "docs/theory/aircraft-models.md).\n"
              "# Standard errors: identify.json; uncertainty.covariance: the coloured-residual covariance of the "
              "3-state derivatives\n# (zero rows for the derivatives held at the base values).\n")
    text = header + tomli_w.dumps(data)
    return text, model_from_text(text, f"identified model {name}")
