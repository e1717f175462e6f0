# The ALGAE pipeline, one stage per step and per group of domains: the groups are params.yaml's
# (shipped: one group, all, of every domain), and every stage below expands over them, so a
# params.yaml with one group of your own runs that group alone. A stage covers every domain,
# scenario and seed of its group (each stage costs ~2 s beyond its work, so stages stay coarse);
# report joins the groups found under data/ into one Table 1.
#
# Who may read the HIDDEN true reward (hidden/<group>/, and the scene specs in scenes/) is
# visible in each stage's deps: collect-demos writes it; validate (oracle mode), evaluate and
# sanity read it, with the test scenes next to it (an Object shift shows which object matters);
# every other stage is a learning stage and never does. tests/test_dvc_pipeline.py checks that.
# data/ holds only what the learner may see, the oracle's validation statistics and the scores.
plots:
  - reports/figures

stages:
  collect-demos:
    matrix:
      group: ${groups}
    cmd: >-
      algae collect-demos --group ${item.group} --demos data/${item.group}/demos
      --hidden hidden/${item.group}/true_reward.parquet --test-scenes hidden/${item.group}/test_scenes.parquet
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
      - hidden/${item.group}/true_reward.parquet
      - hidden/${item.group}/test_scenes.parquet

  init-features:
    matrix:
      group: ${groups}
      protocol: ${protocols}
    cmd: algae init-features --demos data/${item.group}/demos --out data/${item.group}/${item.protocol.name}/iter-0/features.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
    params:
      - features
    outs:
      - data/${item.group}/${item.protocol.name}/iter-0/features.parquet

  # Where the training scene cannot tell the best candidate feature from a rival, the learner
  # asks for one demonstration in a scene of its choosing (ask, a learning stage), and the
  # simulated user answers (answer, an oracle stage like collect-demos). Each round of
  # queries.rounds reads what the round before wrote and asks again where the answers so far
  # still tie; the loop learns from data/<group>/training: the demonstrations and every answer.
  # queries.enabled: false is the paper's protocol (training = demos).
  ask:
    matrix:
      group: ${groups}
      round: ${queries.rounds}
    cmd: >-
      algae ask --demos data/${item.group}/${item.round.demos}
      --out data/${item.group}/queries-${item.round.r}.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/${item.round.demos}
    params:
      - queries
      - features
      - irl
    outs:
      - data/${item.group}/queries-${item.round.r}.parquet

  answer:
    matrix:
      group: ${groups}
      round: ${queries.rounds}
    cmd: >-
      algae answer --demos data/${item.group}/${item.round.demos}
      --queries data/${item.group}/queries-${item.round.r}.parquet
      --hidden hidden/${item.group}/true_reward.parquet --out data/${item.group}/${item.round.out}
    deps:
      - algae
      - stages
      - data/${item.group}/${item.round.demos}
      - data/${item.group}/queries-${item.round.r}.parquet
      - hidden/${item.group}/true_reward.parquet
    params:
      - demos.rationality
      - demos.demonstrator
    outs:
      - data/${item.group}/${item.round.out}

  # ALGAE's loop, unrolled: fit-irl -> optimize -> validate -> propose -> synthesize.
  fit-irl:
    matrix:
      group: ${groups}
      protocol: ${protocols}
      it: ${loop.fits}
    cmd: >-
      algae fit-irl --demos data/${item.group}/${item.protocol.training} --features data/${item.group}/${item.protocol.name}/iter-${item.it.k}/features.parquet
      --out data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/${item.protocol.training}
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/features.parquet
    params:
      - irl
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet

  optimize:
    matrix:
      group: ${groups}
      protocol: ${protocols}
      it: ${loop.fits}
    cmd: >-
      algae optimize --demos data/${item.group}/${item.protocol.training} --weights data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet
      --out data/${item.group}/${item.protocol.name}/iter-${item.it.k}/optimized.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/${item.protocol.training}
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet
    params:
      - planning
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/optimized.parquet

  validate-0:
    matrix:
      group: ${groups}
      protocol: ${protocols}
    cmd: >-
      algae validate --mode ${item.protocol.validate} --demos data/${item.group}/${item.protocol.training} --optimized data/${item.group}/${item.protocol.name}/iter-0/optimized.parquet
      --weights data/${item.group}/${item.protocol.name}/iter-0/weights.parquet --hidden hidden/${item.group}/true_reward.parquet
      --iteration 0 --out data/${item.group}/${item.protocol.name}/iter-0/validation.parquet --verdicts data/${item.group}/${item.protocol.name}/iter-0/verdicts.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/${item.protocol.training}
      - data/${item.group}/${item.protocol.name}/iter-0/optimized.parquet
      - data/${item.group}/${item.protocol.name}/iter-0/weights.parquet
      - hidden/${item.group}/true_reward.parquet
    params:
      - validate
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/iter-0/validation.parquet
      - data/${item.group}/${item.protocol.name}/iter-0/verdicts.parquet

  validate:
    matrix:
      group: ${groups}
      protocol: ${protocols}
      it: ${loop.checks}
    cmd: >-
      algae validate --mode ${item.protocol.validate} --demos data/${item.group}/${item.protocol.training} --optimized data/${item.group}/${item.protocol.name}/iter-${item.it.k}/optimized.parquet
      --weights data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet --hidden hidden/${item.group}/true_reward.parquet
      --previous data/${item.group}/${item.protocol.name}/iter-${item.it.prev}/verdicts.parquet --iteration ${item.it.k}
      --out data/${item.group}/${item.protocol.name}/iter-${item.it.k}/validation.parquet --verdicts data/${item.group}/${item.protocol.name}/iter-${item.it.k}/verdicts.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/${item.protocol.training}
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/optimized.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet
      - hidden/${item.group}/true_reward.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.prev}/verdicts.parquet
    params:
      - validate
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/validation.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/verdicts.parquet

  # Feature specification: the language model (offline by default) names one missing feature
  # and writes its code. It reads only the verdicts (which scenarios are done: Algorithm 1
  # stops there), not the oracle's distances.
  propose:
    matrix:
      group: ${groups}
      protocol: ${protocols}
      it: ${loop.asks}
    cmd: >-
      algae propose --demos data/${item.group}/${item.protocol.training} --weights data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet
      --optimized data/${item.group}/${item.protocol.name}/iter-${item.it.k}/optimized.parquet
      --verdicts data/${item.group}/${item.protocol.name}/iter-${item.it.k}/verdicts.parquet --iteration ${item.it.k}
      --out data/${item.group}/${item.protocol.name}/iter-${item.it.k}/proposals.parquet
    deps:
      - algae
      - stages
      - prompts
      - data/${item.group}/${item.protocol.training}
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/optimized.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/verdicts.parquet
    params:
      - lm
      - irl
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/proposals.parquet

  synthesize:
    matrix:
      group: ${groups}
      protocol: ${protocols}
      it: ${loop.asks}
    cmd: >-
      algae synthesize --demos data/${item.group}/${item.protocol.training} --proposals data/${item.group}/${item.protocol.name}/iter-${item.it.k}/proposals.parquet
      --weights data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet --iteration ${item.it.k}
      --features-in data/${item.group}/${item.protocol.name}/iter-${item.it.k}/features.parquet
      --features-out data/${item.group}/${item.protocol.name}/iter-${item.it.next}/features.parquet
      --out data/${item.group}/${item.protocol.name}/iter-${item.it.k}/synthesis.parquet
    deps:
      - algae
      - stages
      - prompts
      - data/${item.group}/${item.protocol.training}
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/proposals.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/weights.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/features.parquet
    params:
      - lm
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/iter-${item.it.next}/features.parquet
      - data/${item.group}/${item.protocol.name}/iter-${item.it.k}/synthesis.parquet

  baselines:
    matrix:
      group: ${groups}
      protocol: ${protocols}
    cmd: >-
      algae baselines --demos data/${item.group}/${item.protocol.training} --out data/${item.group}/${item.protocol.name}/baselines/rewards.parquet
      --records data/${item.group}/${item.protocol.name}/baselines/lm_records.parquet
    deps:
      - algae
      - stages
      - prompts
      - data/${item.group}/${item.protocol.training}
    params:
      - lm
      - irl
      - features
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/baselines

  evaluate:
    matrix:
      group: ${groups}
      protocol: ${protocols}
    cmd: >-
      algae evaluate --demos data/${item.group}/demos --hidden hidden/${item.group}/true_reward.parquet
      --test-scenes hidden/${item.group}/test_scenes.parquet
      --weights data/${item.group}/${item.protocol.name}/iter-0/weights.parquet --weights data/${item.group}/${item.protocol.name}/iter-1/weights.parquet
      --weights data/${item.group}/${item.protocol.name}/iter-2/weights.parquet --weights data/${item.group}/${item.protocol.name}/iter-3/weights.parquet
      --validation data/${item.group}/${item.protocol.name}/iter-0/validation.parquet --validation data/${item.group}/${item.protocol.name}/iter-1/validation.parquet
      --validation data/${item.group}/${item.protocol.name}/iter-2/validation.parquet --validation data/${item.group}/${item.protocol.name}/iter-3/validation.parquet
      --baselines data/${item.group}/${item.protocol.name}/baselines/rewards.parquet --out data/${item.group}/${item.protocol.name}/evaluation.parquet
    deps:
      - algae
      - stages
      - data/${item.group}/demos
      - hidden/${item.group}/true_reward.parquet
      - hidden/${item.group}/test_scenes.parquet
      - data/${item.group}/${item.protocol.name}/iter-0/weights.parquet
      - data/${item.group}/${item.protocol.name}/iter-1/weights.parquet
      - data/${item.group}/${item.protocol.name}/iter-2/weights.parquet
      - data/${item.group}/${item.protocol.name}/iter-3/weights.parquet
      - data/${item.group}/${item.protocol.name}/iter-0/validation.parquet
      - data/${item.group}/${item.protocol.name}/iter-1/validation.parquet
      - data/${item.group}/${item.protocol.name}/iter-2/validation.parquet
      - data/${item.group}/${item.protocol.name}/iter-3/validation.parquet
      - data/${item.group}/${item.protocol.name}/baselines
    params:
      - planning
      - sandbox
    outs:
      - data/${item.group}/${item.protocol.name}/evaluation.parquet

  report:
    cmd: algae report --data data --out reports
    deps:
      - algae
      - stages
      - data  # every group of params.yaml's groups (evaluation, LM records, plans, sanity)
    params:
      - lm
      - seeds
      - domains
      - groups
      - loop
    outs:
      - reports/table1.md:
          cache: false
      - reports/metrics.json:
          cache: false
      - reports/sanity.json:  # per seed and scenario: too many numbers for dvc exp show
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
          template: iterative
          x: iteration
          y: mean

  # IRL and planning handed the TRUE features with the same demonstrations as ALGAE (the
  # training folder, asked ones included): the ceiling of any feature learner (Table 1's last
  # rows). The baselines fit on the same folder: every row of the table has the same data.
  sanity:
    matrix:
      group: ${groups}
      protocol: ${protocols}
    cmd: >-
      algae sanity --demos data/${item.group}/${item.protocol.training} --hidden hidden/${item.group}/true_reward.parquet
      --test-scenes hidden/${item.group}/test_scenes.parquet --out data/${item.group}/${item.protocol.name}/sanity.json
    deps:
      - algae
      - stages
      - data/${item.group}/${item.protocol.training}
      - hidden/${item.group}/true_reward.parquet
      - hidden/${item.group}/test_scenes.parquet
    params:
      - irl
    outs:
      - data/${item.group}/${item.protocol.name}/sanity.json
