# Two missing preferences, one written as code: the cup stays upright while it is above the
# laptop (as in jaco_upright_over_laptop.yaml), and it does not pass over or beside the person
# at the table, who stands nearer the cup's ways than in jaco_human.yaml.
kind: arm
domain: JACO
scenario: UprightOverLaptop+Human
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
iterative: true     # several missing features: the iterative figure, not Table 1
objects:
  table: {color: brown, position: [0.0, 0.0, 0.625]}
  laptop: {color: gray, position: [-0.1, 0.0, 0.635], region: [[-0.4, 0.25], [-0.4, 0.4]]}
  human: {color: tan, position: [-0.3, 0.5, 0.9], region: [[-0.6, 0.2], [0.4, 0.6]]}
shift_objects: [laptop, human]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - kind: authored
    label: tilt over the laptop
    description: how far the cup tilts from upright while it is above the laptop
    weight: -10.0
    code: |
      import numpy as np


      def feature(states, scene):
          """1 - (the cup's up axis . world up) within 0.3 m of the laptop, else 0."""
          laptop = [o["position"] for o in scene["objects"] if o["type"] == "laptop"][0]
          cup = states[:, 88:91]
          over = np.linalg.norm(cup[:, :2] - np.asarray(laptop)[:2], axis=1) < 0.3
          rotation = states[:, 61:70].reshape(-1, 3, 3)
          return over * (1.0 - rotation[:, 2, 2])
  - {feature: xy_proximity, object: human, radius: 0.4, weight: -10.0}
