# The scene as the recording gives it: objects in the arm's base frame (m).
scenario: Person
task: A robot arm carries a cup of coffee past a person sitting at the table.
table_top: -0.05
objects:
- name: person
  xyz: [0.72, 0.05, 0.3]
- name: vase
  xyz: [0.3, 0.05, 0.08]
