# The table as the recording's scene file gives it: objects in the arm's base frame (m).
scenario: Candle
task: A robot arm carries a cup of coffee from its start pose to its goal pose.
table_top: -0.05
objects:
- name: candle
  xyz: [0.5, 0.05, 0.1]
- name: fruit bowl
  xyz: [0.75, -0.35, 0.0]
- name: notebook
  xyz: [0.3, -0.45, -0.04]
