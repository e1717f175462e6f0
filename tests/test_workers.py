import os

import pytest

from algae.errors import AlgaeError
from algae.workers import available_cores, forks, run_units, worker_count


def test_runs_on_a_pool_come_back_in_order_as_a_serial_run_gives_them():
    offset = 10  # a closure over the caller's state: the pool forks, nothing is pickled in

    def work(item: int) -> tuple[int, int]:
        return item + offset, os.getpid()

    items = list(range(7))
    serial = list(run_units(items, work, workers=1))
    pooled = list(run_units(items, work, workers=2))
    assert [value for value, _ in pooled] == [value for value, _ in serial] == list(range(10, 17))
    assert {pid for _, pid in serial} == {os.getpid()}
    assert os.getpid() not in {pid for _, pid in pooled}  # each ran in a worker process


def test_an_error_in_a_worker_reaches_the_stage_with_its_message():
    def work(item: int) -> int:
        if item == 3:
            raise AlgaeError(f"scene {item}: no trajectory clears the table")
        return item

    with pytest.raises(AlgaeError, match="scene 3: no trajectory clears the table"):
        list(run_units(range(5), work, workers=2))
    assert list(run_units(range(3), lambda i: i, workers=2)) == [0, 1, 2]  # usable again


def test_one_item_or_one_worker_runs_in_this_process():
    assert not forks(1, 8) and not forks(5, 1) and forks(2, 2)
    assert list(run_units([4], lambda i: os.getpid(), workers=4)) == [os.getpid()]


def test_the_workers_field_is_auto_or_a_whole_number():
    assert worker_count("auto", "p.yaml") == available_cores() >= 1
    assert worker_count(3, "p.yaml") == 3
    for bad in (0, -1, 1.5, True, "two"):
        with pytest.raises(AlgaeError, match=r"p\.yaml: field 'workers' should be 'auto' or"):
            worker_count(bad, "p.yaml")
