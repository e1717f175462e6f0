# A preference written as code (no kind of the vocabulary expresses it): a household robot
# crosses the living room and should not walk between the sofa and the TV, through the line of
# sight of whoever watches (nor climb onto either). The cells that count lie on the segment
# from the sofa to the TV, ends included; wherever the TV is moved, the segment moves with it.
domain: GridRobot
scenario: TV
task: A household robot walks across the living room to the goal.
moves: 8
map: |
  . . . . .
  . . T . .
  S . . . G
  . . F . .
  . . . . .
legend:
  S: start
  G: goal
  T: tv
  F: sofa
objects:
  tv: {color: black}
  sofa: {color: red}
  lamp: {color: yellow}
distractors:
  lamp: 1
shift_object: tv
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - kind: authored
    label: between the sofa and the TV
    description: whether the robot stands on or between the sofa and the TV, in the line of sight
    weight: -25.0
    code: |
      import numpy as np


      def feature(states, scene):
          """1 on a cell of the segment from the sofa to the TV (both ends too), else 0."""
          def where(kind):
              return np.array(
                  [o["position"] for o in scene["objects"] if o["type"] == kind][0], dtype=float
              )

          sofa, tv = where("sofa"), where("tv")
          span = tv - sofa
          t = (states - sofa) @ span / (span @ span)
          nearest = sofa + np.clip(t, 0.0, 1.0)[:, None] * span
          off = np.linalg.norm(states - nearest, axis=1)
          return ((t >= 0.0) & (t <= 1.0) & (off < 0.5)).astype(float)
