"""Reporting: tables (CSV / Markdown) and figures. The only package that imports matplotlib,
and only in :mod:`uavtrack.reporting.plots`."""

from .tables import CSV_COLUMNS, comparison_csv, comparison_markdown, display_rows

__all__ = ["CSV_COLUMNS", "comparison_csv", "comparison_markdown", "display_rows"]
