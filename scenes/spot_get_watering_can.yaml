# Spot: on its way to the goal the robot should stop beside the watering can, ready to grasp it.
kind: mobile
domain: Spot
scenario: GetWateringCan
task: A legged robot with an arm walks through a room from its start pose to its goal pose.
objects:                  # positions are each object's top centre (m); clutter included
  watering_can: {color: green, position: [0.6, -0.9, 0.3], region: [[-1.5, 1.5], [-1.2, 1.2]]}
  plant_pot: {color: brown, position: [-1.2, 1.0, 0.4]}
  apple: {color: red, position: [0.9, 1.1, 0.78]}
  towel: {color: white, position: [1.1, 1.2, 0.76]}
  textbook: {color: blue, position: [0.7, 1.0, 0.79]}
safe_zone: [[-2.0, 2.0], [-1.5, 1.5]]
shift_objects: [watering_can]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: robot_xy_distance, object: watering_can, weight: -2.0}
