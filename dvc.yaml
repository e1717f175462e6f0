# The ALGAE pipeline. Who may read the HIDDEN true reward (data/<Domain>/hidden/) is visible in
# each stage's deps: collect-demos writes it; validate (oracle) and sanity read it; the learning
# stages (fit-irl, optimize, and later propose and synthesize) never do. tests/test_dvc_pipeline.py
# checks that.
stages:
  collect-demos:
    foreach: ${domains}
    do:
      cmd: >-
        algae collect-demos --domain ${key}
        --demos data/${key}/demos --hidden data/${key}/hidden/true_reward.parquet
      deps:
        - algae
        - stages
        - scenes
      params:
        - seeds
        - demos
        - scenes
        - domains.${key}
      outs:
        - data/${key}/demos
        - data/${key}/hidden/true_reward.parquet

  fit-irl:
    foreach: ${domains}
    do:
      cmd: >-
        algae fit-irl --demos data/${key}/demos --out data/${key}/iter-0/weights.parquet
      deps:
        - algae
        - stages
        - data/${key}/demos
      params:
        - irl
        - features
        - sandbox
      outs:
        - data/${key}/iter-0/weights.parquet

  optimize:
    foreach: ${domains}
    do:
      cmd: >-
        algae optimize --demos data/${key}/demos --weights data/${key}/iter-0/weights.parquet
        --out data/${key}/iter-0/optimized.parquet
      deps:
        - algae
        - stages
        - data/${key}/demos
        - data/${key}/iter-0/weights.parquet
      params:
        - sandbox
      outs:
        - data/${key}/iter-0/optimized.parquet

  validate:
    foreach: ${domains}
    do:
      cmd: >-
        algae validate --demos data/${key}/demos --optimized data/${key}/iter-0/optimized.parquet
        --hidden data/${key}/hidden/true_reward.parquet --out data/${key}/iter-0/validation.parquet
        --iteration 0
      deps:
        - algae
        - stages
        - data/${key}/demos
        - data/${key}/iter-0/optimized.parquet
        - data/${key}/hidden/true_reward.parquet
      params:
        - validate
      outs:
        - data/${key}/iter-0/validation.parquet

  # Feature specification: the language model (offline by default) names one missing feature
  # and writes its code. Only learner-visible artifacts are read; the validation verdict says
  # which scenarios are done (the paper's loop stops there), not what the true reward is.
  propose:
    foreach: ${domains}
    do:
      cmd: >-
        algae propose --demos data/${key}/demos --weights data/${key}/iter-0/weights.parquet
        --optimized data/${key}/iter-0/optimized.parquet
        --validation data/${key}/iter-0/validation.parquet --iteration 0
        --out data/${key}/iter-0/proposals.parquet
      deps:
        - algae
        - stages
        - prompts
        - data/${key}/demos
        - data/${key}/iter-0/weights.parquet
        - data/${key}/iter-0/optimized.parquet
        - data/${key}/iter-0/validation.parquet
      params:
        - lm
        - irl
      outs:
        - data/${key}/iter-0/proposals.parquet

  synthesize:
    foreach: ${domains}
    do:
      cmd: >-
        algae synthesize --demos data/${key}/demos --proposals data/${key}/iter-0/proposals.parquet
        --weights data/${key}/iter-0/weights.parquet --iteration 0
        --features-out data/${key}/iter-1/features.parquet
        --out data/${key}/iter-0/synthesis.parquet
      deps:
        - algae
        - stages
        - prompts
        - data/${key}/demos
        - data/${key}/iter-0/proposals.parquet
        - data/${key}/iter-0/weights.parquet
      params:
        - lm
        - sandbox
      outs:
        - data/${key}/iter-1/features.parquet
        - data/${key}/iter-0/synthesis.parquet

  sanity:
    cmd: >-
      algae sanity
      --demos data/GridRobot/demos --hidden data/GridRobot/hidden/true_reward.parquet
      --demos data/Lavaland/demos --hidden data/Lavaland/hidden/true_reward.parquet
      --demos data/Island/demos --hidden data/Island/hidden/true_reward.parquet
      --out reports/sanity.json
    deps:
      - algae
      - stages
      - data/GridRobot/demos
      - data/GridRobot/hidden/true_reward.parquet
      - data/Lavaland/demos
      - data/Lavaland/hidden/true_reward.parquet
      - data/Island/demos
      - data/Island/hidden/true_reward.parquet
    params:
      - irl
    metrics:
      - reports/sanity.json:
          cache: false
