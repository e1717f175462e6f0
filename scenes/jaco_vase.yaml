# A scene of our own (no shipped scene has its object or radius): the cup must not pass within
# 15 cm (horizontally) of a tall vase standing on the table.
kind: arm
domain: JACO
scenario: Vase
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
objects:
  table: {color: brown, position: [0.0, 0.0, 0.625]}
  laptop: {color: gray, position: [0.25, -0.5, 0.635]}
  human: {color: tan, position: [-0.4, 0.9, 0.9]}
  vase: {color: blue, position: [-0.15, 0.05, 0.8], region: [[-0.35, 0.15], [-0.3, 0.35]]}
shift_objects: [vase]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: xy_proximity, object: vase, radius: 0.15, weight: -40.0}
