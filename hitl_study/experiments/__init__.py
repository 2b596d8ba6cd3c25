"""Generalization experiments: success against the number of demonstrations, in and out of
distribution, and object invariance (``hitl-study experiment``; docs/experiments.md).

A workflow-level package (docs/architecture.md, "Layers"): it wires the simulation, the
policies and the simulated participants together, like :mod:`hitl_study.workflows`:

- :mod:`~hitl_study.experiments.spec`: the YAML spec, validated with file:line:key errors;
- :mod:`~hitl_study.experiments.jobs`: the job graph (demonstrations, policies, trials) and the
  resumable run over it;
- :mod:`~hitl_study.experiments.training`, :mod:`~hitl_study.experiments.evaluation`: the units
  of work of each stage;
- :mod:`~hitl_study.experiments.store`: the SQLite results store;
- :mod:`~hitl_study.experiments.report`, :mod:`~hitl_study.experiments.report_figures`,
  :mod:`~hitl_study.experiments.diagnostics`: the success table, the tests, the figures and
  ``report.html``.

Importing it loads neither PyBullet nor torch; each unit imports them when it runs.
"""
