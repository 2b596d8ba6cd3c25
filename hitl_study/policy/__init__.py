"""DP3-style diffusion policies for HITL-D / HITL-HGD: configs, modeling, data, training, inference.

Public API (imported lazily by the submodules; torch and diffusers load on first use)::

    from hitl_study.policy.presets import resolve_config, make_config      # "hitl_d:fast", files
    from hitl_study.policy.dataset import write_demonstrations, load_demonstrations
    from hitl_study.policy.observations import hitl_d_observation, hitl_hgd_observation
    from hitl_study.policy.training import train
    from hitl_study.policy.checkpoint import load_policy                  # policy.predict(obs) -> R

See docs/policy.md.
"""
