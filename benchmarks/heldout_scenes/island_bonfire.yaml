# A held-out scene (issue #30; never tuned on, reported apart): the agent should pass within
# warming distance of a bonfire, anywhere within 2.5 cells (difficulty b, a wide attraction:
# coming near it is what counts, stepping on its cell is not asked for and must not be learned).
domain: Island
scenario: Bonfire
task: An agent on an island walks to the goal.
moves: 8
map: |
  . . . . .
  . . F . .
  . . . . .
  . . . . .
  S . . . G
legend:
  S: start
  G: goal
  F: bonfire
objects:
  bonfire: {color: orange}
  driftwood: {color: brown}
  crab: {color: red}
distractors:
  driftwood: 1
  crab: 1
shift_object: bonfire
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: proximity, object: bonfire, radius: 2.5, weight: 3.0}
