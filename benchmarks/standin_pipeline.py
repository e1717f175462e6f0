"""The pipeline through each network backend, against a competent stand-in model (issue #33):

    python benchmarks/standin_pipeline.py [--backend anthropic|openai] [--seeds 0,1,2]
                                          [--workdir DIR] [--write | --replay]

A scratch clone of this checkout's last commit runs `dvc repro` with `lm.backend` the named
backend (both, one after the other, by default), its server this process's stand-in on the
loopback (tests/lm/competent_standin.py behind tests/lm/fake_messages_api.py, at a fixed port
so that the cache's keys, which hold the server, stay the same from run to run). The stand-in
answers propose with the scene's hidden term that the reward lacks (read from the clone's
hidden files as the run makes them: it plays a model that understood the contrast, so the
ceiling is what it should reach), writes every code from the synthesize prompt's text alone,
and sends each first code with an import the checks refuse, so that every code question is
re-asked once. The scenes whose hidden preference is written as code have terms it cannot
name in the vocabulary's words: their rows say what a model that cannot write such code
gets.

It reports, per backend: ALGAE against the true-feature ceiling per cell (the headline
protocol; the columns whose preference is written as code after the vocabulary's), and the LM
baselines through the stand-in, how many deliberately wrong first codes of features it could
write the re-ask recovered, the longest prompt
of each query (tokens as the stand-in counts them: 4 characters a token, as
`algae estimate-cost` counts, so the comparison below is of the questions asked, not of a
tokenizer), and the tokens the stand-in billed (what the run sent: a question the response
cache answers again is not sent) beside what `algae estimate-cost` estimated from the clone's
own offline run first. With --write the findings go to
benchmarks/results/standin.md and each backend's response cache to
benchmarks/results/standin-cache-<backend>.tar.xz; --replay then runs the pipeline from those
caches alone (`lm.backend: replay`, no server) and prints its cells, to compare. Not a test:
two pipeline runs (about 8 minutes each with three seeds on 2 cores, after the offline run
that the estimate is made from, about 11).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tarfile
import time
from collections.abc import Callable
from pathlib import Path

import pyarrow.parquet as pq
import yaml
from scratch_run import ROOT, run_changed, venv_env, workdir

sys.path.insert(0, str(ROOT))

from algae.results import CEILING, GAP, TOKEN_KINDS
from stages.shared.reading import record_paths
from tests.lm.competent_standin import CompetentModel
from tests.lm.fake_messages_api import FakeMessagesAPI

PORT = {"anthropic": 8377, "openai": 8378}
RESULT = ROOT / "benchmarks" / "results" / "standin.md"
#: the usage counts of what a request sent: uncached input, cache writes and cache reads
SENT = ("input_tokens", "cache_creation_input_tokens", "cache_read_input_tokens")
SEEDS = [0, 1, 2]


class CloneHidden(dict):
    """The stand-in's hidden preferences, read from the clone's files when a prompt names a
    scene not seen yet (collect-demos writes them after the server starts)."""

    def __init__(self, clone: Path) -> None:
        super().__init__()
        self.clone = clone
        self.read_at = 0.0

    def items(self):  # type: ignore[override]
        if time.time() - self.read_at > 5:
            self._read()
        return super().items()

    def _read(self) -> None:
        from algae.artifact_rows import rewards_by_key, scenes_by_key
        from algae.artifacts import SCENES, TRUE_REWARD, read_artifact
        from algae.domains import domain_for
        from algae.lm.prompts import scene_fields

        self.read_at = time.time()
        for scenes_file in sorted(self.clone.glob("data/*/demos/scenes.parquet")):
            group = scenes_file.parts[-3]
            hidden = self.clone / "hidden" / group / "true_reward.parquet"
            if not hidden.exists():
                continue
            truth = rewards_by_key(read_artifact(hidden, TRUE_REWARD), str(hidden))
            for key, by_id in scenes_by_key(read_artifact(scenes_file, SCENES), "").items():
                scene = by_id["train"]
                fields = scene_fields(scene, 0)
                tells = (
                    f"Task: {fields['task']}",
                    fields["objects"],
                    f"Start: {fields['start']}. Goal: {fields['goal']}.",
                )
                domain = domain_for(scene.kind)
                self[tells] = [
                    (spec.name, domain.describe(spec))
                    for spec, _ in truth[key].terms
                    if spec.name != "distance(goal)"
                ]


def standin_params(backend: str, seeds: list[int], asked: str) -> Callable[[dict], None]:
    """The params change of a run against the stand-in (`asked` is `backend`) or of a replay
    of its cache (`asked` is "replay"): the same server address and model either way, so that
    a replay keys its lookups as the live run keyed its answers."""
    url = f"http://127.0.0.1:{PORT[backend]}"

    def change(params: dict) -> None:
        params["seeds"] = list(seeds)
        params["lm"]["backend"] = asked
        if asked == "replay":
            params["lm"]["replay_of"] = backend
        params["lm"][backend]["base_url"] = url if backend == "anthropic" else f"{url}/v1"
        params["lm"][backend]["model"] = f"standin-{backend}"

    return change


def run_backend(backend: str, clone: Path, seeds: list[int]) -> dict:
    model = CompetentModel(CloneHidden(clone), wrong_first=True)
    change = standin_params(backend, seeds, backend)

    # a response cache or DVC's run cache left by an earlier run in a reused --workdir would
    # answer what the server is to bill: every question goes to the stand-in once
    shutil.rmtree(clone / "data" / "lm-cache" / backend, ignore_errors=True)
    os.environ.setdefault("ANTHROPIC_API_KEY", "standin")
    os.environ.setdefault("OPENAI_API_KEY", "standin")
    began = time.perf_counter()
    with FakeMessagesAPI(responder=model, port=PORT[backend]):
        run_changed(clone, change, f"lm.backend {backend} against the stand-in", run_cache=False)
    seconds = time.perf_counter() - began
    return {
        "seconds": seconds,
        "gaps": sorted(set(model.gaps)),
        "billed_tokens": dict(model.billed),
        **measured(clone, backend),
    }


def measured(clone: Path, backend: str) -> dict:
    metrics = json.loads((clone / "reports" / "metrics.json").read_text())
    cells, baselines = {}, {}
    for part in ("table1", "beyond_vocabulary"):  # the vocabulary's columns, then code's
        table = metrics.get(part, {})
        for column, cell in table.get("ALGAE", {}).items():
            for shift, v in cell.items():
                if column in table.get(CEILING, {}):
                    cells[f"{column} {shift}"] = (v["mean"], table[CEILING][column][shift]["mean"])
                    baselines[f"{column} {shift}"] = tuple(
                        table.get(m, {}).get(column, {}).get(shift, {}).get("mean")
                        for m in ("LM-Feature", "LM-Reward")
                    )
    last_iteration = {c: curves["ALGAE"][-1] for c, curves in metrics.get("iterative", {}).items()}
    wrong = recovered = 0
    longest: dict[str, int] = {}
    used = dict.fromkeys(TOKEN_KINDS.values(), 0)
    params = yaml.safe_load((clone / "params.yaml").read_text())
    paths = [
        path
        for group in params["groups"]
        for protocol in params["protocols"]
        for path in record_paths(
            clone / "data" / group / protocol["name"], len(params["loop"]["fits"])
        )
    ]
    for path in paths:
        for row in pq.read_table(path).to_pylist():
            exchanges = json.loads(row["exchanges"]) if row["exchanges"] else []
            # every exchange a question took, the ones the response cache answered again
            # included (records leave out where an answer came from, so that a rerun on a
            # warm cache writes the same bytes): what the stand-in billed is counted apart
            for e in exchanges:
                usage = e.get("usage", {})
                query = row["query"].rsplit(":", 1)[-1]
                sent = sum(usage.get(counted, 0) for counted in SENT)
                longest[query] = max(longest.get(query, 0), sent)
                for counted, kind in TOKEN_KINDS.items():
                    used[kind] += usage.get(counted, 0)
            if row["query"].endswith("synthesize") and exchanges:
                first = exchanges[0].get("rejection") or ""
                could = not exchanges[0]["answer"].lstrip("`python\n").startswith("import os\n#")
                if "'os'" in first and could:  # a wrong first code of one it could write
                    wrong += 1
                    recovered += row["status"] != "failed"
    return {
        "cells": cells,
        "baselines": baselines,
        "last_iteration": last_iteration,
        "wrong_first": wrong,
        "recovered": recovered,
        "longest_prompt_tokens": longest,
        "used_tokens": used,
        "lm_use": metrics.get("lm_use", []),
    }


def estimate(clone: Path, backend: str) -> dict:
    """algae estimate-cost on the clone's own offline run (run first, with the same seeds),
    with the one re-ask per code question that the stand-in's wrong first codes make."""
    out = clone / "standin-estimate.json"
    subprocess.run(
        ["algae", "estimate-cost", "--backend", backend, "--code-reasks", "1", "--out", str(out)],
        cwd=clone,
        env=venv_env(),
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return json.loads(out.read_text())["queries"][-1]


def offline_first(clone: Path, seeds: list[int]) -> None:
    def change(params: dict) -> None:
        params["seeds"] = list(seeds)

    run_changed(clone, change, "the offline backend (for estimate-cost)")


def markdown(found: dict[str, dict], estimates: dict[str, dict], seeds: list[int]) -> str:
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    lines = [
        "# The pipeline through the network backends, against a competent stand-in",
        "",
        f"Written by `benchmarks/standin_pipeline.py --write` (issue #33) from commit {head}, "
        f"seeds {', '.join(map(str, seeds))}: each backend's `dvc repro` against "
        "`tests/lm/competent_standin.py` on the loopback.",
        "",
    ]
    for backend, got in found.items():
        cells = got["cells"]
        used, billed = got["used_tokens"], got["billed_tokens"]
        sent = billed["input"] + billed["cache_write"] + billed["cache_read"]
        recorded = used["input"] + used["cache_write"] + used["cache_read"]
        reported = sum(r["input"] + r["cache_write"] + r["cache_read"] for r in got["lm_use"])
        e = estimates[backend]
        guessed = e["input"] + e["cache_write"] + e["cache_read"]
        gaps = [a - c for a, c in cells.values()]
        short = [k for k, (a, c) in cells.items() if a - c < -0.01]
        lines += [
            f"## {backend}",
            "",
            f"- `dvc repro` took {got['seconds']:.0f} s.",
            f"- ALGAE against the ceiling: mean gap {sum(gaps) / len(gaps):+.4f} over "
            f"{len(cells)} cells; {len(short)} cells more than 0.01 under: "
            f"{', '.join(short) or 'none'}.",
            f"- Deliberately wrong first codes: {got['wrong_first']}, recovered by the re-ask: "
            f"{got['recovered']}.",
            "- Longest prompt per query (tokens, 4 characters each): "
            + ", ".join(f"{q} {n}" for q, n in sorted(got["longest_prompt_tokens"].items()))
            + ".",
            f"- Tokens sent (input, cache writes and reads) as the stand-in billed them: "
            f"{sent:,}, estimated beforehand by `algae estimate-cost --code-reasks 1` from "
            f"the offline run: {guessed:,} ({(guessed - sent) / sent:+.0%}); received: "
            f"{billed['output']:,}, estimated {e['output']:,} "
            f"({(e['output'] - billed['output']) / billed['output']:+.0%}). The run's records "
            f"carry {recorded:,} sent and {used['output']:,} received: they count a question "
            "again where the response cache answered it (the second protocol asks many of "
            f"the first's); the report's language-model table, each question once, {reported:,}"
            f" sent ({'the same as billed' if reported == sent else 'not what was billed'}).",
            "- Columns with more than one missing term, ALGAE at the last iteration: "
            + ", ".join(f"{c} {v:.3f}" for c, v in sorted(got["last_iteration"].items()))
            + ".",
            f"- What the stand-in could not write or name: {'; '.join(got['gaps']) or 'nothing'}.",
            "",
            f"| cell | ALGAE | {CEILING} | {GAP} | LM-Feature | LM-Reward |",
            "|---|---|---|---|---|---|",
        ]
        for cell, (a, c) in cells.items():
            lm = " | ".join("" if v is None else f"{v:.3f}" for v in got["baselines"][cell])
            lines.append(f"| {cell} | {a:.3f} | {c:.3f} | {a - c:+.3f} | {lm} |")
        lines.append("")
    return "\n".join(lines)


def cache_archive(backend: str) -> Path:
    return RESULT.with_name(f"standin-cache-{backend}.tar.xz")


def pack_cache(clone: Path, backend: str) -> None:
    """The run's response cache for `backend`, packed beside the results (a few hundred KB):
    what a replay (`--replay`) answers from, with no server."""
    with tarfile.open(cache_archive(backend), "w:xz") as archive:
        folder = clone / "data" / "lm-cache" / backend
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                info = archive.gettarinfo(str(path), str(path.relative_to(folder.parent)))
                info.mtime, info.uid, info.gid, info.uname, info.gname = 0, 0, 0, "", ""
                with path.open("rb") as handle:
                    archive.addfile(info, handle)


def replay(clone: Path, backend: str, seeds: list[int]) -> dict:
    """The pipeline with `lm.backend: replay` of the packed cache: the same answers, keyed as
    the live run keyed them (the same server address and model in params), no server."""
    target = clone / "data" / "lm-cache"
    target.mkdir(parents=True, exist_ok=True)
    with tarfile.open(cache_archive(backend)) as archive:
        archive.extractall(target, filter="data")
    change = standin_params(backend, seeds, "replay")
    run_changed(clone, change, f"lm.backend replay of {backend}'s packed cache")
    return measured(clone, backend)


def main(argv: list[str]) -> None:
    backends = [argv[argv.index("--backend") + 1]] if "--backend" in argv else list(PORT)
    seeds = (
        [int(s) for s in argv[argv.index("--seeds") + 1].split(",")] if "--seeds" in argv else SEEDS
    )
    clone = workdir(argv) or Path(os.environ.get("TMPDIR", "/tmp")) / "algae-standin"
    if "--replay" in argv:
        for backend in backends:
            again = replay(clone, backend, seeds)["cells"]
            print(f"{backend}: the replay's ALGAE and ceiling per cell:", file=sys.stderr)
            print(json.dumps(again, indent=1))
        return
    offline_first(clone, seeds)  # one clone: each backend's run then redoes the asking stages
    estimates = {backend: estimate(clone, backend) for backend in backends}
    found = {}
    for backend in backends:
        found[backend] = run_backend(backend, clone, seeds)
        print(json.dumps({backend: found[backend]["cells"]}, indent=1), file=sys.stderr)
        if "--write" in argv:
            pack_cache(clone, backend)
    text = markdown(found, estimates, seeds)
    print(text)
    if "--write" in argv:
        RESULT.write_text(text + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
