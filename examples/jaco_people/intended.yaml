# What each simulated person wanted, in the learner's words: the loop found it when one
# of these features enters its reward with this sign. Read only by the check stage.
Laptop:
  said: keep the cup from passing over the laptop
  found_by:
  - kind: xy_proximity
    object: laptop
    sign: -1
  - kind: xy_distance
    object: laptop
    sign: 1
Table:
  said: keep the cup low over the table
  found_by:
  - kind: z_distance
    object: table
    sign: -1
  - kind: height_above
    object: table
    sign: -1
Person:
  said: keep the cup away from the person
  found_by:
  - kind: distance
    object: person
    sign: 1
  - kind: proximity
    object: person
    sign: -1
  - kind: xy_distance
    object: person
    sign: 1
  - kind: xy_proximity
    object: person
    sign: -1
