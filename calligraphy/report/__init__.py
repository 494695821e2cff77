"""Results report over run folders: per-class metric tables (mean and 95% interval over seeds, the
paper's Tables 2 and 3), stroke grids (Figs. 11 and 12) and training curves, as Markdown and as one
self-contained HTML page.  ``python report.py FOLDER ...`` is the command line."""

from calligraphy.core.stats import mean_ci
from calligraphy.report.build import build_report, group_runs
from calligraphy.report.runs import ReportError, find_runs, load_run

__all__ = ["ReportError", "build_report", "find_runs", "group_runs", "load_run", "mean_ci"]
