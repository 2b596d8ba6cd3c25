"""Column and key names shared by the store, the exports and the analysis (one tidy schema).

Exports are long tables; the analysis reads them by these names only.
"""

from __future__ import annotations

# identifiers
STUDY = "study"
PARTICIPANT = "participant"
SESSION = "session"
BLOCK = "block"
ORDER_POSITION = "order_position"
METHOD = "method"
TASK = "task"
TRIAL = "trial"
FORM = "form"
ITEM = "item"
SCALE = "scale"

# trial metrics
COMPLETION_TIME_S = "completion_time_s"
SUCCESS = "success"
TIMED_OUT = "timed_out"
RESETS_REQUIRED = "resets_required"
RESETS_REQUESTED = "resets_requested"
MODE_SWITCHES = "mode_switches"
RT_FACTOR = "rt_factor"
STARTED_AT = "started_at"
ENDED_AT = "ended_at"
SYNTHETIC = "synthetic"

# answers and scores
RAW = "raw"
SCORE = "score"
RESPONSE_TIME_S = "response_time_s"

TRIAL_COLUMNS = (
    STUDY, PARTICIPANT, SESSION, BLOCK, ORDER_POSITION, METHOD, TASK, TRIAL,
    COMPLETION_TIME_S, SUCCESS, TIMED_OUT, RESETS_REQUIRED, RESETS_REQUESTED,
    MODE_SWITCHES, RT_FACTOR, STARTED_AT, ENDED_AT, SYNTHETIC,
)
ANSWER_COLUMNS = (
    STUDY, PARTICIPANT, SESSION, METHOD, TASK, FORM, ITEM, RAW, SCORE, RESPONSE_TIME_S, SYNTHETIC,
)
SCORE_COLUMNS = (STUDY, PARTICIPANT, SESSION, METHOD, TASK, FORM, SCALE, SCORE, SYNTHETIC)

# form scale names written to scores.csv
TLX_RAW = "tlx_raw"
TLX_WEIGHTED = "tlx_weighted"
SUS_SCORE = "sus"

# the ``task`` value of forms given after a whole method (not after a method x task block)
ALL_TASKS = "all"

# event kinds, session statuses and trial outcomes: hitl_study.types (EventKind, SessionStatus,
# TrialOutcome)

#: Seeds are non-negative and fit the 32 bits numpy's legacy seeding and SQLite both take.
MAX_SEED = 2**32 - 1

# generalization experiments (hitl_study/experiments, docs/experiments.md): one row per evaluation
# trial; the trial metrics above keep their names (success, completion_time_s, resets, switches)
TRIAL_ID = "trial_id"
POLICY_ID = "policy_id"
N_DEMOS = "n_demos"
TRAIN_TASK = "train_task"  # the task (with its parameters) the policy's demonstrations are of
TASK_PARAMS = "task_params"
VARIANT = "variant"
REGION = "region"
LAYOUT_SEED = "layout_seed"
FAILURE_REASON = "failure_reason"
QUERIES = "queries"
ORIENT_MEAN_DEG = "orient_mean_deg"
ORIENT_MEDIAN_DEG = "orient_median_deg"
ORIENT_MAX_DEG = "orient_max_deg"
WALL_S = "wall_s"
FINISHED_AT = "finished_at"
EXPERIMENT_TRIAL_COLUMNS = (
    TRIAL_ID, POLICY_ID, METHOD, N_DEMOS, TRAIN_TASK, TASK, TASK_PARAMS, VARIANT, REGION,
    LAYOUT_SEED, SUCCESS, COMPLETION_TIME_S, FAILURE_REASON, RESETS_REQUIRED, RESETS_REQUESTED,
    MODE_SWITCHES, QUERIES, ORIENT_MEAN_DEG, ORIENT_MEDIAN_DEG, ORIENT_MAX_DEG, WALL_S, FINISHED_AT,
)
#: Columns that depend on the machine and the moment, not on the seeds (left out of comparisons).
WALL_CLOCK_COLUMNS = (WALL_S, FINISHED_AT)
# per policy query of an evaluation trial
QUERY = "query"
T_S = "t_s"
PROGRESS = "progress"
PHASE = "phase"
PHASE_INDEX = "phase_index"
ERROR_DEG = "error_deg"
QUERY_COLUMNS = (TRIAL_ID, QUERY, T_S, PROGRESS, PHASE, PHASE_INDEX, ERROR_DEG)
# success-rate table of an experiment report
TRIALS = "trials"
SUCCESSES = "successes"
SUCCESS_RATE = "success_rate"
CI_LOW = "ci_low"
CI_HIGH = "ci_high"
