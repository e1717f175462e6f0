# The ALGAE pipeline for the 2D navigation group (params.yaml: groups.nav2d), one stage per step
# for all its domains, scenarios and seeds (DVC costs ~1-2 s per stage, so stages stay coarse).
#
# Who may read the HIDDEN true reward (data/<group>/hidden/, and the scene specs in scenes/) is
# visible in each stage's deps: collect-demos writes it; validate (oracle mode), evaluate and
# sanity read it, with the test scenes next to it (an Object shift shows which object matters);
# every other stage is a learning stage and never does. tests/test_dvc_pipeline.py checks that.
vars:
  - G: data/nav2d

plots:
  - reports/figures

stages:
  collect-demos:
    cmd: >-
      algae collect-demos --group nav2d --demos ${G}/demos
      --hidden ${G}/hidden/true_reward.parquet --test-scenes ${G}/hidden/test_scenes.parquet
    deps:
      - algae
      - stages
      - scenes
    params:
      - seeds
      - demos
      - scenes
      - groups.nav2d
      - domains
    outs:
      - ${G}/demos
      - ${G}/hidden/true_reward.parquet
      - ${G}/hidden/test_scenes.parquet

  init-features:
    cmd: algae init-features --demos ${G}/demos --out ${G}/iter-0/features.parquet
    deps:
      - algae
      - stages
      - ${G}/demos
    params:
      - features
    outs:
      - ${G}/iter-0/features.parquet

  # ALGAE's loop, unrolled: fit-irl -> optimize -> validate -> propose -> synthesize.
  fit-irl:
    foreach: ${loop.fits}
    do:
      cmd: >-
        algae fit-irl --demos ${G}/demos --features ${G}/iter-${item.k}/features.parquet
        --out ${G}/iter-${item.k}/weights.parquet
      deps:
        - algae
        - stages
        - ${G}/demos
        - ${G}/iter-${item.k}/features.parquet
      params:
        - irl
        - sandbox
      outs:
        - ${G}/iter-${item.k}/weights.parquet

  optimize:
    foreach: ${loop.fits}
    do:
      cmd: >-
        algae optimize --demos ${G}/demos --weights ${G}/iter-${item.k}/weights.parquet
        --out ${G}/iter-${item.k}/optimized.parquet
      deps:
        - algae
        - stages
        - ${G}/demos
        - ${G}/iter-${item.k}/weights.parquet
      params:
        - sandbox
      outs:
        - ${G}/iter-${item.k}/optimized.parquet

  validate-0:
    cmd: >-
      algae validate --demos ${G}/demos --optimized ${G}/iter-0/optimized.parquet
      --weights ${G}/iter-0/weights.parquet --hidden ${G}/hidden/true_reward.parquet
      --iteration 0 --out ${G}/iter-0/validation.parquet --verdicts ${G}/iter-0/verdicts.parquet
    deps:
      - algae
      - stages
      - ${G}/demos
      - ${G}/iter-0/optimized.parquet
      - ${G}/iter-0/weights.parquet
      - ${G}/hidden/true_reward.parquet
    params:
      - validate
      - sandbox
    outs:
      - ${G}/iter-0/validation.parquet
      - ${G}/iter-0/verdicts.parquet

  validate:
    foreach: ${loop.checks}
    do:
      cmd: >-
        algae validate --demos ${G}/demos --optimized ${G}/iter-${item.k}/optimized.parquet
        --weights ${G}/iter-${item.k}/weights.parquet --hidden ${G}/hidden/true_reward.parquet
        --previous ${G}/iter-${item.prev}/verdicts.parquet --iteration ${item.k}
        --out ${G}/iter-${item.k}/validation.parquet --verdicts ${G}/iter-${item.k}/verdicts.parquet
      deps:
        - algae
        - stages
        - ${G}/demos
        - ${G}/iter-${item.k}/optimized.parquet
        - ${G}/iter-${item.k}/weights.parquet
        - ${G}/hidden/true_reward.parquet
        - ${G}/iter-${item.prev}/verdicts.parquet
      params:
        - validate
        - sandbox
      outs:
        - ${G}/iter-${item.k}/validation.parquet
        - ${G}/iter-${item.k}/verdicts.parquet

  # Feature specification: the language model (offline by default) names one missing feature
  # and writes its code. It reads only the verdicts (which scenarios are done: Algorithm 1
  # stops there), not the oracle's distances.
  propose:
    foreach: ${loop.asks}
    do:
      cmd: >-
        algae propose --demos ${G}/demos --weights ${G}/iter-${item.k}/weights.parquet
        --optimized ${G}/iter-${item.k}/optimized.parquet
        --verdicts ${G}/iter-${item.k}/verdicts.parquet --iteration ${item.k}
        --out ${G}/iter-${item.k}/proposals.parquet
      deps:
        - algae
        - stages
        - prompts
        - ${G}/demos
        - ${G}/iter-${item.k}/weights.parquet
        - ${G}/iter-${item.k}/optimized.parquet
        - ${G}/iter-${item.k}/verdicts.parquet
      params:
        - lm
        - irl
        - sandbox
      outs:
        - ${G}/iter-${item.k}/proposals.parquet

  synthesize:
    foreach: ${loop.asks}
    do:
      cmd: >-
        algae synthesize --demos ${G}/demos --proposals ${G}/iter-${item.k}/proposals.parquet
        --weights ${G}/iter-${item.k}/weights.parquet --iteration ${item.k}
        --features-in ${G}/iter-${item.k}/features.parquet
        --features-out ${G}/iter-${item.next}/features.parquet
        --out ${G}/iter-${item.k}/synthesis.parquet
      deps:
        - algae
        - stages
        - prompts
        - ${G}/demos
        - ${G}/iter-${item.k}/proposals.parquet
        - ${G}/iter-${item.k}/weights.parquet
        - ${G}/iter-${item.k}/features.parquet
      params:
        - lm
        - sandbox
      outs:
        - ${G}/iter-${item.next}/features.parquet
        - ${G}/iter-${item.k}/synthesis.parquet

  baselines:
    cmd: >-
      algae baselines --demos ${G}/demos --out ${G}/baselines/rewards.parquet
      --records ${G}/baselines/lm_records.parquet
    deps:
      - algae
      - stages
      - prompts
      - ${G}/demos
    params:
      - lm
      - irl
      - features
      - sandbox
    outs:
      - ${G}/baselines

  evaluate:
    cmd: >-
      algae evaluate --demos ${G}/demos --hidden ${G}/hidden/true_reward.parquet
      --test-scenes ${G}/hidden/test_scenes.parquet
      --weights ${G}/iter-0/weights.parquet --weights ${G}/iter-1/weights.parquet
      --weights ${G}/iter-2/weights.parquet --weights ${G}/iter-3/weights.parquet
      --baselines ${G}/baselines/rewards.parquet --out ${G}/evaluation.parquet
    deps:
      - algae
      - stages
      - ${G}/demos
      - ${G}/hidden/true_reward.parquet
      - ${G}/hidden/test_scenes.parquet
      - ${G}/iter-0/weights.parquet
      - ${G}/iter-1/weights.parquet
      - ${G}/iter-2/weights.parquet
      - ${G}/iter-3/weights.parquet
      - ${G}/baselines
    params:
      - sandbox
    outs:
      - ${G}/evaluation.parquet

  report:
    cmd: >-
      algae report --evaluation ${G}/evaluation.parquet
      --lm-records ${G}/iter-0/proposals.parquet --lm-records ${G}/iter-1/proposals.parquet
      --lm-records ${G}/iter-2/proposals.parquet --lm-records ${G}/iter-0/synthesis.parquet
      --lm-records ${G}/iter-1/synthesis.parquet --lm-records ${G}/iter-2/synthesis.parquet
      --lm-records ${G}/baselines/lm_records.parquet --demos ${G}/demos
      --optimized ${G}/iter-0/optimized.parquet --optimized ${G}/iter-1/optimized.parquet
      --optimized ${G}/iter-2/optimized.parquet --optimized ${G}/iter-3/optimized.parquet
      --out reports
    deps:
      - algae
      - stages
      - ${G}/evaluation.parquet
      - ${G}/iter-0/proposals.parquet
      - ${G}/iter-1/proposals.parquet
      - ${G}/iter-2/proposals.parquet
      - ${G}/iter-0/synthesis.parquet
      - ${G}/iter-1/synthesis.parquet
      - ${G}/iter-2/synthesis.parquet
      - ${G}/baselines
      - ${G}/demos
      - ${G}/iter-0/optimized.parquet
      - ${G}/iter-1/optimized.parquet
      - ${G}/iter-2/optimized.parquet
      - ${G}/iter-3/optimized.parquet
    params:
      - lm
      - seeds
    outs:
      - reports/table1.md:
          cache: false
      - reports/figures:
          cache: false
    metrics:
      - reports/metrics.json:
          cache: false
    plots:
      - reports/iterative.csv:
          cache: false
          x: iteration
          y: mean

  sanity:
    cmd: >-
      algae sanity --demos ${G}/demos --hidden ${G}/hidden/true_reward.parquet
      --out reports/sanity.json
    deps:
      - algae
      - stages
      - ${G}/demos
      - ${G}/hidden/true_reward.parquet
    params:
      - irl
    metrics:
      - reports/sanity.json:
          cache: false
