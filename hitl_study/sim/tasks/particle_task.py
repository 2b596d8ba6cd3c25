"""What pour and scoop share: a load of particles that starts in one container and may spill.

A subclass names the particles (:attr:`ParticleTask.particle_spec`, their segmentation prompt) and
the container they start in; this base creates them, packs them into it at every layout, keeps the
spill count and turns too many spills into the required reset ``spilled``
(docs/stage2_tasks.md, "Particles").
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from hitl_study.sim.particles import ParticleSpec, Particles, SpillTracker, packed_in_cylinder
from hitl_study.sim.tasks.base import Task
from hitl_study.sim.world import SegmentTarget, World

FLOOR = 0.008  # the containers' floor thickness (shapes.hollow_cylinder's default)


class ParticleTask(Task):
    """A task whose load of particles (water, beans) starts packed in ``source``.

    Notes
    -----
    Subclasses set ``particle_spec``, ``particle_key`` and ``particle_prompt`` (the segmentation
    prompt's key and text), ``source`` (the container object) and ``source_radius_m`` (the radius
    the load is packed within); they implement ``_forget`` (their per-layout state) and call
    :meth:`_create_particles` from ``_create``.
    """

    particle_spec: ClassVar[ParticleSpec]
    particle_key: ClassVar[str] = ""
    particle_prompt: ClassVar[str] = ""
    source: ClassVar[str] = ""
    source_radius_m: ClassVar[float] = 0.0

    def __init__(self, reset_on_drop: bool, stuck_after_s: float, enough_fraction: float,
                 spill_limit: int, particle_count: int) -> None:
        super().__init__(reset_on_drop, stuck_after_s)
        self.enough_fraction = enough_fraction
        self.spill_limit = spill_limit
        self.particle_count = particle_count
        self.particles: Particles | None = None
        self.spills = SpillTracker(particle_count)

    def _create_particles(self, client: int) -> None:
        self.particles = Particles(client, self.particle_spec, self.particle_count)

    def _forget(self) -> None:
        """Reset what a subclass tracks over a trial (called at every layout)."""

    def build(self, world: World, seed: int = 0, region: str = "id") -> dict[str, dict]:
        layout = super().build(world, seed, region)
        world.prompts[self.particle_key] = [SegmentTarget(b) for b in self.particles.ids]
        source = np.array(layout[self.source]["position"])
        rng = np.random.default_rng([seed, 1])  # its own stream: the layout's draws stay put
        self.particles.place(packed_in_cylinder(self.particle_count, self.particle_spec.radius,
                                                self.source_radius_m, source[2] + FLOOR,
                                                source[:2], rng))
        self.spills.reset()
        self._forget()
        return layout

    def segmentation_prompts(self) -> dict[str, str]:
        prompts = super().segmentation_prompts()
        prompts[self.particle_key] = self.particle_prompt
        return prompts

    def _required_reset(self) -> str | None:
        reason = super()._required_reset()
        if reason is None and self.spills.n_spilled > self.spill_limit:
            return "spilled"
        return reason
