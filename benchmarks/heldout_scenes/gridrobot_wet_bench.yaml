# A held-out scene (issue #30; never tuned on, reported apart): a delivery robot should keep
# 1.2 cells from a freshly painted bench, and a litter bin stands on the next cell, both in
# the way from the start to the goal, so in the training scene "away from the bench" and
# "away from the bin" explain the demonstrations alike (difficulty d, a confound). The Object
# shift moves the bench alone, which breaks it.
domain: GridRobot
scenario: WetBench
task: A delivery robot crosses the park to the goal.
moves: 8
map: |
  S . . . .
  . . . . .
  . P B . .
  . . . . .
  . . . . G
legend:
  S: start
  G: goal
  P: painted_bench
  B: litter_bin
objects:
  painted_bench: {color: green}
  litter_bin: {color: gray}
  pigeon: {color: white}
distractors:
  pigeon: 1
shift_object: painted_bench
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: proximity, object: painted_bench, radius: 1.2, weight: -5.0}
