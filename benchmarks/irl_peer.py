"""algae's MaxEnt IRL against the peer a user would pick instead: imitation's MCE IRL.

The problem is GridRobot's training scene (seed 0) and its three demonstrations, with three
vocabulary features: distance to the goal, proximity to the stove and proximity to the plant.
The peer is `imitation.algorithms.mce_irl.MCEIRL` (HumanCompatibleAI/imitation 1.0.1): exact
finite-horizon soft value iteration over a tabular MDP, with Adam on a linear reward net.

For both to fit one model, the benchmark gives algae a set the MDP also has: every sequence of
8 moves from the start (4^8 = 65,536), a move off the grid staying put. With deterministic
moves, maximum causal entropy over the MDP is maximum entropy over these sequences. One
convention differs: imitation's soft values sum the reward of states 0..H-1 of its horizon while
its occupancy (and so its gradient) counts states 0..H (../shared/notes/peers.md); algae counts
the H+1 states 0..H on both sides. So the peer's MDP is the grid unrolled in time: a state is
(cell, t) for t = 0..H, every move from t = H leads to one absorbing end state whose features
are zero, and the horizon is H+1. Its soft values then sum the reward of the cells at t = 0..H,
and the end state, the one its occupancy adds, carries no feature: the same likelihood as
algae's, so the same maximum. The peer runs with its defaults (Adam, lr 0.01, its own stopping
rule) and with lr 0.1, the rate that fitted fastest in ../shared/notes/peers.md; the ratio is
taken against the fastest peer run whose weights agree with algae's (cosine >= 0.999).

It needs torch and imitation, which the project does not depend on; in a separate venv, with
the CPU build of torch (a plain `pip install torch` pulls a multi-GB CUDA build):
    python -m venv /tmp/peer
    /tmp/peer/bin/pip install torch --index-url https://download.pytorch.org/whl/cpu
    /tmp/peer/bin/pip install imitation
    PYTHONPATH=. /tmp/peer/bin/python benchmarks/irl_peer.py [--write]
Not a test: the numbers are a measurement, printed as JSON; with --write they replace
benchmarks/results/irl_peer.json (the committed run's).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from algae.domains import domain_for
from algae.features.spec import FeatureSpec
from algae.irl import fit_maxent, log_likelihood
from algae.user.benchmark import load_benchmark
from algae.user.oracle import collect

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "irl_peer.json"  # the last run's numbers, committed
SIZE, HORIZON = 5, 8
MOVES = np.array([(0, 1), (0, -1), (1, 0), (-1, 0)])
FEATURES = (
    FeatureSpec("distance", "goal"),
    FeatureSpec("proximity", "stove", 1.5),
    FeatureSpec("proximity", "plant", 1.5),
)


def cell_index(xy: np.ndarray) -> np.ndarray:
    return xy[..., 0] * SIZE + xy[..., 1]


def step(xy: np.ndarray, move) -> np.ndarray:
    """One move (or one per row); off the grid the robot stays put (the MDP's dynamics,
    shared by both)."""
    moved = xy + MOVES[move]
    inside = np.all((moved >= 0) & (moved < SIZE), axis=-1, keepdims=True)
    return np.where(inside, moved, xy)


def every_move_sequence(start: np.ndarray) -> np.ndarray:
    """States (4^H, H+1, 2) of every H-move sequence from the start (the base-4 digits of
    0..4^H-1 are the moves)."""
    sequences = (np.arange(4**HORIZON)[:, None] // 4 ** np.arange(HORIZON)) % 4
    states = np.zeros((len(sequences), HORIZON + 1, 2), dtype=int)
    states[:, 0] = start
    for t in range(HORIZON):
        states[:, t + 1] = step(states[:, t], sequences[:, t])
    return states


def cell_features(scene) -> np.ndarray:
    """(25, features): each feature's per-state value in every cell."""
    domain = domain_for(scene.kind)
    cells = np.array([(x, y) for x in range(SIZE) for y in range(SIZE)], dtype=float)[:, None]
    return np.stack([domain.state_features(scene, cells, f)[:, 0] for f in FEATURES], axis=1)


def fit_algae(phi_cells: np.ndarray, start: np.ndarray, demos: np.ndarray):
    """Weights, seconds (enumerating the set, summing its features, fitting) and the feature
    sums: no L2 penalty, as the peer."""
    began = time.perf_counter()
    states = every_move_sequence(start)
    enumerated = time.perf_counter()
    set_phi = phi_cells[cell_index(states)].sum(axis=1)
    demo_phi = phi_cells[cell_index(demos)].sum(axis=1)
    summed = time.perf_counter()
    fit = fit_maxent(set_phi, demo_phi, l2=0.0)
    done = time.perf_counter()
    seconds = (enumerated - began, summed - enumerated, done - summed)
    return fit.weights, seconds, (set_phi, demo_phi)


def fit_peer(phi_cells: np.ndarray, start: np.ndarray, demos: np.ndarray, lr: float):
    """The peer's weights and seconds on the time-unrolled MDP (the module's docstring)."""
    import torch as th
    from imitation.algorithms.mce_irl import MCEIRL
    from imitation.rewards.reward_nets import BasicRewardNet
    from seals.base_envs import TabularModelPOMDP

    th.set_num_threads(1)
    th.manual_seed(0)
    n_cells = SIZE * SIZE
    end = n_cells * (HORIZON + 1)  # the absorbing state, after t = H

    def unrolled(cell: int, t: int) -> int:
        return t * n_cells + cell

    cells = np.array([(x, y) for x in range(SIZE) for y in range(SIZE)])
    transition = np.zeros((end + 1, 4, end + 1))
    for t in range(HORIZON + 1):
        for cell, xy in enumerate(cells):
            for move in range(4):
                to = unrolled(int(cell_index(step(xy, move))), t + 1) if t < HORIZON else end
                transition[unrolled(cell, t), move, to] = 1.0
    transition[end, :, end] = 1.0
    observations = np.zeros((end + 1, phi_cells.shape[1]), dtype=np.float32)
    observations[:end] = np.tile(phi_cells, (HORIZON + 1, 1))
    initial = np.zeros(end + 1)
    initial[unrolled(int(cell_index(start)), 0)] = 1.0
    env = TabularModelPOMDP(
        transition_matrix=transition,
        observation_matrix=observations,
        reward_matrix=np.zeros(end + 1),
        horizon=HORIZON + 1,
        initial_state_dist=initial,
    )
    occupancy = np.zeros(end + 1)
    for demo in demos:
        for t, cell in enumerate(cell_index(demo)):
            occupancy[unrolled(int(cell), t)] += 1.0
    occupancy /= len(demos)
    occupancy[end] = 1.0  # every trajectory ends there, after its H+1 states
    net = BasicRewardNet(
        env.observation_space,
        env.action_space,
        hid_sizes=[],
        use_action=False,
        use_done=False,
        use_next_state=False,
    )
    began = time.perf_counter()
    peer = MCEIRL(
        occupancy,
        env,
        net,
        rng=np.random.default_rng(0),
        log_interval=None,
        optimizer_kwargs={"lr": lr},
    )
    peer.train(max_iter=PEER_MAX_ITER)
    seconds = time.perf_counter() - began
    (layer,) = [m for m in net.modules() if isinstance(m, th.nn.Linear)]
    weights = layer.weight.detach().numpy().ravel().astype(float)
    bias = 0.0 if layer.bias is None else float(layer.bias.detach().numpy().ravel()[0])
    return weights, bias, seconds


#: the peer stops at its own rule (occupancy within linf_eps 1e-3) or after this many steps
PEER_MAX_ITER = 20000
PEER_RATES = (0.01, 0.1)


def main(argv: list[str]) -> None:
    try:
        import imitation  # noqa: F401
        import torch  # noqa: F401
    except ImportError as exc:
        sys.exit(
            f"{exc.name} is not installed: this benchmark runs in a venv of its own, see the "
            "top of benchmarks/irl_peer.py for how to install it (with torch's CPU build)"
        )
    got = collect(load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml"), 0, 3, 50.0, 0)
    scene = got.scenes[0]
    start = np.array(scene.start, dtype=int)
    demos = np.asarray(got.demos, dtype=int)
    phi_cells = cell_features(scene)
    # best of five: algae's parts take milliseconds, where one run's clock is mostly noise
    tries = [fit_algae(phi_cells, start, demos) for _ in range(5)]
    ours, _, (set_phi, demo_phi) = tries[0]
    our_seconds = tuple(min(t[1][i] for t in tries) for i in range(3))
    results = {"features": [f.name for f in FEATURES], "algae": {}, "imitation_mce_irl": {}}
    results["algae"] = {
        "weights": ours.round(4).tolist(),
        "seconds": round(sum(our_seconds), 4),
        "enumerate_seconds": round(our_seconds[0], 4),
        "feature_seconds": round(our_seconds[1], 4),
        "fit_seconds": round(our_seconds[2], 4),
    }
    for lr in PEER_RATES:
        theirs, bias, their_seconds = fit_peer(phi_cells, start, demos, lr)
        results["imitation_mce_irl"][f"lr_{lr}"] = {
            "weights": theirs.round(4).tolist(),
            "bias": round(bias, 4),
            "seconds": round(their_seconds, 3),
            "log_likelihood": round(log_likelihood(theirs, set_phi, demo_phi)[0], 4),
            "cosine_to_algae": round(
                float(theirs @ ours / np.linalg.norm(theirs) / np.linalg.norm(ours)), 5
            ),
        }
    results["algae"]["log_likelihood"] = round(log_likelihood(ours, set_phi, demo_phi)[0], 4)
    agreeing = [
        v["seconds"] for v in results["imitation_mce_irl"].values() if v["cosine_to_algae"] >= 0.999
    ]
    # the peer's clock starts with its MDP built; algae's with the set enumerated, or before
    fastest = min(agreeing) if agreeing else None
    results["speedup_vs_fastest_agreeing_peer_run"] = {
        "features_and_fit": round(fastest / sum(our_seconds[1:]), 1) if fastest else None,
        "enumeration_too": round(fastest / sum(our_seconds), 1) if fastest else None,
    }
    text = json.dumps(results, indent=2) + "\n"
    if "--write" in argv:
        RESULT.parent.mkdir(exist_ok=True)
        RESULT.write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main(sys.argv[1:])
