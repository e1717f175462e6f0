# Island with two missing features: drink at the water and keep clear of the dinosaur.
domain: Island
scenario: Water+Dinosaur
task: An agent on an island walks to the goal.
moves: 8
map: |
  . . W . .
  . . . D .
  S . . . G
  . . . . .
  . . . . .
legend:
  S: start
  G: goal
  W: water
  D: dinosaur
objects:
  water: {color: blue}
  dinosaur: {color: purple}
  tree: {color: green}
distractors:
  tree: 1
shift_object: water
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: "on", object: water, weight: 15.0}
  - {feature: proximity, object: dinosaur, radius: 1.5, weight: -4.0}
