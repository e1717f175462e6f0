"""Parquet artifacts: every kind's schema declared once, checked reads, atomic writes.

Each stage of the pipeline reads and writes these tables and nothing else, so that a user can
open any step's output with pandas or pyarrow, and so that a broken or foreign file is caught at
the boundary with a message that names the file and the column instead of failing deep inside.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from algae import __version__
from algae.errors import AlgaeError

METADATA_KEY = b"algae"
SCHEMA_VERSION = 1


@dataclass(frozen=True)
class Column:
    name: str
    type: pa.DataType
    doc: str
    #: Numbers (and state vectors) must be finite unless NaN has a meaning here ("none").
    allow_nan: bool = False
    #: The values a text column may hold, where they are a fixed set.
    choices: tuple[str, ...] = ()


@dataclass(frozen=True)
class ArtifactKind:
    """One kind of table: its name, its columns and what it is for."""

    name: str
    doc: str
    columns: tuple[Column, ...]
    #: The columns that identify a row: no two rows of a table may share them.
    key: tuple[str, ...] = ()

    @property
    def schema(self) -> pa.Schema:
        return pa.schema([pa.field(c.name, c.type, nullable=False) for c in self.columns])

    @property
    def column_names(self) -> list[str]:
        return [c.name for c in self.columns]


@dataclass(frozen=True)
class Provenance:
    """What every artifact records about how it was made."""

    stage: str
    domain: str
    params_hash: str
    #: The language-model backends (identity JSON, as in LM records) whose answers this
    #: artifact rests on, directly or through its inputs; empty where no model was asked.
    lm_backends: tuple[str, ...] = ()

    def as_json(self, kind: ArtifactKind) -> bytes:
        record = {
            "kind": kind.name,
            "schema_version": SCHEMA_VERSION,
            "algae_version": __version__,
            "stage": self.stage,
            "domain": self.domain,
            "params_hash": self.params_hash,
            "lm_backends": [json.loads(b) for b in self.lm_backends],
        }
        return json.dumps(record, sort_keys=True).encode()


def params_hash(params: Mapping[str, Any]) -> str:
    """A short stable hash of the parameters a stage used (sorted-key JSON)."""
    text = json.dumps(params, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


_KEY = (
    Column("domain", pa.string(), "domain name, e.g. GridRobot"),
    Column("scenario", pa.string(), "scenario name, e.g. Stove"),
    Column("seed", pa.int64(), "the seed that sampled the scenes and demonstrations"),
)
_KEY_NAMES = tuple(c.name for c in _KEY)
SPLITS = ("train", "goal", "object", "query")
_ITERATIVE = (
    "the spec's `iterative`: several missing features, so the iterative figure, not Table 1"
)
#: What became of a language-model query (algae.lm.queries names them).
STATUSES = ("accepted", "rejected", "failed", "skipped")
METHODS = ("ALGAE", "Full-State", "LM-Feature", "LM-Reward", "Random")
#: demo-compare: the plan against the user's own demonstrations, by their reward (the default);
#: oracle-optimum: against the user's best of the whole set; oracle: within epsilon of a sampled
#: demonstration (the paper's); demo-rank: no hidden reward (algae/algorithm.py)
VALIDATION_MODES = ("demo-compare", "oracle-optimum", "oracle", "demo-rank")
#: The modes that read the hidden true reward.
ORACLE_MODES = ("demo-compare", "oracle-optimum", "oracle")
_STATE = pa.list_(pa.float64())

SCENES = ArtifactKind(
    "scenes",
    "Learner-visible scene descriptions: training scene and the Goal/Object-shift test scenes.",
    (
        *_KEY,
        Column("scene_id", pa.string(), "train, goal-0..n, object-0..n, query-0.. (asked)"),
        Column("split", pa.string(), "train | goal | object | query", choices=SPLITS),
        Column("description", pa.string(), "the scene as JSON: kind, task, objects, start, goal"),
    ),
    key=(*_KEY_NAMES, "scene_id"),
)
DEMOS = ArtifactKind(
    "demos",
    "Demonstrated trajectories, one row per state.",
    (
        *_KEY,
        Column("scene_id", pa.string(), "the scene the demonstration was given in"),
        Column("demo_id", pa.int64(), "index of the demonstration within its scene"),
        Column("t", pa.int64(), "time step"),
        Column("state", _STATE, "the state vector; its layout is the domain's"),
    ),
    key=(*_KEY_NAMES, "scene_id", "demo_id", "t"),
)
TRUE_REWARD = ArtifactKind(
    "true_reward",
    "HIDDEN: the simulated user's reward. Only collect-demos, oracle validation and evaluation.",
    (
        *_KEY,
        Column("feature", pa.string(), "canonical feature name"),
        Column("spec", pa.string(), "the feature as JSON (kind, object, parameters)"),
        Column("weight", pa.float64(), "its weight in the true reward"),
        Column("iterative", pa.bool_(), _ITERATIVE),
    ),
    key=(*_KEY_NAMES, "feature"),
)
WEIGHTS = ArtifactKind(
    "weights",
    "A learned reward: the feature set and its MaxEnt IRL weights, one row per feature.",
    (
        *_KEY,
        Column("feature", pa.string(), "canonical feature name"),
        Column("spec", pa.string(), "the feature as JSON (kind, object, parameters)"),
        Column("description", pa.string(), "the feature in words"),
        Column("weight", pa.float64(), "learned weight, in the feature's own units"),
        Column("log_likelihood", pa.float64(), "demonstrations' log-likelihood at the optimum"),
        Column("converged", pa.bool_(), "whether the optimizer reported convergence"),
    ),
    key=(*_KEY_NAMES, "feature"),
)
TRAJECTORIES = ArtifactKind(
    "trajectories",
    "Optimized trajectories under a learned reward, one row per state.",
    (
        *_KEY,
        Column("scene_id", pa.string(), "the scene the trajectory was planned in"),
        Column("traj_index", pa.int64(), "index in the scene's trajectory set"),
        Column("t", pa.int64(), "time step"),
        Column("state", _STATE, "the state vector"),
        Column("learned_reward", pa.float64(), "the trajectory's reward under the learned weights"),
    ),
    key=(*_KEY_NAMES, "scene_id", "t"),
)
VALIDATION = ArtifactKind(
    "validation",
    "Whether the optimized trajectory explains a demonstration.",
    (
        *_KEY,
        Column(
            "mode",
            pa.string(),
            "demo-compare (reward shortfall), oracle-optimum or oracle (true-feature distance) "
            "or a reward-free rule",
            choices=VALIDATION_MODES,
        ),
        Column(
            "demo_id",
            pa.int64(),
            "the demonstration it was compared against; -1: none (demo-compare, oracle-optimum)",
        ),
        Column("distance", pa.float64(), "the validation statistic"),
        Column("epsilon", pa.float64(), "the threshold"),
        Column("passed", pa.bool_(), "distance < epsilon (demo-compare: <= its tolerance)"),
    ),
    key=(*_KEY_NAMES,),
)

VERDICTS = ArtifactKind(
    "verdicts",
    "Only whether each scenario is done: what the loop (and propose) may know of validation.",
    (
        *_KEY,
        Column("passed", pa.bool_(), "the reward explains the demonstrations; stop asking"),
    ),
    key=(*_KEY_NAMES,),
)
FEATURES = ArtifactKind(
    "features",
    "A feature set for the next IRL fit: the previous features plus any accepted new one.",
    (
        *_KEY,
        Column("feature", pa.string(), "canonical feature name"),
        Column("spec", pa.string(), "the feature as JSON; synthesized ones carry their code"),
        Column("description", pa.string(), "the feature in words"),
        Column("added_in", pa.int64(), "the iteration that added it; -1 for the initial set"),
    ),
    key=(*_KEY_NAMES, "feature"),
)
LM_RECORDS = ArtifactKind(
    "lm_records",
    "One language-model query per scenario and seed: its outcome and every exchange.",
    (
        *_KEY,
        Column("iteration", pa.int64(), "ALGAE iteration"),
        Column("query", pa.string(), "propose | synthesize | lm_feature | lm_reward"),
        Column("status", pa.string(), "accepted | rejected | failed | skipped", choices=STATUSES),
        Column("reason", pa.string(), "why it was rejected, failed or skipped; empty if accepted"),
        Column("name", pa.string(), "the feature's name"),
        Column("description", pa.string(), "the feature's description"),
        Column("confidence", pa.float64(), "the stated confidence (NaN where none)", True),
        Column("code", pa.string(), "synthesized source (empty for other queries)"),
        Column("backend", pa.string(), "the backend's identity as JSON"),
        Column("exchanges", pa.string(), "every prompt and answer as JSON, re-asks included"),
        Column("input_tokens", pa.int64(), "tokens sent, summed over exchanges"),
        Column("output_tokens", pa.int64(), "tokens received, summed over exchanges"),
        Column("n_exchanges", pa.int64(), "exchanges, re-asks included (cached or not)"),
    ),
)

METHOD_REWARDS = ArtifactKind(
    "method_rewards",
    "The baselines' rewards (features and weights), one row per method and feature.",
    (
        *_KEY,
        Column("method", pa.string(), "Full-State | LM-Feature | LM-Reward", choices=METHODS[1:4]),
        Column("feature", pa.string(), "canonical feature name"),
        Column("spec", pa.string(), "the feature as JSON"),
        Column("description", pa.string(), "the feature in words"),
        Column("weight", pa.float64(), "its weight (IRL, or the language model's for LM-Reward)"),
    ),
    key=(*_KEY_NAMES, "method", "feature"),
)
EVALUATION = ArtifactKind(
    "evaluation",
    "Normalized true reward of each method's optimized trajectory in each test scene.",
    (
        *_KEY,
        Column(
            "method",
            pa.string(),
            "ALGAE | Full-State | LM-Feature | LM-Reward | Random",
            choices=METHODS,
        ),
        Column("iteration", pa.int64(), "ALGAE: the iteration whose reward was used; else -1"),
        Column("scene_id", pa.string(), "the test scene"),
        Column("split", pa.string(), "goal | object | train", choices=SPLITS),
        Column("traj_index", pa.int64(), "the chosen trajectory in the scene's set"),
        Column("normalized_reward", pa.float64(), "0 = worst trajectory of the set, 1 = best"),
        Column("iterative", pa.bool_(), _ITERATIVE),
        Column(
            "authored",
            pa.bool_(),
            "the hidden preference holds a term its author wrote as code, which no kind of the "
            "vocabulary is: a table of its own beside Table 1",
        ),
        Column(
            "final",
            pa.bool_(),
            "the reward the method hands over: every baseline's; ALGAE's at the last iteration "
            "whose plan validated, else at the one whose plan the user judged closest to their "
            "demonstrations (Table 1's rows)",
        ),
    ),
    key=(*_KEY_NAMES, "method", "iteration", "scene_id"),
)

QUERIES = ArtifactKind(
    "queries",
    "Where the learner asks the user for one more demonstration: one row per run that asks.",
    (
        *_KEY,
        Column("scene_id", pa.string(), "the query scene's id (query-0)"),
        Column("description", pa.string(), "the query scene as JSON, as in scenes.parquet"),
        Column("best", pa.string(), "the best candidate feature by held-out evidence"),
        Column("rival", pa.string(), "the best candidate of another family"),
        Column("margin", pa.float64(), "the best's lead over the rival (nats)"),
        Column(
            "standard_error",
            pa.float64(),
            "the lead's standard error over the held-out demonstrations (nats)",
        ),
        Column(
            "contenders",
            pa.string(),
            "JSON: each family's best that the best does not lead decisively, best first",
        ),
        Column(
            "information",
            pa.float64(),
            "mutual information (nats) between the right contender and the demonstration",
        ),
        Column("plans", pa.string(), "JSON: per contender, its likeliest trajectory's index"),
    ),
    key=_KEY_NAMES,
)

KINDS = {
    k.name: k
    for k in (
        SCENES,
        DEMOS,
        TRUE_REWARD,
        WEIGHTS,
        TRAJECTORIES,
        VALIDATION,
        VERDICTS,
        FEATURES,
        LM_RECORDS,
        METHOD_REWARDS,
        EVALUATION,
        QUERIES,
    )
}


def build_table(kind: ArtifactKind, rows: Iterable[Mapping[str, Any]]) -> pa.Table:
    """Rows (dicts) to a table with exactly the kind's schema."""
    rows = list(rows)
    missing = [c for c in kind.column_names if rows and c not in rows[0]]
    if missing:
        raise AlgaeError(f"{kind.name}: rows lack column(s) {missing}")
    return pa.Table.from_pylist(rows, schema=kind.schema)


def _temporary_sibling(path: Path) -> Path:
    """A name beside the file, its own per process and thread (a stage may write from a pool)."""
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")


def write_artifacts(items: Iterable[tuple[Path, ArtifactKind, pa.Table, Provenance]]) -> None:
    """Write several tables: each is checked and serialized first, and only when all are
    ready are they written and renamed into place (write_files), so a stage that fails midway
    leaves no half-written artifact that a later stage could mistake for a good one."""
    files: dict[Path, bytes] = {}
    for path, kind, table, provenance in items:
        table = _conform(table, kind, str(path))
        meta = dict(table.schema.metadata or {})
        meta[METADATA_KEY] = provenance.as_json(kind)
        buffer = pa.BufferOutputStream()
        pq.write_table(table.replace_schema_metadata(meta), buffer, compression="zstd")
        files[Path(path)] = buffer.getvalue().to_pybytes()
    write_files(files)


def _make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise AlgaeError(f"{folder}: is a file, where a folder for outputs should be") from None


def _require_replaceable(paths: list[Path]) -> None:
    """Refuse before the first rename what would make a later one fail (a folder where a file
    should go), so that a set of outputs is replaced all together or not at all."""
    for path in paths:
        if path.is_dir():
            raise AlgaeError(f"{path}: is a folder; expected a file path to write to")


def write_artifact(path: Path, kind: ArtifactKind, table: pa.Table, prov: Provenance) -> None:
    write_artifacts([(path, kind, table, prov)])


def _conform(table: pa.Table, kind: ArtifactKind, where: str) -> pa.Table:
    """Check a table against its kind and return it with exactly the declared columns."""
    names = set(table.column_names)
    for column in kind.columns:
        if column.name not in names:
            raise AlgaeError(
                f"{where}: missing column '{column.name}' (expected {column.type}: {column.doc})"
            )
        actual = table.schema.field(column.name).type
        if actual != column.type:
            raise AlgaeError(
                f"{where}: column '{column.name}' has type {actual}, expected {column.type}"
            )
        if table.column(column.name).null_count:
            raise AlgaeError(f"{where}: column '{column.name}' has missing values")
        if not column.allow_nan:
            _require_finite(table, column.name, kind, where)
        if column.choices:
            _require_choices(table, column, where)
    _require_unique(table, kind, where)
    return table.select(kind.column_names).cast(kind.schema)


def _require_finite(table: pa.Table, name: str, kind: ArtifactKind, where: str) -> None:
    """NaN or inf in a number or a state would pass silently through IRL and planning."""
    values = table.column(name).combine_chunks()
    per_row = None
    if pa.types.is_list(values.type) and pa.types.is_floating(values.type.value_type):
        flat = pc.is_finite(values.flatten())
        if pc.all(flat).as_py() is not False:
            return
        row_of = pc.list_parent_indices(values)
        per_row = int(pc.take(row_of, pc.indices_nonzero(pc.invert(flat)))[0].as_py())
    elif pa.types.is_floating(values.type):
        finite = pc.is_finite(values)
        if pc.all(finite).as_py() is not False:
            return
        per_row = int(pc.indices_nonzero(pc.invert(finite))[0].as_py())
    else:
        return
    raise AlgaeError(
        f"{where}: column '{name}' holds a value that is not finite (NaN or inf) in row "
        f"{per_row}{_row_key(table, kind, per_row)}"
    )


def _require_choices(table: pa.Table, column: Column, where: str) -> None:
    """A misspelt value ('ACCEPTED') would otherwise match no rule and be skipped silently."""
    found = set(pc.unique(table.column(column.name)).to_pylist()) - set(column.choices)
    if found:
        raise AlgaeError(
            f"{where}: column '{column.name}' holds {sorted(found)!r}, expected one of "
            f"{', '.join(column.choices)}"
        )


def _require_unique(table: pa.Table, kind: ArtifactKind, where: str) -> None:
    if not kind.key or table.num_rows == 0:
        return
    counts = table.group_by(list(kind.key)).aggregate([([], "count_all")])
    repeated = counts.filter(pc.greater(counts["count_all"], 1))
    if repeated.num_rows:
        first = {k: repeated[k][0].as_py() for k in kind.key}
        raise AlgaeError(
            f"{where}: {repeated.num_rows} row key(s) appear more than once, e.g. {first} "
            f"(rows of a {kind.name} table are identified by {', '.join(kind.key)})"
        )


def _row_key(table: pa.Table, kind: ArtifactKind, row: int) -> str:
    names = [k for k in kind.key if k in table.column_names] or [
        k for k in ("domain", "scenario", "seed") if k in table.column_names
    ]
    return f" ({', '.join(f'{k}={table[k][row].as_py()!r}' for k in names)})" if names else ""


def read_metadata(path: Path) -> dict[str, Any]:
    """The provenance record an artifact carries."""
    schema = _read_schema(Path(path))
    raw = (schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise AlgaeError(f"{path}: not an algae artifact (no '{METADATA_KEY.decode()}' metadata)")
    try:
        return json.loads(raw)
    except ValueError:
        raise AlgaeError(f"{path}: its '{METADATA_KEY.decode()}' metadata is not JSON") from None


def _read_schema(path: Path) -> pa.Schema:
    if not path.exists():
        raise AlgaeError(f"{path}: file not found")
    try:
        return pq.read_schema(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise AlgaeError(
            f"{path}: not a readable Parquet file (truncated or corrupt?): {exc}"
        ) from None


def lm_backends_of(paths: Iterable[Path]) -> tuple[str, ...]:
    """The language-model backends that the artifacts at `paths` rest on, each once, sorted:
    what an artifact made from them records, so that every artifact says which model's
    answers (if any) are behind it."""
    found = set()
    for path in paths:
        for identity in read_metadata(path).get("lm_backends", []):
            found.add(json.dumps(identity, sort_keys=True))
    return tuple(sorted(found))


def read_artifact(path: Path, kind: ArtifactKind) -> pa.Table:
    """Read a table and check that it is the expected kind with the declared columns."""
    path = Path(path)
    meta = read_metadata(path)
    if meta.get("kind") != kind.name:
        raise AlgaeError(f"{path}: holds a '{meta.get('kind')}' artifact, expected '{kind.name}'")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise AlgaeError(
            f"{path}: not a readable Parquet file (truncated or corrupt?): {exc}"
        ) from None
    return _conform(table, kind, str(path))


def group_rows(table: pa.Table, keys: tuple[str, ...]) -> dict[tuple, list[dict[str, Any]]]:
    """Rows grouped by the values of some columns, groups and rows in file order."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in table.to_pylist():
        groups.setdefault(tuple(row[k] for k in keys), []).append(row)
    return groups


def json_text(value: Any) -> str:
    """A JSON report as the pipeline writes them: indented, keys sorted (stable diffs)."""
    return json.dumps(value, indent=2, sort_keys=True) + "\n"


def write_json(path: Path, value: Any) -> None:
    """Write a JSON report atomically (temporary file, then rename), keys sorted."""
    write_text(path, json_text(value))


def write_text(path: Path, text: str) -> None:
    """Write a text report atomically (temporary file, then rename)."""
    write_files({Path(path): text})


def write_files(files: Mapping[Path, bytes | str]) -> None:
    """Write several outputs (text or bytes): each goes to a temporary file beside it, and
    only when every one is written, and nothing stands in the way of its name, are they
    renamed into place, one after another. A failure before the renames replaces nothing."""
    staged: list[tuple[Path, Path]] = []
    try:
        for path, content in files.items():
            path = Path(path)
            _make_folder(path.parent)
            tmp = _temporary_sibling(path)
            staged.append((tmp, path))
            if isinstance(content, str):
                tmp.write_text(content)
            else:
                tmp.write_bytes(content)
        _require_replaceable([path for _, path in staged])
        for tmp, path in staged:
            os.replace(tmp, path)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
