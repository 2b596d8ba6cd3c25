"""The job graph of an experiment and the resumable run over it (``hitl-study experiment run``).

Three stages, each a list of jobs with fixed ids:

1. ``demos``: per task (with its parameters), the largest number of demonstrations any policy
   of it needs, recorded once;
2. ``policies``: per (task, method, n), a policy trained on the first ``n`` of them (the counts
   are nested); the object-invariance policy is one of these;
3. ``trials``: per policy, every evaluation layout (``regions``), and for the object-invariance
   policy every variant's layouts.

A stage runs the jobs that have no row in the store yet, through
:func:`~hitl_study.workflows.backends.run_units` (``local`` processes or Ray), and commits each
job's row as it finishes; a rerun skips the committed ones (docs/experiments.md, "Resuming").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hitl_study import constants as C
from hitl_study.experiments.spec import ExperimentSpec, TaskEntry

SPEC_COPY = "spec.yaml"


@dataclass(frozen=True)
class PolicyJob:
    """One policy: ``task`` trained with ``method`` on its first ``n_demos`` demonstrations."""

    task: TaskEntry
    method: str
    n_demos: int

    @property
    def id(self) -> str:
        return f"{self.task.key}:{self.method}:n{self.n_demos}"

    def folder(self, out: Path) -> Path:
        return out / "policies" / self.task.key / f"{self.method}_n{self.n_demos}"


@dataclass(frozen=True)
class TrialJob:
    """One evaluation trial of ``policy`` on ``task`` (a variant of its task, or itself)."""

    policy: PolicyJob
    task: TaskEntry
    variant: str | None
    region: str
    layout_seed: int

    @property
    def id(self) -> str:
        return f"{self.policy.id}:{self.task.key}:{self.region}:{self.layout_seed}"


@dataclass
class Plan:
    """Every job of a spec: ``demos`` (task key -> (task, episodes)), ``policies``, ``trials``."""

    demos: dict[str, tuple[TaskEntry, int]] = field(default_factory=dict)
    policies: list[PolicyJob] = field(default_factory=list)
    trials: list[TrialJob] = field(default_factory=list)


def plan_jobs(spec: ExperimentSpec) -> Plan:
    """The jobs of ``spec``, in a fixed order (the same spec gives the same ids)."""
    plan = Plan()
    for task in spec.tasks:
        for method in spec.methods:
            for n in sorted(set(spec.demonstrations.counts)):
                policy = PolicyJob(task, method, n)
                plan.policies.append(policy)
                plan.trials += [TrialJob(policy, task, None, region, seed)
                                for region, layouts in spec.regions.items()
                                for seed in layouts.layouts]
    block = spec.object_invariance
    if block is not None:
        for method in spec.invariance_methods():
            policy = PolicyJob(block.task, method, block.demonstrations)
            if policy not in plan.policies:
                plan.policies.append(policy)
            for variant in block.variants:
                task = TaskEntry(task=block.task.task,
                                 params={**block.task.params, block.param: variant})
                plan.trials += [TrialJob(policy, task, variant, block.region, seed)
                                for seed in range(block.first_layout,
                                                  block.first_layout + block.trials)]
    plan.trials = list({t.id: t for t in plan.trials}.values())  # a grid trial may recur
    for policy in plan.policies:
        most = max(plan.demos.get(policy.task.key, (None, 0))[1], policy.n_demos)
        plan.demos[policy.task.key] = (policy.task, most)
    return plan


def _record_units(spec: ExperimentSpec, plan: Plan, out: Path, done: set[str]) -> tuple[list, list]:
    from hitl_study.experiments.training import policy_config

    camera = policy_config(spec.training, spec.methods[0]).camera_size
    demos = spec.demonstrations
    jobs = [(task, n) for key, (task, n) in plan.demos.items() if key not in done]
    units = [{"task": task.task, "task_params": dict(task.params),
              "out": str(out / "demos" / task.key), "episodes": n,
              "first_layout": demos.first_layout, "region": demos.region, "frames": demos.frames,
              "attempts_per_episode": demos.attempts_per_episode, "timeout_s": demos.timeout_s,
              "camera_size": camera} for task, n in jobs]
    return jobs, units


def _train_units(spec: ExperimentSpec, plan: Plan, out: Path, done: set[str]) -> tuple[list, list]:
    from hitl_study.experiments.training import DEMOS_FILE, policy_config

    training = spec.training
    jobs = [p for p in plan.policies if p.id not in done]
    units = [{"config": policy_config(training, p.method).to_dict(),
              "demos": str(out / "demos" / p.task.key / DEMOS_FILE), "out": str(p.folder(out)),
              "n_demos": p.n_demos, "steps": training.steps, "seed": training.seed,
              "time_budget_s": training.time_budget_s, "threads": training.threads}
             for p in jobs]
    return jobs, units


def _trial_units(spec: ExperimentSpec, plan: Plan, store, done: set[str]) -> tuple[list, list]:
    jobs = [t for t in plan.trials if t.id not in done]
    evaluator = spec.evaluator.model_dump()
    units = [{"trial_id": t.id, "policy_id": t.policy.id, "method": t.policy.method,
              "n_demos": t.policy.n_demos, "train_task": t.policy.task.key, "task": t.task.task,
              "task_params": dict(t.task.params), "variant": t.variant, "region": t.region,
              "layout_seed": t.layout_seed, "checkpoint": store.policy_path(t.policy.id),
              "evaluator": evaluator} for t in jobs]
    return jobs, units


def run_experiment(spec: ExperimentSpec, spec_text: str, out: str | Path, *,
                   backend: str = "local", jobs: int = 1, address: str | None = None,
                   show_progress: bool = True, log: Callable[[str], None] = print) -> dict:
    """Run (or resume) every job of ``spec`` into ``out``.

    Parameters
    ----------
    spec : ExperimentSpec
        From :func:`~hitl_study.experiments.spec.load_experiment`.
    spec_text : str
        The spec file's text, copied to ``<out>/spec.yaml``.
    out : str or Path
        The experiment directory (``results.sqlite``, ``demos/``, ``policies/``).
    backend, jobs, address
        Where the units run (:func:`~hitl_study.workflows.backends.run_units`); with a Ray
        cluster, ``out`` must be on a file system every node sees.
    show_progress : bool
    log : callable
        One line per stage.

    Returns
    -------
    dict
        Per stage (``demos``, ``policies``, ``trials``): ``jobs``, ``skipped`` (done before),
        ``ran``.
    """
    from hitl_study.atomic import write_text_atomic
    from hitl_study.experiments.store import ExperimentStore
    from hitl_study.workflows.backends import run_units

    out = Path(out)
    plan = plan_jobs(spec)
    summary: dict = {}
    with ExperimentStore(out) as store:
        store.claim(spec.model_dump_json(), spec.experiment)
        write_text_atomic(out / SPEC_COPY, spec_text)
        stages = (("demos", "demonstrations", "demonstrations",
                   lambda done: _record_units(spec, plan, out, done), _commit_demos),
                  ("policies", "policies", "training", lambda done: _train_units(spec, plan, out, done),
                   _commit_policy),
                  ("trials", "trials", "evaluation trials",
                   lambda done: _trial_units(spec, plan, store, done), _commit_trial))
        for name, table, label, make_units, commit in stages:
            done = store.done(table)
            pending, units = make_units(done)
            total = len(pending) + len(done)
            log(f"{label}: {total} jobs, {len(done)} done before, {len(units)} to run")
            run_units(_unit_function(name), units, backend=backend, jobs=jobs, address=address,
                      description=label, show_progress=show_progress,
                      on_result=lambda i, result: commit(store, pending[i], result))
            summary[name] = {"jobs": total, "skipped": len(done), "ran": len(units)}
    return summary


def _unit_function(stage: str):
    """The unit function of a stage (module-level: Ray and worker processes pickle it)."""
    from hitl_study.experiments.evaluation import evaluate_unit
    from hitl_study.experiments.training import record_unit, train_unit

    return {"demos": record_unit, "policies": train_unit, "trials": evaluate_unit}[stage]


def _commit_demos(store, job: tuple, result: dict) -> None:
    task, _ = job
    store.add_demonstrations({"task_key": task.key, **result})


def _commit_policy(store, job: PolicyJob, result: dict) -> None:
    store.add_policy({C.POLICY_ID: job.id, C.TRAIN_TASK: job.task.key, C.METHOD: job.method,
                      C.N_DEMOS: job.n_demos, **result})


def _commit_trial(store, job: TrialJob, result: dict) -> None:
    store.add_trial(result["row"], result["queries"])


__all__ = ["Plan", "PolicyJob", "TrialJob", "plan_jobs", "run_experiment"]
