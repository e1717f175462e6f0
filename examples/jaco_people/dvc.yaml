# ALGAE on recordings of simulated people (scripts/make_people_recordings.py): three
# preferences (keep the cup from passing over a laptop, keep it low over the table, keep it away
# from a person), each recorded in three sessions of three demonstrations that move as people do
# (task-space paths through chosen via points, minimum-jerk timing, pauses, an uneven clock,
# other arm configurations), not as the learner's sampler does. import-demos makes each session
# a seed of its scenario; the loop runs as in the main pipeline with demo-rank validation; the
# check stage, the only one that reads intended.yaml, says whether each run found its person's
# preference. Run from the repository root:
#   dvc repro examples/jaco_people/dvc.yaml
# validate-0, summarize and check name iterations 0..3 by hand (DVC has no arithmetic): with
# another K in params.yaml's `loop`, change their lists too.
vars:
  - ../../params.yaml:loop
  - run: examples/jaco_people/run

stages:
  import-demos:
    wdir: ../..
    cmd: >-
      algae import-demos --robot jaco --demos ${run}/demos
      --trajectories examples/jaco_people/laptop/session-0.csv --scene examples/jaco_people/laptop/scene.yaml
      --trajectories examples/jaco_people/laptop/session-1.csv --scene examples/jaco_people/laptop/scene.yaml
      --trajectories examples/jaco_people/laptop/session-2.csv --scene examples/jaco_people/laptop/scene.yaml
      --trajectories examples/jaco_people/table/session-0.csv --scene examples/jaco_people/table/scene.yaml
      --trajectories examples/jaco_people/table/session-1.csv --scene examples/jaco_people/table/scene.yaml
      --trajectories examples/jaco_people/table/session-2.csv --scene examples/jaco_people/table/scene.yaml
      --trajectories examples/jaco_people/person/session-0.csv --scene examples/jaco_people/person/scene.yaml
      --trajectories examples/jaco_people/person/session-1.csv --scene examples/jaco_people/person/scene.yaml
      --trajectories examples/jaco_people/person/session-2.csv --scene examples/jaco_people/person/scene.yaml
    deps:
      - algae
      - stages
      - examples/jaco_people/laptop
      - examples/jaco_people/table
      - examples/jaco_people/person
    params:
      - scenes.sampled_set_size
    outs:
      - ${run}/demos

  init-features:
    wdir: ../..
    cmd: algae init-features --demos ${run}/demos --out ${run}/iter-0/features.parquet
    deps:
      - algae
      - stages
      - ${run}/demos
    params:
      - features
    outs:
      - ${run}/iter-0/features.parquet

  fit-irl:
    foreach: ${loop.fits}
    do:
      wdir: ../..
      cmd: >-
        algae fit-irl --demos ${run}/demos --features ${run}/iter-${item.k}/features.parquet
        --out ${run}/iter-${item.k}/weights.parquet
      deps:
        - algae
        - stages
        - ${run}/demos
        - ${run}/iter-${item.k}/features.parquet
      params:
        - irl
        - sandbox
      outs:
        - ${run}/iter-${item.k}/weights.parquet

  optimize:
    foreach: ${loop.fits}
    do:
      wdir: ../..
      cmd: >-
        algae optimize --demos ${run}/demos --weights ${run}/iter-${item.k}/weights.parquet
        --out ${run}/iter-${item.k}/optimized.parquet
      deps:
        - algae
        - stages
        - ${run}/demos
        - ${run}/iter-${item.k}/weights.parquet
      params:
        - planning
        - sandbox
      outs:
        - ${run}/iter-${item.k}/optimized.parquet

  validate-0:
    wdir: ../..
    cmd: >-
      algae validate --mode demo-rank --demos ${run}/demos --optimized ${run}/iter-0/optimized.parquet
      --weights ${run}/iter-0/weights.parquet --iteration 0
      --out ${run}/iter-0/validation.parquet --verdicts ${run}/iter-0/verdicts.parquet
    deps:
      - algae
      - stages
      - ${run}/demos
      - ${run}/iter-0/optimized.parquet
      - ${run}/iter-0/weights.parquet
    params:
      - validate.rank_fraction
      - sandbox
    outs:
      - ${run}/iter-0/validation.parquet
      - ${run}/iter-0/verdicts.parquet

  validate:
    foreach: ${loop.checks}
    do:
      wdir: ../..
      cmd: >-
        algae validate --mode demo-rank --demos ${run}/demos --optimized ${run}/iter-${item.k}/optimized.parquet
        --weights ${run}/iter-${item.k}/weights.parquet --previous ${run}/iter-${item.prev}/verdicts.parquet
        --iteration ${item.k} --out ${run}/iter-${item.k}/validation.parquet
        --verdicts ${run}/iter-${item.k}/verdicts.parquet
      deps:
        - algae
        - stages
        - ${run}/demos
        - ${run}/iter-${item.k}/optimized.parquet
        - ${run}/iter-${item.k}/weights.parquet
        - ${run}/iter-${item.prev}/verdicts.parquet
      params:
        - validate.rank_fraction
        - sandbox
      outs:
        - ${run}/iter-${item.k}/validation.parquet
        - ${run}/iter-${item.k}/verdicts.parquet

  propose:
    foreach: ${loop.asks}
    do:
      wdir: ../..
      cmd: >-
        algae propose --demos ${run}/demos --weights ${run}/iter-${item.k}/weights.parquet
        --optimized ${run}/iter-${item.k}/optimized.parquet
        --verdicts ${run}/iter-${item.k}/verdicts.parquet --iteration ${item.k}
        --out ${run}/iter-${item.k}/proposals.parquet
      deps:
        - algae
        - stages
        - prompts
        - ${run}/demos
        - ${run}/iter-${item.k}/weights.parquet
        - ${run}/iter-${item.k}/optimized.parquet
        - ${run}/iter-${item.k}/verdicts.parquet
      params:
        - lm
        - irl
        - sandbox
      outs:
        - ${run}/iter-${item.k}/proposals.parquet

  synthesize:
    foreach: ${loop.asks}
    do:
      wdir: ../..
      cmd: >-
        algae synthesize --demos ${run}/demos --proposals ${run}/iter-${item.k}/proposals.parquet
        --weights ${run}/iter-${item.k}/weights.parquet --iteration ${item.k}
        --features-in ${run}/iter-${item.k}/features.parquet
        --features-out ${run}/iter-${item.next}/features.parquet
        --out ${run}/iter-${item.k}/synthesis.parquet
      deps:
        - algae
        - stages
        - prompts
        - ${run}/demos
        - ${run}/iter-${item.k}/proposals.parquet
        - ${run}/iter-${item.k}/weights.parquet
        - ${run}/iter-${item.k}/features.parquet
      params:
        - lm
        - sandbox
      outs:
        - ${run}/iter-${item.next}/features.parquet
        - ${run}/iter-${item.k}/synthesis.parquet

  summarize:
    wdir: ../..
    cmd: >-
      algae summarize --demos ${run}/demos
      --weights ${run}/iter-0/weights.parquet --weights ${run}/iter-1/weights.parquet
      --weights ${run}/iter-2/weights.parquet --weights ${run}/iter-3/weights.parquet
      --validation ${run}/iter-0/validation.parquet --validation ${run}/iter-1/validation.parquet
      --validation ${run}/iter-2/validation.parquet --validation ${run}/iter-3/validation.parquet
      --optimized ${run}/iter-0/optimized.parquet --optimized ${run}/iter-1/optimized.parquet
      --optimized ${run}/iter-2/optimized.parquet --optimized ${run}/iter-3/optimized.parquet
      --out ${run}/summary
    deps:
      - algae
      - stages
      - ${run}/demos
      - ${run}/iter-0/weights.parquet
      - ${run}/iter-1/weights.parquet
      - ${run}/iter-2/weights.parquet
      - ${run}/iter-3/weights.parquet
      - ${run}/iter-0/validation.parquet
      - ${run}/iter-1/validation.parquet
      - ${run}/iter-2/validation.parquet
      - ${run}/iter-3/validation.parquet
      - ${run}/iter-0/optimized.parquet
      - ${run}/iter-1/optimized.parquet
      - ${run}/iter-2/optimized.parquet
      - ${run}/iter-3/optimized.parquet
    outs:
      - ${run}/summary:
          cache: false

  check:
    wdir: ../..
    cmd: >-
      algae check-intended --intended examples/jaco_people/intended.yaml --demos ${run}/demos
      --weights ${run}/iter-0/weights.parquet --weights ${run}/iter-1/weights.parquet
      --weights ${run}/iter-2/weights.parquet --weights ${run}/iter-3/weights.parquet
      --out ${run}/found.md
    deps:
      - algae
      - stages
      - examples/jaco_people/intended.yaml
      - ${run}/demos
      - ${run}/iter-0/weights.parquet
      - ${run}/iter-1/weights.parquet
      - ${run}/iter-2/weights.parquet
      - ${run}/iter-3/weights.parquet
    params:
      - sandbox
    outs:
      - ${run}/found.md:
          cache: false
