# GridRobot: a kitchen robot walks to the goal; the user wants it to keep away from the stove.
domain: GridRobot
scenario: Stove
task: A household robot walks across the kitchen to the goal.
moves: 8
map: |
  . . . . .
  . . . . .
  S . X . G
  . . . . .
  . . . . .
legend:
  S: start
  G: goal
  X: stove
objects:
  stove: {color: red}
  ball: {color: blue}
  plant: {color: green}
distractors:
  ball: 1
  plant: 1
shift_object: stove
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: proximity, object: stove, radius: 1.5, weight: -4.0}
