# The scene as the recording gives it: objects in the arm's base frame (m).
scenario: Laptop
task: A robot arm carries a cup of coffee across a desk.
table_top: -0.05
objects:
- name: laptop
  xyz: [0.5, 0.0, -0.03]
- name: mug
  xyz: [0.82, -0.32, 0.02]
- name: book
  xyz: [0.22, 0.36, -0.03]
