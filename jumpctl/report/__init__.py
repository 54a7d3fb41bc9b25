"""Figures and report pages of result directories (they read files only)."""

from jumpctl.report.jump import FIGURES, write_report
from jumpctl.report.sweep import is_sweep_dir, write_sweep_report

__all__ = ["FIGURES", "write_report", "is_sweep_dir", "write_sweep_report"]
