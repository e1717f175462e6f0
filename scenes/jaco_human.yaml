# JACO: carry the cup to the goal; the person also wants the robot to keep the cup away from the person.
kind: arm
domain: JACO
scenario: Human
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
objects:
  table: {color: brown, position: [0.0, 0.0, 0.625]}
  laptop: {color: gray, position: [-0.1, 0.0, 0.635], region: [[-0.4, 0.25], [-0.4, 0.4]]}
  human: {color: tan, position: [-0.4, 0.7, 0.9], region: [[-0.6, 0.2], [0.6, 0.8]]}
shift_objects: [human]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: xy_proximity, object: human, radius: 0.4, weight: -10.0}
