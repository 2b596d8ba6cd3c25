# The HITL-D user study's 7-point Likert items, given after each method x task block.
# Anchors: 1 = least favorable .. 7 = most favorable. An item worded negatively can say
# `reverse: true` (scored 8 - x); both the raw and the scored value are stored.
name: likert_teleop
title: Teleoperation questionnaire
instructions: >-
  Please rate the control method you just used on each question, from 1 (least favorable)
  to 7 (most favorable).
reference: Stage-1 HITL-D user study (docs/study.md).
scoring: per_item

# Settings shared by the items: each item merges them in with `<<: *likert7`.
templates:
  likert7: &likert7
    type: likert
    points: 7
    anchors:
      1: Least favorable
      4: Neutral
      7: Most favorable

items:
  - <<: *likert7
    id: Confidence
    label: Confidence
    question: How confident are you in using the teleoperation mapping?
  - <<: *likert7
    id: Easier
    label: Easier
    question: How easy was completing the task with this method?
  - <<: *likert7
    id: Independence
    label: Independence
    question: How independently do you feel you can control the robot?
  - <<: *likert7
    id: Intuitive
    label: Intuitive
    question: How intuitive was the system?
  - <<: *likert7
    id: Precision
    label: Precision
    question: How precise were the commands in the system?
  - <<: *likert7
    id: Predictable
    label: Predictable
    question: How predictable was the robot's behavior?
  - <<: *likert7
    id: Undo
    label: Undo
    question: How easy was it to undo mistakes with this system?
