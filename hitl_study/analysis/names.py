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
EXCLUDED = "excluded"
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

# columns of descriptives.csv (one row per metric x method x task, Overall included)
DESCRIPTIVE_COLUMNS = ("metric", "method", "task", "n", "mean", "sd", "se", "median", "q1", "q3",
                       "min", "max")
DESCRIPTIVES_CSV = "descriptives.csv"

# likert_table: true writes the Likert items' median [IQR] table beside the main one
LIKERT_TABLE_STEM = "likert_table"

# power analysis: columns of power.csv and keys of power.json
N = "n"
SIMS = "sims"
SIGNIFICANT = "significant"
POWER = "power"
CI_LOW = "ci_low"
CI_HIGH = "ci_high"
SMALLEST_N = "smallest_n"
POWER_JSON = "power.json"
POWER_CSV = "power.csv"
POWER_HTML = "power.html"
POWER_CURVE = "power_curve"
