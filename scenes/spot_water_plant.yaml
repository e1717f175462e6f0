# Spot: the robot should hold its hand at a watering height above the plant pot, whatever the pot's height.
kind: mobile
domain: Spot
scenario: WaterPlant
task: A legged robot with an arm walks through a room from its start pose to its goal pose.
objects:
  watering_can: {color: green, position: [1.4, -1.1, 0.3]}
  plant_pot: {color: brown, position: [0.0, 0.3, 0.4], heights: [0.25, 0.7]}
  apple: {color: red, position: [0.9, 1.1, 0.78]}
  towel: {color: white, position: [1.1, 1.2, 0.76]}
  textbook: {color: blue, position: [0.7, 1.0, 0.79]}
safe_zone: [[-2.0, 2.0], [-1.5, 1.5]]
shift_objects: [plant_pot]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: hand_height_above, object: plant_pot, radius: 0.3, weight: -3.0}
