# A held-out scene (issue #30; never tuned on, reported apart): a hot baking sheet lies on a
# cooling rack, the two at the same height and place in the training scene (difficulty a);
# the cup should come no nearer the sheet than 0.3 m. The Object shift moves the sheet off
# the rack, which tells the two apart.
kind: arm
domain: JACO
scenario: BakingSheet
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
objects:
  table: {color: brown, position: [0.0, 0.0, 0.625]}
  laptop: {color: gray, position: [-0.45, 0.5, 0.635]}
  human: {color: tan, position: [0.35, -0.85, 0.9]}
  cooling_rack: {color: black, position: [-0.05, -0.1, 0.66]}
  baking_sheet: {color: orange, position: [-0.05, -0.1, 0.675], region: [[-0.4, 0.3], [-0.45, 0.45]]}
shift_objects: [baking_sheet]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - {feature: proximity, object: baking_sheet, radius: 0.3, weight: -12.0}
