# NASA Task Load Index (Hart & Staveland 1988), paper-and-pencil version: six subscales rated
# 0..100 in steps of 5 (21 marks). Performance runs Good (0) -> Poor (100), so a higher rating
# means more workload on every subscale; it is NOT reversed.
# Raw TLX = mean of the six ratings. Weighted TLX (protocol option `weighted: true`): 15 pairwise
# comparisons; weight = times a subscale was chosen; score = sum(weight x rating) / 15. Pair order
# and left/right sides are drawn from the session seed and stored with the answers.
name: nasa_tlx
title: NASA Task Load Index
instructions: >-
  Rate the task you just did on each of the six scales below. Each scale runs from 0 to 100 in
  steps of 5.
reference: >-
  Hart, S. G., & Staveland, L. E. (1988). Development of NASA-TLX (Task Load Index): Results of
  empirical and theoretical research. Advances in Psychology, 52, 139-183. NASA Task Load Index
  (TLX) v1.0 Paper and Pencil Package, NASA Ames Research Center.
scoring: tlx

options:
  weighted:
    default: false
    help: Ask the 15 pairwise comparisons and compute the weighted TLX as well as the raw TLX.

templates:
  rating: &rating
    type: scale
    min: 0
    max: 100
    step: 5

items:
  - <<: *rating
    id: mental
    label: Mental Demand
    low_label: Low
    high_label: High
    question: How mentally demanding was the task?
    definition: >-
      How much mental and perceptual activity was required (e.g., thinking, deciding,
      calculating, remembering, looking, searching, etc.)? Was the task easy or demanding,
      simple or complex, exacting or forgiving?
  - <<: *rating
    id: physical
    label: Physical Demand
    low_label: Low
    high_label: High
    question: How physically demanding was the task?
    definition: >-
      How much physical activity was required (e.g., pushing, pulling, turning, controlling,
      activating, etc.)? Was the task easy or demanding, slow or brisk, slack or strenuous,
      restful or laborious?
  - <<: *rating
    id: temporal
    label: Temporal Demand
    low_label: Low
    high_label: High
    question: How hurried or rushed was the pace of the task?
    definition: >-
      How much time pressure did you feel due to the rate or pace at which the tasks or task
      elements occurred? Was the pace slow and leisurely or rapid and frantic?
  - <<: *rating
    id: performance
    label: Performance
    low_label: Good
    high_label: Poor
    question: How successful were you in accomplishing what you were asked to do?
    definition: >-
      How successful do you think you were in accomplishing the goals of the task set by the
      experimenter (or yourself)? How satisfied were you with your performance in accomplishing
      these goals?
  - <<: *rating
    id: effort
    label: Effort
    low_label: Low
    high_label: High
    question: How hard did you have to work to accomplish your level of performance?
    definition: >-
      How hard did you have to work (mentally and physically) to accomplish your level of
      performance?
  - <<: *rating
    id: frustration
    label: Frustration
    low_label: Low
    high_label: High
    question: How insecure, discouraged, irritated, stressed, and annoyed were you?
    definition: >-
      How insecure, discouraged, irritated, stressed and annoyed versus secure, gratified,
      content, relaxed and complacent did you feel during the task?

comparisons:
  when: weighted
  of: [mental, physical, temporal, performance, effort, frustration]
  question: >-
    Which of these two was the more important contributor to the workload of the task you
    just did?
  place: after
  shuffle: true
