# A held-out scene (issue #30; never tuned on, reported apart): a tray stands on a serving
# cart, its top 2 cm above the cart's (difficulty a: two objects at the same height, one on
# the other); the robot should bring its hand close to the tray on its way, ready to pick it
# up. The Object shift takes the tray off the cart, to another place and height.
kind: mobile
domain: Spot
scenario: TrayOnCart
task: A legged robot with an arm walks through a room from its start pose to its goal pose.
objects:
  serving_cart: {color: gray, position: [0.4, 0.3, 0.8]}
  tray: {color: silver, position: [0.4, 0.3, 0.82], region: [[-1.2, 1.2], [-1.0, 1.0]], heights: [0.45, 1.1]}
  coat_rack: {color: brown, position: [-1.6, 1.2, 1.7]}
  vase: {color: blue, position: [1.5, -1.1, 0.55]}
safe_zone: [[-2.0, 2.0], [-1.5, 1.5]]
shift_objects: [tray]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: hand_distance, object: tray, weight: -1.5}
