# Spot: carrying a wet rag to the bin, the robot should keep its hand away from above the textbook.
kind: mobile
domain: Spot
scenario: ThrowAwayRag
task: A legged robot with an arm walks through a room from its start pose to its goal pose.
objects:
  watering_can: {color: green, position: [1.4, -1.1, 0.3]}
  plant_pot: {color: brown, position: [-1.2, 1.0, 0.4]}
  apple: {color: red, position: [0.9, 1.1, 0.78]}
  towel: {color: white, position: [1.1, 1.2, 0.76]}
  textbook: {color: blue, position: [0.0, 0.0, 0.79], region: [[-1.0, 1.0], [-0.8, 0.8]]}
safe_zone: [[-2.0, 2.0], [-1.5, 1.5]]
shift_objects: [textbook]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: hand_xy_proximity, object: textbook, radius: 0.5, weight: -10.0}
