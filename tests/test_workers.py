import os

import pytest

from algae.errors import AlgaeError
from algae.workers import Workers, available_cores, run_units, worker_count


def test_runs_on_a_pool_come_back_in_order_as_a_serial_run_gives_them():
    offset = 10  # a closure over the caller's state: the pool forks, nothing is pickled in

    def work(item: int) -> tuple[int, int]:
        return item + offset, os.getpid()

    items = list(range(7))
    serial = list(run_units(items, work, Workers(1)))
    pooled = list(run_units(items, work, Workers(2)))
    assert [value for value, _ in pooled] == [value for value, _ in serial] == list(range(10, 17))
    assert {pid for _, pid in serial} == {os.getpid()}
    assert os.getpid() not in {pid for _, pid in pooled}  # each ran in a worker process


def test_an_error_in_a_worker_reaches_the_stage_with_its_message():
    def work(item: int) -> int:
        if item == 3:
            raise AlgaeError(f"scene {item}: no trajectory clears the table")
        return item

    with pytest.raises(AlgaeError, match="scene 3: no trajectory clears the table"):
        list(run_units(range(5), work, Workers(2)))
    assert list(run_units(range(3), lambda i: i, Workers(2))) == [0, 1, 2]  # usable again


def test_one_item_or_one_worker_runs_in_this_process():
    assert not Workers(8).spreads(1) and not Workers(1).spreads(5) and Workers(2).spreads(2)
    assert Workers(ray=True).spreads(2) and not Workers(ray=True).spreads(1)
    assert list(run_units([4], lambda i: os.getpid(), Workers(4))) == [os.getpid()]


def test_the_workers_field_is_auto_ray_or_a_whole_number():
    assert worker_count("auto", "p.yaml") == Workers(available_cores())
    assert worker_count(3, "p.yaml") == Workers(3)
    assert worker_count("ray", "p.yaml") == Workers(ray=True)
    for bad in (0, -1, 1.5, True, "two"):
        with pytest.raises(AlgaeError, match=r"p\.yaml: field 'workers' should be 'auto', 'ray'"):
            worker_count(bad, "p.yaml")


def test_without_ray_installed_workers_ray_says_how_to_install_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed
    with pytest.raises(AlgaeError, match=r"needs Ray, which is an opt-in extra: pip install"):
        list(run_units(range(3), lambda i: i, Workers(ray=True)))


def test_runs_on_a_local_ray_instance_give_a_serial_runs_results_under_the_stages_limits():
    """The `ray` extra against a local Ray instance (skipped where Ray is not installed)."""
    ray = pytest.importorskip(
        "ray", reason="Ray is an opt-in extra: pip install -e '.[ray]' to run this test"
    )
    from algae.features.values import CodeFeatureRunner, run_code_with, runner_in_charge
    from algae.sandbox import SandboxLimits

    offset = 5

    def work(item: int) -> tuple[int, int, float]:
        return item * item + offset, os.getpid(), runner_in_charge().limits.wall_seconds

    limits = SandboxLimits(wall_seconds=7.5)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        with run_code_with(CodeFeatureRunner(limits)):
            got = list(run_units(list(range(6)), work, Workers(ray=True)))
            with pytest.raises(AlgaeError, match="scene 2: bad"):
                list(run_units([1, 2], _fails_at_two, Workers(ray=True)))
    finally:
        ray.shutdown()
    assert [value for value, _, _ in got] == [i * i + 5 for i in range(6)]
    assert os.getpid() not in {pid for _, pid, _ in got}
    assert {seconds for _, _, seconds in got} == {7.5}


def _fails_at_two(item: int) -> int:
    if item == 2:
        raise AlgaeError(f"scene {item}: bad")
    return item
