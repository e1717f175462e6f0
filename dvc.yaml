# The ALGAE pipeline, one stage per step and per group of domains (params.yaml: groups): nav2d
# (GridRobot, Lavaland, Island), jaco (the JACO arm) and spot (the simulated Spot). A stage
# covers every domain, scenario and seed of its group (DVC costs ~1-2 s per stage, so stages stay coarse); report joins the
# groups into one Table 1.
#
# Who may read the HIDDEN true reward (data/<group>/hidden/, and the scene specs in scenes/) is
# visible in each stage's deps: collect-demos writes it; validate (oracle mode), evaluate and
# sanity read it, with the test scenes next to it (an Object shift shows which object matters);
# every other stage is a learning stage and never does. tests/test_dvc_pipeline.py checks that.
vars:
  - groups_run:
      - nav2d
      - jaco
      - spot

plots:
  - reports/figures

stages:
  collect-demos:
    matrix:
      group: ${groups_run}
    cmd: >-
      algae collect-demos --group ${item.group} --demos data/${item.group}/demos
      --hidden data/${item.group}/hidden/true_reward.parquet --test-scenes data/${item.group}/hidden/test_scenes.parquet
    deps:
      - algae
      - stages
      - scenes
    params:
      - seeds
      - demos
      - scenes
      - groups.${item.group}
      - domains
    outs:
      - data/${item.group}/demos
      - data/${item.group}/hidden/true_reward.parquet
      - data/${item.group}/hidden/test_scenes.parquet

  init-features:
    matrix:
      group: ${groups_run}
    cmd: algae init-features --demos data/${item.group}/demos --out data/${item.group}/iter-0/features.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
    params:
      - features
    outs:
      - data/${item.group}/iter-0/features.parquet

  # ALGAE's loop, unrolled: fit-irl -> optimize -> validate -> propose -> synthesize.
  fit-irl:
    matrix:
      group: ${groups_run}
      it: ${loop.fits}
    cmd: >-
      algae fit-irl --demos data/${item.group}/demos --features data/${item.group}/iter-${item.it.k}/features.parquet
      --out data/${item.group}/iter-${item.it.k}/weights.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
      - data/${item.group}/iter-${item.it.k}/features.parquet
    params:
      - irl
      - sandbox
    outs:
      - data/${item.group}/iter-${item.it.k}/weights.parquet

  optimize:
    matrix:
      group: ${groups_run}
      it: ${loop.fits}
    cmd: >-
      algae optimize --demos data/${item.group}/demos --weights data/${item.group}/iter-${item.it.k}/weights.parquet
      --out data/${item.group}/iter-${item.it.k}/optimized.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
      - data/${item.group}/iter-${item.it.k}/weights.parquet
    params:
      - planning
      - sandbox
    outs:
      - data/${item.group}/iter-${item.it.k}/optimized.parquet

  validate-0:
    matrix:
      group: ${groups_run}
    cmd: >-
      algae validate --demos data/${item.group}/demos --optimized data/${item.group}/iter-0/optimized.parquet
      --weights data/${item.group}/iter-0/weights.parquet --hidden data/${item.group}/hidden/true_reward.parquet
      --iteration 0 --out data/${item.group}/iter-0/validation.parquet --verdicts data/${item.group}/iter-0/verdicts.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
      - data/${item.group}/iter-0/optimized.parquet
      - data/${item.group}/iter-0/weights.parquet
      - data/${item.group}/hidden/true_reward.parquet
    params:
      - validate
      - sandbox
    outs:
      - data/${item.group}/iter-0/validation.parquet
      - data/${item.group}/iter-0/verdicts.parquet

  validate:
    matrix:
      group: ${groups_run}
      it: ${loop.checks}
    cmd: >-
      algae validate --demos data/${item.group}/demos --optimized data/${item.group}/iter-${item.it.k}/optimized.parquet
      --weights data/${item.group}/iter-${item.it.k}/weights.parquet --hidden data/${item.group}/hidden/true_reward.parquet
      --previous data/${item.group}/iter-${item.it.prev}/verdicts.parquet --iteration ${item.it.k}
      --out data/${item.group}/iter-${item.it.k}/validation.parquet --verdicts data/${item.group}/iter-${item.it.k}/verdicts.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
      - data/${item.group}/iter-${item.it.k}/optimized.parquet
      - data/${item.group}/iter-${item.it.k}/weights.parquet
      - data/${item.group}/hidden/true_reward.parquet
      - data/${item.group}/iter-${item.it.prev}/verdicts.parquet
    params:
      - validate
      - sandbox
    outs:
      - data/${item.group}/iter-${item.it.k}/validation.parquet
      - data/${item.group}/iter-${item.it.k}/verdicts.parquet

  # Feature specification: the language model (offline by default) names one missing feature
  # and writes its code. It reads only the verdicts (which scenarios are done: Algorithm 1
  # stops there), not the oracle's distances.
  propose:
    matrix:
      group: ${groups_run}
      it: ${loop.asks}
    cmd: >-
      algae propose --demos data/${item.group}/demos --weights data/${item.group}/iter-${item.it.k}/weights.parquet
      --optimized data/${item.group}/iter-${item.it.k}/optimized.parquet
      --verdicts data/${item.group}/iter-${item.it.k}/verdicts.parquet --iteration ${item.it.k}
      --out data/${item.group}/iter-${item.it.k}/proposals.parquet
    deps:
      - algae
      - stages
      - prompts
      - data/${item.group}/demos
      - data/${item.group}/iter-${item.it.k}/weights.parquet
      - data/${item.group}/iter-${item.it.k}/optimized.parquet
      - data/${item.group}/iter-${item.it.k}/verdicts.parquet
    params:
      - lm
      - irl
      - sandbox
    outs:
      - data/${item.group}/iter-${item.it.k}/proposals.parquet

  synthesize:
    matrix:
      group: ${groups_run}
      it: ${loop.asks}
    cmd: >-
      algae synthesize --demos data/${item.group}/demos --proposals data/${item.group}/iter-${item.it.k}/proposals.parquet
      --weights data/${item.group}/iter-${item.it.k}/weights.parquet --iteration ${item.it.k}
      --features-in data/${item.group}/iter-${item.it.k}/features.parquet
      --features-out data/${item.group}/iter-${item.it.next}/features.parquet
      --out data/${item.group}/iter-${item.it.k}/synthesis.parquet
    deps:
      - algae
      - stages
      - prompts
      - data/${item.group}/demos
      - data/${item.group}/iter-${item.it.k}/proposals.parquet
      - data/${item.group}/iter-${item.it.k}/weights.parquet
      - data/${item.group}/iter-${item.it.k}/features.parquet
    params:
      - lm
      - sandbox
    outs:
      - data/${item.group}/iter-${item.it.next}/features.parquet
      - data/${item.group}/iter-${item.it.k}/synthesis.parquet

  baselines:
    matrix:
      group: ${groups_run}
    cmd: >-
      algae baselines --demos data/${item.group}/demos --out data/${item.group}/baselines/rewards.parquet
      --records data/${item.group}/baselines/lm_records.parquet
    deps:
      - algae
      - stages
      - prompts
      - data/${item.group}/demos
    params:
      - lm
      - irl
      - features
      - sandbox
    outs:
      - data/${item.group}/baselines

  evaluate:
    matrix:
      group: ${groups_run}
    cmd: >-
      algae evaluate --demos data/${item.group}/demos --hidden data/${item.group}/hidden/true_reward.parquet
      --test-scenes data/${item.group}/hidden/test_scenes.parquet
      --weights data/${item.group}/iter-0/weights.parquet --weights data/${item.group}/iter-1/weights.parquet
      --weights data/${item.group}/iter-2/weights.parquet --weights data/${item.group}/iter-3/weights.parquet
      --baselines data/${item.group}/baselines/rewards.parquet --out data/${item.group}/evaluation.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
      - data/${item.group}/hidden/true_reward.parquet
      - data/${item.group}/hidden/test_scenes.parquet
      - data/${item.group}/iter-0/weights.parquet
      - data/${item.group}/iter-1/weights.parquet
      - data/${item.group}/iter-2/weights.parquet
      - data/${item.group}/iter-3/weights.parquet
      - data/${item.group}/baselines
    params:
      - planning
      - sandbox
    outs:
      - data/${item.group}/evaluation.parquet

  report:
    cmd: >-
      algae report --evaluation data/nav2d/evaluation.parquet
      --lm-records data/nav2d/iter-0/proposals.parquet
      --lm-records data/nav2d/iter-1/proposals.parquet
      --lm-records data/nav2d/iter-2/proposals.parquet
      --lm-records data/nav2d/iter-0/synthesis.parquet
      --lm-records data/nav2d/iter-1/synthesis.parquet
      --lm-records data/nav2d/iter-2/synthesis.parquet
      --lm-records data/nav2d/baselines/lm_records.parquet --demos data/nav2d/demos
      --optimized data/nav2d/iter-0/optimized.parquet
      --optimized data/nav2d/iter-1/optimized.parquet
      --optimized data/nav2d/iter-2/optimized.parquet
      --optimized data/nav2d/iter-3/optimized.parquet --evaluation data/jaco/evaluation.parquet
      --lm-records data/jaco/iter-0/proposals.parquet
      --lm-records data/jaco/iter-1/proposals.parquet
      --lm-records data/jaco/iter-2/proposals.parquet
      --lm-records data/jaco/iter-0/synthesis.parquet
      --lm-records data/jaco/iter-1/synthesis.parquet
      --lm-records data/jaco/iter-2/synthesis.parquet
      --lm-records data/jaco/baselines/lm_records.parquet --demos data/jaco/demos
      --optimized data/jaco/iter-0/optimized.parquet
      --optimized data/jaco/iter-1/optimized.parquet
      --optimized data/jaco/iter-2/optimized.parquet
      --optimized data/jaco/iter-3/optimized.parquet --evaluation data/spot/evaluation.parquet
      --lm-records data/spot/iter-0/proposals.parquet
      --lm-records data/spot/iter-1/proposals.parquet
      --lm-records data/spot/iter-2/proposals.parquet
      --lm-records data/spot/iter-0/synthesis.parquet
      --lm-records data/spot/iter-1/synthesis.parquet
      --lm-records data/spot/iter-2/synthesis.parquet
      --lm-records data/spot/baselines/lm_records.parquet --demos data/spot/demos
      --optimized data/spot/iter-0/optimized.parquet
      --optimized data/spot/iter-1/optimized.parquet
      --optimized data/spot/iter-2/optimized.parquet
      --optimized data/spot/iter-3/optimized.parquet --sanity reports/sanity.json --out reports
    deps:
      - algae
      - stages
      - reports/sanity.json
      - data/nav2d/evaluation.parquet
      - data/nav2d/iter-0/proposals.parquet
      - data/nav2d/iter-1/proposals.parquet
      - data/nav2d/iter-2/proposals.parquet
      - data/nav2d/iter-0/synthesis.parquet
      - data/nav2d/iter-1/synthesis.parquet
      - data/nav2d/iter-2/synthesis.parquet
      - data/nav2d/baselines/lm_records.parquet
      - data/nav2d/demos
      - data/nav2d/iter-0/optimized.parquet
      - data/nav2d/iter-1/optimized.parquet
      - data/nav2d/iter-2/optimized.parquet
      - data/nav2d/iter-3/optimized.parquet
      - data/jaco/evaluation.parquet
      - data/jaco/iter-0/proposals.parquet
      - data/jaco/iter-1/proposals.parquet
      - data/jaco/iter-2/proposals.parquet
      - data/jaco/iter-0/synthesis.parquet
      - data/jaco/iter-1/synthesis.parquet
      - data/jaco/iter-2/synthesis.parquet
      - data/jaco/baselines/lm_records.parquet
      - data/jaco/demos
      - data/jaco/iter-0/optimized.parquet
      - data/jaco/iter-1/optimized.parquet
      - data/jaco/iter-2/optimized.parquet
      - data/jaco/iter-3/optimized.parquet
      - data/spot/evaluation.parquet
      - data/spot/iter-0/proposals.parquet
      - data/spot/iter-1/proposals.parquet
      - data/spot/iter-2/proposals.parquet
      - data/spot/iter-0/synthesis.parquet
      - data/spot/iter-1/synthesis.parquet
      - data/spot/iter-2/synthesis.parquet
      - data/spot/baselines/lm_records.parquet
      - data/spot/demos
      - data/spot/iter-0/optimized.parquet
      - data/spot/iter-1/optimized.parquet
      - data/spot/iter-2/optimized.parquet
      - data/spot/iter-3/optimized.parquet
    params:
      - lm
      - seeds
      - domains
    outs:
      - reports/table1.md:
          cache: false
      - reports/metrics.json:
          cache: false
      - reports/index.html:
          cache: false
      - reports/figures:
          cache: false
    metrics:  # what dvc exp show compares; every number is in reports/metrics.json
      - reports/summary.json:
          cache: false
    plots:
      - reports/iterative.csv:
          cache: false
          x: iteration
          y: mean

  sanity:
    cmd: >-
      algae sanity --demos data/nav2d/demos --hidden data/nav2d/hidden/true_reward.parquet
      --test-scenes data/nav2d/hidden/test_scenes.parquet
      --demos data/jaco/demos --hidden data/jaco/hidden/true_reward.parquet
      --test-scenes data/jaco/hidden/test_scenes.parquet
      --demos data/spot/demos --hidden data/spot/hidden/true_reward.parquet
      --test-scenes data/spot/hidden/test_scenes.parquet
      --out reports/sanity.json
    deps:
      - algae
      - stages
      - data/nav2d/demos
      - data/nav2d/hidden/true_reward.parquet
      - data/nav2d/hidden/test_scenes.parquet
      - data/jaco/demos
      - data/jaco/hidden/true_reward.parquet
      - data/jaco/hidden/test_scenes.parquet
      - data/spot/demos
      - data/spot/hidden/true_reward.parquet
      - data/spot/hidden/test_scenes.parquet
    params:
      - irl
    outs:  # per seed and scenario: too many numbers for dvc exp show (Table 1 shows the ceiling)
      - reports/sanity.json:
          cache: false
