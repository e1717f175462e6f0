"""algae's MaxEnt IRL against the peer a user would pick instead: imitation's MCE IRL.

The problem is GridRobot's training scene (seed 0) and its three demonstrations, with three
vocabulary features: distance to the goal, proximity to the stove and proximity to the plant.
The peer is `imitation.algorithms.mce_irl.MCEIRL` (HumanCompatibleAI/imitation 1.0.1): exact
finite-horizon soft value iteration over a tabular MDP, with Adam on a linear reward net.

For both to fit one model, the benchmark gives algae a set the MDP also has: every sequence of
8 moves from the start (4^8 = 65,536), a move off the grid staying put. With deterministic
moves, maximum causal entropy over the MDP is maximum entropy over these sequences, so the
weights should agree up to one convention: imitation's soft values sum the reward of states
0..H-1 while its occupancy (and so its gradient) counts states 0..H (../shared/notes/peers.md),
and algae counts states 0..H on both sides. The benchmark reports both fits' weights, the
demonstrations' exact log-likelihood at each (algae's model), and the time each took.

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

import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

from algae.domains import domain_for, load_scenario
from algae.features.spec import FeatureSpec
from algae.irl import fit_maxent, log_likelihood
from algae.oracle import collect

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


def step(xy: np.ndarray, move: int) -> np.ndarray:
    """One move; off the grid the robot stays put (the MDP's dynamics, shared by both)."""
    moved = xy + MOVES[move]
    inside = np.all((moved >= 0) & (moved < SIZE), axis=-1, keepdims=True)
    return np.where(inside, moved, xy)


def every_move_sequence(start: np.ndarray) -> np.ndarray:
    """States (4^H, H+1, 2) of every H-move sequence from the start."""
    sequences = np.array(list(itertools.product(range(4), repeat=HORIZON)))
    states = np.zeros((len(sequences), HORIZON + 1, 2), dtype=int)
    states[:, 0] = start
    for t in range(HORIZON):
        for move in range(4):
            chosen = sequences[:, t] == move
            states[chosen, t + 1] = step(states[chosen, t], move)
    return states


def cell_features(scene) -> np.ndarray:
    """(25, features): each feature's per-state value in every cell."""
    domain = domain_for(scene.kind)
    cells = np.array([(x, y) for x in range(SIZE) for y in range(SIZE)], dtype=float)[:, None]
    return np.stack([domain.state_features(scene, cells, f)[:, 0] for f in FEATURES], axis=1)


def fit_algae(phi_cells: np.ndarray, start: np.ndarray, demos: np.ndarray):
    """Weights, (enumeration, fit) seconds and the feature sums: no L2 penalty, as the peer."""
    began = time.perf_counter()
    states = every_move_sequence(start)
    set_phi = phi_cells[cell_index(states)].sum(axis=1)
    demo_phi = phi_cells[cell_index(demos)].sum(axis=1)
    enumerated = time.perf_counter()
    fit = fit_maxent(set_phi, demo_phi, l2=0.0)
    done = time.perf_counter()
    return fit.weights, (enumerated - began, done - enumerated), (set_phi, demo_phi)


def fit_peer(phi_cells: np.ndarray, start: np.ndarray, demos: np.ndarray, max_iter: int):
    import torch as th
    from imitation.algorithms.mce_irl import MCEIRL
    from imitation.rewards.reward_nets import BasicRewardNet
    from seals.base_envs import TabularModelPOMDP

    th.set_num_threads(1)
    th.manual_seed(0)
    cells = np.array([(x, y) for x in range(SIZE) for y in range(SIZE)])
    transition = np.zeros((SIZE * SIZE, 4, SIZE * SIZE))
    for s, xy in enumerate(cells):
        for move in range(4):
            transition[s, move, cell_index(step(xy, move))] = 1.0
    initial = np.zeros(SIZE * SIZE)
    initial[cell_index(start)] = 1.0
    env = TabularModelPOMDP(
        transition_matrix=transition,
        observation_matrix=phi_cells.astype(np.float32),
        reward_matrix=np.zeros(SIZE * SIZE),
        horizon=HORIZON,
        initial_state_dist=initial,
    )
    occupancy = np.zeros(SIZE * SIZE)
    for demo in demos:
        np.add.at(occupancy, cell_index(demo), 1.0)
    occupancy /= len(demos)  # visits of each cell at t = 0..H per demonstration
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
        occupancy, env, net, rng=np.random.default_rng(0), log_interval=None, linf_eps=1e-3
    )
    peer.train(max_iter=max_iter)
    seconds = time.perf_counter() - began
    (layer,) = [m for m in net.modules() if isinstance(m, th.nn.Linear)]
    return layer.weight.detach().numpy().ravel().astype(float), seconds


def main(argv: list[str]) -> None:
    try:
        import imitation  # noqa: F401
        import torch  # noqa: F401
    except ImportError as exc:
        sys.exit(
            f"{exc.name} is not installed: this benchmark runs in a venv of its own, see the "
            "top of benchmarks/irl_peer.py for how to install it (with torch's CPU build)"
        )
    scenario = load_scenario(ROOT / "scenes" / "gridrobot_stove.yaml")
    got = collect(scenario, 0, 3, 50.0, 0)
    scene = got.scenes[0]
    start = np.array(scene.start, dtype=int)
    demos = np.asarray(got.demos, dtype=int)
    phi_cells = cell_features(scene)
    ours, our_seconds, (set_phi, demo_phi) = fit_algae(phi_cells, start, demos)
    results = {"features": [f.name for f in FEATURES], "algae": {}, "imitation_mce_irl": {}}
    results["algae"] = {
        "weights": ours.round(4).tolist(),
        "seconds": round(sum(our_seconds), 4),
        "enumerate_seconds": round(our_seconds[0], 4),
        "fit_seconds": round(our_seconds[1], 4),
    }
    for max_iter in (1000, 10000):
        theirs, their_seconds = fit_peer(phi_cells, start, demos, max_iter)
        results["imitation_mce_irl"][f"max_iter_{max_iter}"] = {
            "weights": theirs.round(4).tolist(),
            "seconds": round(their_seconds, 3),
            "log_likelihood": round(log_likelihood(theirs, set_phi, demo_phi)[0], 4),
            "cosine_to_algae": round(
                float(theirs @ ours / np.linalg.norm(theirs) / np.linalg.norm(ours)), 4
            ),
        }
    results["algae"]["log_likelihood"] = round(log_likelihood(ours, set_phi, demo_phi)[0], 4)
    best = min(v["seconds"] for v in results["imitation_mce_irl"].values())
    results["speedup_vs_fastest_peer_run"] = round(best / sum(our_seconds), 1)
    text = json.dumps(results, indent=2) + "\n"
    if "--write" in argv:
        RESULT.parent.mkdir(exist_ok=True)
        RESULT.write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main(sys.argv[1:])
