"""Workflows: what one command does, wired from the layers below it.

A *workflow* joins the pure study core (:mod:`hitl_study.study`: protocol, counterbalancing,
runner, store, export) to the parts that move and decide: the simulation (:mod:`hitl_study.sim`),
the controllers (:mod:`hitl_study.control`), the input devices (:mod:`hitl_study.devices`), the
models of people (:mod:`hitl_study.operators`) and the policies (:mod:`hitl_study.policy`). Each
module here serves one command or a few related ones, and a command in
:mod:`hitl_study.commands` parses its options, calls one function from here and prints:

- :mod:`~hitl_study.workflows.sim_apparatus`: the PyBullet apparatus the session runner drives;
- :mod:`~hitl_study.workflows.checkpoints`: the policy checkpoints controllers name, found on
  disk, loaded and checked;
- :mod:`~hitl_study.workflows.session`: ``run``, one participant's session with a person, a
  keyboard or gamepad, or the core's stand-in;
- :mod:`~hitl_study.workflows.simulation`: ``simulate``, whole sessions with simulated participants;
- :mod:`~hitl_study.workflows.validate`, :mod:`~hitl_study.workflows.calibration`:
  ``validate-participants`` and its calibration report;
- :mod:`~hitl_study.workflows.recording`, :mod:`~hitl_study.workflows.train_all`: ``record-demos``
  and ``train-all``.
- :mod:`~hitl_study.workflows.bench`, :mod:`~hitl_study.workflows.demo_bench`,
  :mod:`~hitl_study.workflows.study_bench`: ``bench``'s trials, demos and study sections.

Nothing below imports this package (``tests/test_layers.py``); importing it loads nothing heavy,
each module imports PyBullet or torch itself when it needs them.
"""
