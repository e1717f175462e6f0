# Every knob the pipeline reads. `dvc exp run -S key=value` changes one and reruns what it touches.
seeds:             # Table 1's seeds; for quick development runs: dvc exp run -S 'seeds=[0,1,2]'
- 0
- 1
- 2
- 3
- 4
- 5
- 6
- 7
- 8
- 9
workers: auto        # processes a stage runs its scenario x seed runs on: auto = the cores this
                     # process may use, 1 = serial; the results are a serial run's (README, Scaling)
groups:              # domains run together by one pipeline (one stage per step for the group):
  all:               # one group, the fewest stages (each costs ~2 s beyond its work); with a
  - GridRobot        # group per domain a changed scene reruns little more than its group (README)
  - Lavaland
  - Island
  - JACO
  - Spot
domains:             # scene spec files per domain (see README, "Scene specs")
  GridRobot:
  - scenes/gridrobot_stove.yaml
  - scenes/gridrobot_spill.yaml      # a scene of our own
  - scenes/gridrobot_tv.yaml         # a preference written as code (README, Scene specs)
  Lavaland:
  - scenes/lavaland_lava.yaml
  Island:
  - scenes/island_water.yaml
  - scenes/island_water_dinosaur.yaml
  JACO:
  - scenes/jaco_laptop.yaml
  - scenes/jaco_table.yaml
  - scenes/jaco_orientation.yaml
  - scenes/jaco_human.yaml
  - scenes/jaco_laptop_orientation.yaml
  - scenes/jaco_vase.yaml            # a scene of our own
  - scenes/jaco_upright_over_laptop.yaml        # written as code
  - scenes/jaco_upright_over_laptop_human.yaml  # written as code, and a second missing term
  Spot:
  - scenes/spot_get_watering_can.yaml
  - scenes/spot_water_plant.yaml
  - scenes/spot_throw_away_rag.yaml
  - scenes/spot_sleeping_cat.yaml    # a scene of our own
  - scenes/spot_tuck_near_person.yaml  # written as code
demos:
  per_scene: 3       # demonstrations in each training scene
  rationality: 50.0  # β: p(τ) ∝ exp(β · true reward min-max normalized over the set)
  demonstrator: set  # set: a Boltzmann draw from the learner's own trajectory set | planner:
                     # a user who plans with an optimizer of their own (README, Demonstrators)
scenes:
  test_per_shift: 5  # test scenes per shift (Goal, Object)
  sampled_set_size: 1000  # trajectories in a sampled set (JACO, Spot); the grid's is every walk
loop:                # ALGAE's iterations, unrolled for DVC (it has no arithmetic): K = 3
  fits:              # fit-irl and optimize at k = 0..K
  - {k: 0}
  - {k: 1}
  - {k: 2}
  - {k: 3}
  checks:            # validate at k >= 1 keeps the verdict of k - 1
  - {k: 1, prev: 0}
  - {k: 2, prev: 1}
  - {k: 3, prev: 2}
  asks:              # propose and synthesize at k = 0..K-1 write the features of k + 1
  - {k: 0, next: 1}
  - {k: 1, next: 2}
  - {k: 2, next: 3}
queries:             # ask the user for one more demonstration where the evidence ties (README)
  enabled: true
  margin: 2.3        # nats: ask unless the best candidate leads the rival 10:1 (e^2.3)
  standard_errors: 2.0  # and ask unless that lead is this many standard errors over the held-out
                     # demonstrations (a lead one demonstration makes alone is no lead)
  min_information: 0.01  # nats: a query scene must tell more than this about which contender is
                     # right (an answer is one noisy demonstration that also enters the fit)
  candidate_scenes: 8  # scenes the domain draws (new start and goal) to choose the query from
  rounds:            # ask, then answer, unrolled for DVC (no arithmetic); a round reads the folder
  - {r: 0, demos: demos, out: training}  # the one before wrote, the last writes training (README)
features:
  initial:           # the learner's starting feature set
  - distance(goal)
irl:
  l2: 0.1            # L2 penalty on the standardized-feature weights
planning:            # argmax over the set, then optionally a local search beyond it
  refine: false      # refine plans by differential evolution (scipy) over smooth deformations: JACO, Spot
  generations: 15    # generations after the first population
  population: 6      # scipy's popsize: candidates per generation = population x waves x coordinates
  amplitude: 0.3     # bound on each half-sine bump's coefficient (rad for JACO's joints, m for Spot)
  waves: 2           # bumps of 1..waves half waves per joint
protocols:           # Table 1 is made under each: the demonstrations every method fits on
                     # (a folder of data/<group>/) and how the simulated user judges a plan
- name: ours         # the headline: asking on (queries), every row fitted on the answered
  training: training  # demonstrations too; the plan judged as a person could: against the
  validate: demo-compare  # user's own demonstrations, by their reward
- name: paper        # the paper's: the three demonstrations, no asking, the paper's oracle
  training: demos    # (the plan within epsilon of a sampled demonstration)
  validate: oracle
validate:            # the judges (validate --mode): demo-compare, the plan at least as good as
                     # the user's own demonstrations by the user's reward | oracle-optimum, within
                     # epsilon of the user's best trajectory of the whole set (an ablation) |
                     # oracle, within epsilon of a sampled demonstration (the paper's) |
                     # demo-rank, no hidden reward (a recording)
  tolerance: 0.02    # demo-compare: how far the plan's reward may fall short of the median
                     # demonstration's, the reward scaled to [0, 1] over the set: 1 / the
                     # demonstrations' rationality, the differences the user's own choices blur
  epsilon: 0.1       # the oracle modes' threshold on the distance, true features scaled to
                     # [0, 1] over the set
  rank_fraction: 0.02  # demo-rank: every demo must be in this top fraction of the set
lm:
  backend: offline   # offline (embedded, no key) | anthropic (Claude) | openai (chat completions) | replay (cache only)
  cache: data/lm-cache  # the response cache, a folder per backend; commit a model's to share it (README)
  max_reasks: 2      # re-asks (after a parse error, or code the checks refuse) before a query fails
  concurrency: 1     # runs whose questions are in flight at once (anthropic, openai); same artifacts
  replay_of: anthropic
  offline:
    prior: none      # none (uniform) | smollm2 (a local language model's prior; `make offline-lm`)
  anthropic:
    model: claude-sonnet-4-5
    max_tokens: 1024
    temperature:       # sent only when set; recent models choose their own sampling
    max_retries: 4
    timeout: 60
    structured: true   # answers through a tool with the query's schema (tool use); false: free text
    prompt_caching: true  # mark system text + first question as a cached prefix (re-asks read it)
    prices: {input: 3.0, output: 15.0, cache_write: 3.75, cache_read: 0.3}  # USD per million tokens, for the report's cost estimate (Sonnet 4.5's list prices in 2025: check yours)
  openai:            # OpenAI, or any server that speaks its chat completions (llama.cpp, vLLM, ...)
    model: gpt-4o
    base_url:          # unset: OPENAI_BASE_URL, else OpenAI's API; a local server: http://127.0.0.1:8080/v1
    api_key_env: OPENAI_API_KEY  # the environment variable holding the key (a local server needs none)
    max_tokens: 1024
    temperature:
    max_retries: 4
    timeout: 60
    structured: true   # function calling with the query's JSON schema; false for servers without it
    prices: {input: 2.5, output: 10.0, cache_read: 1.25}  # USD per million tokens (GPT-4o's list prices in 2025; a local server: remove)
sandbox:
  isolation: bwrap   # bwrap (no network, read-only files) | process (limits, clean env, syscall filter)
  cpu_seconds: 10
  wall_seconds: 30
  memory_mb: 2048
  feature_seconds: 1.0  # CPU a feature may take per trajectory set (or batch of plans) it is run on
  cache: data/feature-cache  # synthesized features' counts per trajectory set, kept for the next
                     # stage (each would run the sandbox again for them); empty: none (README)
  cache_mb: 2048     # the most the cache keeps: `algae trim-cache` (make pipeline runs it after
                     # dvc repro) removes the least recently used counts beyond it
