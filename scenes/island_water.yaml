# Island: on the way to the goal the agent should stop to drink at the water.
domain: Island
scenario: Water
task: An agent on an island walks to the goal.
moves: 8
map: |
  . . W . .
  . . . . .
  S . . . G
  . . . . .
  . . . . .
legend:
  S: start
  G: goal
  W: water
objects:
  water: {color: blue}
  tree: {color: green}
  ball: {color: red}
distractors:
  tree: 1
  ball: 1
shift_object: water
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: "on", object: water, weight: 15.0}
