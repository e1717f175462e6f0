# A held-out scene (issue #30; never tuned on, reported apart): the cup must not pass within
# 0.22 m (horizontally) of a hot teapot, and a sugar bowl stands right beside it, so in the
# training scene the teapot and the sugar bowl explain the demonstrations alike (difficulty d,
# a confound). The Object shift moves the teapot alone, which breaks it.
kind: arm
domain: JACO
scenario: Teapot
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
objects:
  table: {color: brown, position: [0.0, 0.0, 0.625]}
  laptop: {color: gray, position: [0.3, -0.55, 0.635]}
  human: {color: tan, position: [-0.5, 0.85, 0.9]}
  teapot: {color: white, position: [-0.1, 0.1, 0.78], region: [[-0.4, 0.3], [-0.45, 0.45]]}
  sugar_bowl: {color: pink, position: [-0.02, 0.16, 0.7]}
shift_objects: [teapot]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: xy_proximity, object: teapot, radius: 0.22, weight: -15.0}
