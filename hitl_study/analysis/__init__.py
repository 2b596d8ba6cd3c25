"""Analysis of a study's exported tables: repeated-measures statistics, table, figures, report.

Reads only the exports (trials.csv, scores.csv, provenance.json). Entry points:
:func:`hitl_study.analysis.pipeline.run_analysis` (files -> OUT, what ``hitl-study analyze`` calls),
:func:`~hitl_study.analysis.pipeline.analyze` and :func:`~hitl_study.analysis.pipeline.run_statistics`
(tables -> results), :class:`~hitl_study.analysis.spec.AnalysisSpec` (the spec; its defaults are the
HITL-D study's analysis), :func:`~hitl_study.analysis.spec_protocol.spec_from_protocol` (a spec from
a protocol), :func:`~hitl_study.analysis.power_run.run_power` (power analysis by simulation,
``hitl-study power``) and :func:`~hitl_study.analysis.example.make_example_study`.
Submodules are imported explicitly so that importing the package stays cheap.
"""
