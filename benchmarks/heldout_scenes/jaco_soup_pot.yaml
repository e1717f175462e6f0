# A held-out scene (issue #30; never tuned on, reported apart): the cup should travel 0.18 m
# above the rim of a soup pot on the table, not higher and not lower (difficulty c, a height
# preference: the arm's low and high poses also tilt the cup differently, and in some training
# scenes the cup's tilt over the set goes with this height, so a tilt feature could be taken
# for it). The Object shift moves the pot in the plane, at its height (the arm's shifts keep
# an object's z): what was learned must not hang on where the pot stands.
kind: arm
domain: JACO
scenario: SoupPot
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
objects:
  table: {color: brown, position: [0.0, 0.0, 0.625]}
  laptop: {color: gray, position: [-0.45, -0.45, 0.635]}
  human: {color: tan, position: [0.3, 0.85, 0.9]}
  soup_pot: {color: silver, position: [0.05, -0.2, 0.8], region: [[-0.4, 0.3], [-0.45, 0.45]]}
  ladle: {color: black, position: [0.2, 0.25, 0.65]}
shift_objects: [soup_pot]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: height_above, object: soup_pot, radius: 0.18, weight: -5.0}
