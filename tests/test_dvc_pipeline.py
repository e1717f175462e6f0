"""The pipeline's structure: who may read the hidden true reward, and that DVC can load it."""

import itertools
import os
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
# Only these stages may read the hidden reward; every other stage is a learning stage.
# The hidden reward lives in hidden/<group>/ (with the test scenes); the scene specs hold it
# too (their 'preference' section). data/ holds nothing hidden, so the report may read it whole.
ORACLE_STAGES = ("collect-demos", "answer", "validate", "validate-0", "evaluate", "sanity")
# Reporting stages feed no learning stage, so they may show validation statistics.
REPORT_STAGES = ("summarize", "report")
HIDDEN = (
    "hidden/all/true_reward.parquet",
    "hidden/all/test_scenes.parquet",
    "scenes/gridrobot_stove.yaml",
    "scenes/jaco_laptop.yaml",
)


def resolved_stages(root: Path):
    """(name, cmd, deps) of every stage, with foreach/matrix expanded by DVC itself."""
    from dvc.repo import Repo

    with Repo(str(root)) as repo:
        return [
            (stage.addressing, stage.cmd, [str(d.def_path) for d in stage.deps])
            for stage in repo.index.stages
        ]


def _reaches_hidden(path: str, report: bool = False) -> bool:
    """True for a hidden path, anything inside one, or a folder that contains one; for a
    learning stage also the validation statistics (a report stage may show those)."""
    clean = os.path.normpath(path.split("=", 1)[-1]).lstrip("./")
    parts = clean.split("/")
    if "hidden" in parts or parts[0] == "scenes":
        return True
    if parts[-1] == "validation.parquet":
        return not report  # it holds the oracle's true-feature distances
    return any(h == clean or h.startswith(clean.rstrip("/") + "/") for h in HIDDEN) or clean in (
        ".",
        "",
    )


def barrier_violations(stages, oracle_stages=ORACLE_STAGES) -> list[str]:
    found = []
    for name, cmd, deps in stages:
        kind = name.split(":")[-1].split("@")[0]
        if kind in oracle_stages:
            continue
        report = kind in REPORT_STAGES
        found += [f"{name} depends on {dep}" for dep in deps if _reaches_hidden(dep, report)]
        tokens = (cmd if isinstance(cmd, str) else " ".join(cmd)).split()
        found += [f"{name} passes {t}" for t in tokens if "/" in t and _reaches_hidden(t, report)]
    return found


def test_learning_stages_never_read_the_hidden_reward():
    stages = resolved_stages(ROOT)
    names = {name.split("@")[0] for name, _, _ in stages}
    assert {"collect-demos", "fit-irl", "optimize", "propose", "synthesize", "evaluate"} <= names
    assert barrier_violations(stages) == []


def test_the_recorded_example_reads_no_hidden_reward_at_all():
    """A recording has no hidden reward: no stage of its pipeline, validate included, may
    reach one, and it validates with demo-rank."""
    example = "examples/spot_kitchen/dvc.yaml:"
    stages = [s for s in resolved_stages(ROOT) if s[0].startswith(example)]
    assert {"import-demos", "fit-irl@0", "validate@2", "summarize"} <= {
        name.removeprefix(example) for name, _, _ in stages
    }
    assert barrier_violations(stages) == []
    validating = [s for s in stages if s[0].split(":")[-1].startswith("validate")]
    assert len(validating) == 4  # validate-0 and validate@0..2: they write validation.parquet
    assert barrier_violations([(n, "", deps) for n, _, deps in validating], ()) == []
    for name, cmd, _ in stages:
        if "algae validate" in cmd:
            assert "--mode demo-rank" in cmd and "--hidden" not in cmd, name


@pytest.mark.parametrize(
    ("dep", "cmd"),
    [
        ("hidden/all/true_reward.parquet", "algae fit-irl"),
        ("hidden/all/test_scenes.parquet", "algae fit-irl"),
        ("hidden", "algae report --data data"),
        ("scenes/gridrobot_stove.yaml", "algae fit-irl"),
        ("./scenes", "algae fit-irl"),
        ("data/all/demos", "algae fit-irl --features hidden/all/true_reward.parquet"),
        ("data/all/demos", "algae fit-irl --spec=scenes/x.yaml"),
        ("data/all/iter-0/validation.parquet", "algae propose"),
    ],
)
@pytest.mark.parametrize("stage", ["fit-irl", "baselines", "a-new-stage", "summarize"])
def test_the_barrier_check_catches_a_leak(tmp_path, dep, cmd, stage):
    """The check above must fail on a pipeline where a learning stage can see the reward (a
    report stage may show the validation statistics, and nothing else of the oracle's)."""
    pipeline = {"stages": {stage: {"cmd": cmd, "deps": [dep]}}}
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump(pipeline))
    (tmp_path / ".dvc").mkdir()
    (tmp_path / ".dvc" / "config").write_text("[core]\n    no_scm = true\n")
    allowed = stage == "summarize" and dep.endswith("validation.parquet")
    assert (barrier_violations(resolved_stages(tmp_path)) == []) == allowed


def test_dvc_config_turns_off_analytics_and_update_checks():
    config = (ROOT / ".dvc" / "config").read_text()
    assert "analytics = false" in config and "check_update = false" in config


def test_every_group_of_params_runs_every_step_and_reaches_the_report():
    """The groups are params.yaml's alone: every stage expands over them, and the report reads
    the whole data folder (where every group's outputs are, and nothing hidden)."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    stages = resolved_stages(ROOT)
    names = {name for name, _, _ in stages}
    for group in params["groups"]:
        assert f"collect-demos@{group}" in names
        for p in range(len(params["protocols"])):  # DVC names a list's items by index
            assert {
                f"fit-irl@{group}-protocol{p}-it0",
                f"evaluate@{group}-protocol{p}",
                f"sanity@{group}-protocol{p}",
            } <= names
    report = next((cmd, deps) for name, cmd, deps in stages if name == "report")
    assert "--data data" in report[0] and "data" in report[1]
    assert "groups" not in yaml.safe_load((ROOT / "dvc.yaml").read_text()).get("vars", [])


def test_a_params_file_with_one_group_of_its_own_runs_that_group_alone(tmp_path):
    """A user's own domain: a params.yaml whose groups name only it expands to its stages."""
    import shutil

    for name in ("dvc.yaml", "params.yaml"):
        shutil.copy(ROOT / name, tmp_path / name)
    (tmp_path / ".dvc").mkdir()
    (tmp_path / ".dvc" / "config").write_text("[core]\n    no_scm = true\n")
    params = yaml.safe_load((tmp_path / "params.yaml").read_text())
    params["groups"] = {"mine": ["GridRobot"]}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    groups = {
        name.split("@")[1].split("-protocol")[0].split("-it")[0].split("-round")[0]
        for name, _, _ in resolved_stages(tmp_path)
        if "@" in name
    }
    assert groups == {"mine"}


def test_the_hand_written_iteration_lists_match_the_loop_length():
    """DVC has no arithmetic, so evaluate, report and the example's validate-0 and summarize
    name iterations 0..K by hand: a K in params.yaml's `loop` that they do not follow would
    leave iterations out of Table 1 or read files nothing writes. The rounds of asking chain
    by hand too: each reads the folder the one before wrote, the last writes training."""
    loop = yaml.safe_load((ROOT / "params.yaml").read_text())["loop"]
    k = len(loop["fits"]) - 1
    assert [f["k"] for f in loop["fits"]] == list(range(k + 1))
    assert [c["k"] for c in loop["checks"]] == list(range(1, k + 1))
    assert [a["k"] for a in loop["asks"]] == list(range(k))
    rounds = yaml.safe_load((ROOT / "params.yaml").read_text())["queries"]["rounds"]
    assert [r["r"] for r in rounds] == list(range(len(rounds)))
    assert rounds[0]["demos"] == "demos" and rounds[-1]["out"] == "training"
    assert all(a["out"] == b["demos"] for a, b in itertools.pairwise(rounds))
    by_name = {name: cmd for name, cmd, _ in resolved_stages(ROOT)}

    def iterations(cmd: str, flag: str, file: str) -> list[int]:
        tokens = cmd.split()
        paths = [b for a, b in itertools.pairwise(tokens) if a == flag and file in b]
        return sorted(int(p.split("iter-")[1].split("/")[0]) for p in paths)

    groups = [n.split("@")[1] for n in by_name if n.startswith("evaluate@")]
    for group in groups:
        assert iterations(by_name[f"evaluate@{group}"], "--weights", "iter-") == list(range(k + 1))
    example = "examples/spot_kitchen/dvc.yaml:summarize"
    for flag in ("--weights", "--validation", "--optimized"):
        assert iterations(by_name[example], flag, "iter-") == list(range(k + 1))


def test_params_yaml_is_in_the_layout_dvc_writes_back(tmp_path):
    """`dvc exp run -S key=value` rewrites params.yaml through its own YAML round trip; in any
    other layout one changed value rewrote some fifty lines."""
    from dvc.utils.serialize import modify_yaml

    copy = tmp_path / "params.yaml"
    original = (ROOT / "params.yaml").read_text()
    copy.write_text(original)
    with modify_yaml(str(copy)) as data:
        data["irl"]["l2"] = 0.25
    changed = [
        (a, b) for a, b in zip(original.splitlines(), copy.read_text().splitlines(), strict=True)
        if a != b
    ]  # fmt: skip
    assert len(changed) == 1 and "l2: 0.25" in changed[0][1]


def test_the_lm_cache_is_no_input_of_the_report():
    """The cache grows with every exchange ever made: inside data/ (which report depends on
    whole) DVC must ignore it, or a fresh clone's dvc.lock would differ from the commit's."""
    cache = yaml.safe_load((ROOT / "params.yaml").read_text())["lm"]["cache"]
    if Path(cache).parts[0] == "data":
        ignored = (ROOT / ".dvcignore").read_text().splitlines()
        assert f"/{cache.rstrip('/')}/" in ignored


def test_queued_experiments_run_side_by_side_with_dvc_queue(tmp_path):
    """README, Scaling: many experiments at once are `dvc exp run --queue -S ...` then
    `dvc queue start --jobs N`. Checked once on a one-stage pipeline of an algae command (the
    queue's mechanics are DVC's; each experiment runs in a workspace of its own)."""
    import json
    import shutil
    import subprocess
    import sys
    import time

    dvc = str(Path(sys.executable).with_name("dvc"))
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}

    def sh(*args: str) -> str:
        done = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True)
        assert done.returncode == 0, f"{' '.join(args)}:\n{done.stdout}\n{done.stderr}"
        return done.stdout

    shutil.copy(ROOT / "scenes" / "gridrobot_stove.yaml", tmp_path / "stove.yaml")
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params.update(
        seeds=[0], workers=1, groups={"g": ["GridRobot"]}, domains={"GridRobot": ["stove.yaml"]}
    )
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    stage = {
        "cmd": "algae collect-demos --group g --demos demos --hidden hidden/t.parquet "
        '--test-scenes hidden/s.parquet && python -c "import pyarrow.parquet as pq, json; '
        "print(json.dumps({'demo_rows': pq.read_table('demos/demos.parquet').num_rows}))\" "
        "> rows.json",
        "deps": ["stove.yaml"],
        "params": ["seeds", "demos.per_scene"],
        "outs": ["demos", "hidden"],
        "metrics": [{"rows.json": {"cache": False}}],
    }
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": {"collect": stage}}))
    sh("git", "init", "--quiet")
    sh("git", "config", "user.email", "t@example.org")
    sh("git", "config", "user.name", "t")
    sh(dvc, "init", "--quiet")
    sh(dvc, "config", "core.analytics", "false")
    sh("git", "add", "-A")
    sh("git", "commit", "--quiet", "-m", "a one-stage pipeline")
    for per_scene in (2, 4):
        sh(dvc, "exp", "run", "--queue", "-S", f"demos.per_scene={per_scene}")
    sh(dvc, "queue", "start", "--jobs", "2")
    deadline = time.monotonic() + 300
    while True:
        status = sh(dvc, "queue", "status")
        if "Queued" not in status and "Running" not in status:
            break
        assert time.monotonic() < deadline, status
        time.sleep(2)
    assert status.count("Success") == 2, status
    shown = json.loads(sh(dvc, "exp", "show", "--json"))
    runs = [exp["revs"][0]["data"] for commit in shown for exp in commit.get("experiments") or []]
    got = {
        run["params"]["params.yaml"]["data"]["demos"]["per_scene"]: run["metrics"]["rows.json"][
            "data"
        ]["demo_rows"]
        for run in runs
    }
    assert set(got) == {2, 4} and got[2] > 0 and got[4] == 2 * got[2]  # rows per demo alike


def test_each_protocol_fits_every_row_on_its_own_demonstrations_and_judges_by_its_mode():
    """Like for like: under a protocol, ALGAE's loop, the baselines and the ceiling (sanity)
    read the same training folder, and validate runs the protocol's judge; the paper's
    protocol never reads what asking added."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    protocols = params["protocols"]
    assert [p["name"] for p in protocols][:2] == ["ours", "paper"]
    assert protocols[1] == {"name": "paper", "training": "demos", "validate": "oracle"}
    stages = resolved_stages(ROOT)
    for group in params["groups"]:
        for index, protocol in enumerate(protocols):
            mine = [s for s in stages if f"@{group}-protocol{index}" in s[0]]
            reading = {name.split("@")[0] for name, _, _ in mine}
            assert {"fit-irl", "optimize", "validate", "propose", "baselines", "sanity"} <= reading
            training = f"data/{group}/{protocol['training']}"
            for name, cmd, deps in mine:
                if name.startswith(("init-features", "evaluate")):
                    continue  # the initial features and the test scenes: the same for all
                assert training in deps, name
                others = {f"data/{group}/{p['training']}" for p in protocols} - {training}
                assert not others & set(deps), name
                if name.startswith("validate"):
                    assert f"--mode {protocol['validate']}" in cmd, name
            outputs = [cmd.split("--out ")[1].split()[0] for _, cmd, _ in mine if "--out " in cmd]
            assert all(o.startswith(f"data/{group}/{protocol['name']}/") for o in outputs)
