# A scene of our own (no shipped scene has its object types or radius): a cleaning robot crosses
# a hall with an oil spill and should keep two cells away from it; a bucket and a mop stand about.
domain: GridRobot
scenario: Spill
task: A cleaning robot drives across the hall to the goal.
moves: 8
map: |
  . . . . .
  S . . . .
  . . O . .
  . . . . G
  . . . . .
legend:
  S: start
  G: goal
  O: oil_spill
objects:
  oil_spill: {color: black}
  bucket: {color: yellow}
  mop: {color: orange}
distractors:
  bucket: 1
  mop: 1
shift_object: oil_spill
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: proximity, object: oil_spill, radius: 2.0, weight: -3.0}
