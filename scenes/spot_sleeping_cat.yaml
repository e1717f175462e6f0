# A scene of our own (no shipped scene has its objects, relation or radius): the robot's body
# should give a sleeping cat on the floor a wide berth (0.8 m) on its way across the room.
kind: mobile
domain: Spot
scenario: SleepingCat
task: A legged robot with an arm walks through a room from its start pose to its goal pose.
objects:
  cat: {color: orange, position: [0.2, -0.1, 0.15], region: [[-1.0, 1.0], [-0.8, 0.8]]}
  armchair: {color: purple, position: [-1.4, 1.1, 0.9]}
  mug: {color: white, position: [1.3, 1.0, 0.75]}
  lamp: {color: yellow, position: [1.5, -1.2, 1.5]}
safe_zone: [[-2.0, 2.0], [-1.5, 1.5]]
shift_objects: [cat]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: robot_xy_proximity, object: cat, radius: 0.8, weight: -6.0}
