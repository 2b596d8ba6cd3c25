"""Names used only by the analysis: derived columns, result keys and output file names.

The tidy input columns live in :mod:`hitl_study.constants`; these are the analysis' own.
"""

from __future__ import annotations

# derived columns of the per-participant cell tables
VALUE = "value"
N_TRIALS = "n_trials"
N_TIMEOUTS = "n_timeouts"  # trials of a cell that reached the timeout (figure data)
BLOCK_ID = "block_id"
RESETS = "resets"
OVERALL = "Overall"

# result keys of results.json
EFFECT = "effect"
DROPPED = "dropped"
REASON = "reason"
SKIPPED = "skipped"

# output files written into OUT
RESULTS_JSON = "results.json"
RESULTS_MD = "results.md"
TABLE_MD = "table.md"
TABLE_TEX = "table.tex"
TABLE_CSV = "table.csv"
REPORT_HTML = "report.html"
FIGURES_DIR = "figures"

# input files of an exported study directory
TRIALS_CSV = "trials.csv"
SCORES_CSV = "scores.csv"
ANSWERS_CSV = "answers.csv"
PROVENANCE_JSON = "provenance.json"
