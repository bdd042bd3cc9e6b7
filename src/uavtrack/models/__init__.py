"""Models: the linear-systems layer and the Ultrastick 25e lateral models."""

from .linear import (
    LinearSystem,
    append_output_filter,
    block_diagonal,
    first_order_washout,
    pade_delay,
    second_order_lag,
    series,
)

__all__ = [
    "LinearSystem",
    "append_output_filter",
    "block_diagonal",
    "first_order_washout",
    "pade_delay",
    "second_order_lag",
    "series",
]
