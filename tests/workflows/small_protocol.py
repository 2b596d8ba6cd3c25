"""The smallest protocol the simulate tests use: two methods, one screwdriver trial each, 6 s
timeout (a session takes a few seconds here)."""

from __future__ import annotations

PROTOCOL_TEXT = (
    "study: simulate_test\nmethods: [{controller: cartesian}, {controller: point_and_go}]\n"
    "tasks: [{task: screwdriver}]\ntrials_per_block: 1\nfamiliarization_s: 0\n"
    "trial_timeout_s: 6\nforms: {after_block: [likert_teleop]}\n")
