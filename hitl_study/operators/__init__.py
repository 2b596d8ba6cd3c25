"""Simulated participants, their form answers, and the scripted demonstrator.

Importing this package registers nothing; it imports the controllers and tasks it drives.
"""

from hitl_study.operators.params import ParticipantParams, draw_participant, participant_seed
from hitl_study.operators.participant import JOYSTICK_AXES, SimulatedParticipant
from hitl_study.operators.respondent import SimulatedRespondent, experience_badness

__all__ = [
    "JOYSTICK_AXES", "ParticipantParams", "SimulatedParticipant", "SimulatedRespondent",
    "draw_participant", "experience_badness", "participant_seed",
]
