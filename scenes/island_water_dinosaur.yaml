# Island with two missing features: drink at the water and keep clear of the dinosaur.
domain: Island
scenario: Water+Dinosaur
task: An agent on an island walks to the goal.
iterative: true     # several missing features: the iterative figure, not Table 1
# Both preferences must matter in every scene drawn; on this map a goal shift where they do
# leaves a learner missing one at 0.92 or more, so the bar is higher than the default 0.9.
relevance: 0.96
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
