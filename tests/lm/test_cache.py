import json
import multiprocessing

from algae.lm.cache import ANSWER, UNPARSEABLE, Entry, Reply, ResponseCache, exchange_key

IDENTITY = {"backend": "offline", "grammar": 1}


def key(user: str) -> str:
    return exchange_key(IDENTITY, "system", [{"role": "user", "content": user}], "ctx")


def test_miss_then_hit(tmp_path):
    cache = ResponseCache(tmp_path)
    assert cache.get(key("a")) is None
    entry = Entry(Reply("answer", "end_turn", {"input_tokens": 1, "output_tokens": 2}), ANSWER)
    cache.put(key("a"), entry)
    assert cache.get(key("a")) == entry
    assert cache.get(key("b")) is None


def test_key_depends_on_every_part():
    base = exchange_key(IDENTITY, "s", [{"role": "user", "content": "u"}], "c")
    assert base != exchange_key(
        {**IDENTITY, "grammar": 2}, "s", [{"role": "user", "content": "u"}], "c"
    )
    assert base != exchange_key(IDENTITY, "t", [{"role": "user", "content": "u"}], "c")
    assert base != exchange_key(IDENTITY, "s", [{"role": "user", "content": "v"}], "c")
    assert base != exchange_key(IDENTITY, "s", [{"role": "user", "content": "u"}], "d")


def test_corrupt_entry_is_a_miss_and_gets_replaced(tmp_path, capsys):
    cache = ResponseCache(tmp_path)
    k = key("a")
    cache.put(k, Entry(Reply("x", "end_turn", {}), ANSWER))
    path = next(tmp_path.rglob("*.json"))
    path.write_text(path.read_text()[:25])
    assert cache.get(k) is None
    assert "corrupt cache entry" in capsys.readouterr().err
    cache.put(k, Entry(Reply("y", "end_turn", {}), ANSWER))
    assert cache.get(k).reply.text == "y"


def test_entry_under_the_wrong_name_is_not_trusted(tmp_path):
    cache = ResponseCache(tmp_path)
    cache.put(key("a"), Entry(Reply("x", "end_turn", {}), ANSWER))
    source = next(tmp_path.rglob("*.json"))
    target = cache._path(key("b"))
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(source.read_text())
    assert cache.get(key("b")) is None


def test_unparseable_answers_are_marked(tmp_path):
    cache = ResponseCache(tmp_path)
    cache.put(key("a"), Entry(Reply("garbage", "end_turn", {}), UNPARSEABLE))
    assert cache.get(key("a")).status == UNPARSEABLE


def _writer(root: str, worker: int, n: int) -> None:
    cache = ResponseCache(root)
    for i in range(n):
        shared = Entry(Reply("same answer " * 200, "end_turn", {"output_tokens": i}), ANSWER)
        cache.put(key(f"shared-{i % 5}"), shared)
        cache.put(key(f"own-{worker}-{i}"), Entry(Reply(f"{worker}-{i}", "end_turn", {}), ANSWER))


def test_two_processes_writing_at_once_leave_only_whole_entries(tmp_path):
    context = multiprocessing.get_context("spawn")
    workers = [context.Process(target=_writer, args=(str(tmp_path), w, 60)) for w in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(60)
        assert w.exitcode == 0
    files = list(tmp_path.rglob("*"))
    assert not [f for f in files if f.name.startswith(".")]  # no temporary files left
    entries = [f for f in files if f.suffix == ".json"]
    assert len(entries) == 5 + 2 * 60
    for f in entries:
        record = json.loads(f.read_text())
        assert f.stem == record["key"]
    cache = ResponseCache(tmp_path)
    assert all(
        cache.get(key(f"own-{w}-{i}")).reply.text == f"{w}-{i}" for w in range(2) for i in range(60)
    )
