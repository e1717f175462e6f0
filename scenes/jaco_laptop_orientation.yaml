# JACO with two missing features: keep the cup off the laptop's airspace, and keep it upright.
kind: arm
domain: JACO
scenario: Laptop+Orientation
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
iterative: true     # several missing features: the iterative figure, not Table 1
objects:
  table: {color: brown, position: [0.0, 0.0, 0.625]}
  laptop: {color: gray, position: [-0.1, 0.0, 0.635], region: [[-0.4, 0.25], [-0.4, 0.4]]}
  human: {color: tan, position: [-0.4, 0.7, 0.9], region: [[-0.6, 0.2], [0.6, 0.8]]}
shift_objects: [laptop]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: xy_proximity, object: laptop, radius: 0.3, weight: -10.0}
  - {feature: tilt, object: z, weight: -3.0}
