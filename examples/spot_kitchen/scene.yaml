# The kitchen as a perception pipeline described it: names, top centres (m).
scenario: Kitchen
task: A legged robot with an arm walks through a kitchen from its start pose to its goal pose.
objects:
- name: watering can
  xyz: [0.35, 0.95, 0.31]
- name: plant pot
  xyz: [-1.3, -0.9, 0.42]
- name: apple
  xyz: [1.2, -1.0, 0.79]
- name: towel
  xyz: [1.45, -0.7, 0.77]
- name: textbook
  xyz: [-0.2, -1.2, 0.8]
