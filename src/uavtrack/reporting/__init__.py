"""Reporting: tables (CSV / Markdown) and figures. The only package that imports matplotlib, in its figure
modules (:mod:`.plots`, :mod:`.quadrotor_plots`, :mod:`.attitude_plots`)."""

from .tables import CSV_COLUMNS, comparison_csv, comparison_markdown, display_rows

__all__ = ["CSV_COLUMNS", "comparison_csv", "comparison_markdown", "display_rows"]
