# A held-out scene (issue #30; never tuned on, reported apart): the robot's body should keep
# a little away from a fish tank, a mild wish within 0.6 m, so the plan for the distance to
# the goal alone already scores fairly well in the training scene and a judge could stop
# before the preference is learned (difficulty e).
kind: mobile
domain: Spot
scenario: FishTank
task: A legged robot with an arm walks through a room from its start pose to its goal pose.
relevance: 0.97
objects:
  fish_tank: {color: cyan, position: [-0.2, 0.1, 1.0], region: [[-1.0, 1.0], [-0.8, 0.8]]}
  umbrella_stand: {color: black, position: [1.5, 1.2, 0.6]}
  shoe_rack: {color: tan, position: [-1.5, -1.2, 0.4]}
  radiator: {color: white, position: [1.6, -0.9, 0.7]}
safe_zone: [[-2.0, 2.0], [-1.5, 1.5]]
shift_objects: [fish_tank]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: robot_xy_proximity, object: fish_tank, radius: 0.6, weight: -2.0}
