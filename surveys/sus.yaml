# System Usability Scale (Brooke 1996): ten items, 1 (strongly disagree) .. 5 (strongly agree).
# Score: odd items contribute x - 1, even items 5 - x; the sum times 2.5 gives 0..100.
# The even (negatively worded) items are marked `reverse: true`, so their per-item score is 6 - x.
name: sus
title: System Usability Scale
instructions: >-
  For each statement, choose how strongly you agree or disagree with it, from 1 (strongly
  disagree) to 5 (strongly agree). Answer every item; if you are not sure, choose 3.
reference: >-
  Brooke, J. (1996). SUS: a "quick and dirty" usability scale. In P. W. Jordan, B. Thomas,
  B. A. Weerdmeester & I. L. McClelland (Eds.), Usability Evaluation in Industry (pp. 189-194).
  London: Taylor & Francis.
scoring: sus

templates:
  agree5: &agree5
    type: likert
    points: 5
    anchors:
      1: Strongly disagree
      5: Strongly agree

items:
  - {<<: *agree5, id: sus1, question: I think that I would like to use this system frequently.}
  - {<<: *agree5, id: sus2, reverse: true, question: I found the system unnecessarily complex.}
  - {<<: *agree5, id: sus3, question: I thought the system was easy to use.}
  - {<<: *agree5, id: sus4, reverse: true, question: I think that I would need the support of a technical person to be able to use this system.}
  - {<<: *agree5, id: sus5, question: I found the various functions in this system were well integrated.}
  - {<<: *agree5, id: sus6, reverse: true, question: I thought there was too much inconsistency in this system.}
  - {<<: *agree5, id: sus7, question: I would imagine that most people would learn to use this system very quickly.}
  - {<<: *agree5, id: sus8, reverse: true, question: I found the system very cumbersome to use.}
  - {<<: *agree5, id: sus9, question: I felt very confident using the system.}
  - {<<: *agree5, id: sus10, reverse: true, question: I needed to learn a lot of things before I could get going with this system.}
