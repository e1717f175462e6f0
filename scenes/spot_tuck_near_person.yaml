# A preference written as code (no kind of the vocabulary expresses it): the robot may swing
# its arm out anywhere, but it keeps the hand close to its body while it walks within 1.2 m of
# a person. What counts is the hand's horizontal reach from the body, only near the person.
kind: mobile
domain: Spot
scenario: TuckNearPerson
task: A legged robot with an arm walks through a room from its start pose to its goal pose.
objects:
  person: {color: tan, position: [0.1, 0.2, 1.7], region: [[-0.9, 0.9], [-0.7, 0.7]]}
  bookshelf: {color: brown, position: [-1.5, 1.2, 1.8]}
  plant: {color: green, position: [1.4, -1.1, 0.6]}
safe_zone: [[-2.0, 2.0], [-1.5, 1.5]]
shift_objects: [person]
preference:
  - {feature: distance, object: goal, weight: -1.0}
  - kind: authored
    label: reach near the person
    description: how far the hand reaches out from the body while the robot is near the person
    weight: -4.0
    code: |
      import numpy as np


      def feature(states, scene):
          """The hand's horizontal reach from the body while the body is within 1.2 m of the
          person, else 0."""
          person = [o["position"] for o in scene["objects"] if o["type"] == "person"][0]
          body, hand = states[:, 0:3], states[:, 3:6]
          near = np.linalg.norm(body[:, :2] - np.asarray(person)[:2], axis=1) < 1.2
          return near * np.linalg.norm(hand[:, :2] - body[:, :2], axis=1)
