# The scene as the recording gives it: objects in the arm's base frame (m).
scenario: Table
task: A robot arm carries a cup of coffee from one side of the table to the other.
table_top: -0.05
objects:
- name: fruit bowl
  xyz: [0.78, 0.1, 0.02]
- name: plant
  xyz: [0.28, -0.12, 0.12]
