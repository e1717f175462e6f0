import ast

import numpy as np
import pytest

from algae.features.guards import (
    GuardError,
    guarded_numpy,
    guarded_tree,
    helpers,
    modulo,
    value_set,
)


def run(source: str) -> dict:
    namespace = dict(helpers())
    exec(compile(guarded_tree(ast.parse(source)), "<test>", "exec"), namespace)
    return namespace


def test_modulo_refuses_text_and_keeps_numbers():
    assert modulo(7, 3) == 1 and modulo(-1.5, 1.0) == 0.5
    np.testing.assert_array_equal(modulo(np.arange(5.0), 2.0), np.arange(5.0) % 2.0)
    for text in ("%r", b"%c", np.str_("%s")):
        with pytest.raises(GuardError, match="formatting text"):
            modulo(text, (1,))


def test_the_rewritten_code_refuses_percent_on_text_and_address_hashed_sets():
    assert run("x = 7\nx %= 4\ny = 9 % 5")["x"] == 3
    with pytest.raises(GuardError):
        run("f = 'a%s'\ny = f % 1")
    with pytest.raises(GuardError):
        run("f = 'a%s'\nf %= 1")
    with pytest.raises(GuardError, match="a set may hold only"):
        run("s = {x for x in [None]}")
    assert run("s = {x for x in 'abc'}")["s"] == {"a", "b", "c"}


def test_a_set_keeps_pythons_own_order():
    source = "order = [w for w in {'a', 'bb', 'ccc', 'dddd', 'eeeee'}]\nk = 'q'\n"
    source += "other = [w for w in {k, 'r', 's', 't'}]"
    plain: dict = {}
    exec(source, plain)
    guarded = run(source)
    assert guarded["order"] == plain["order"] and guarded["other"] == plain["other"]


def test_value_set_accepts_numbers_text_and_tuples_only():
    assert value_set({1, 2.5, "a", b"b", (1, ("x", 2.0)), np.float64(3.0)})
    for odd in ({None}, {abs}, {(1, None)}, {frozenset({...})}):
        with pytest.raises(GuardError):
            value_set(odd)


def test_guarded_numpy_refuses_text_and_object_results_and_unfilled_masks():
    gnp = guarded_numpy()
    assert not hasattr(gnp, "save") and not hasattr(gnp, "lib")
    assert gnp.float64 is np.float64 and gnp.pi == np.pi and gnp.newaxis is None
    for make in (
        lambda: gnp.array(["a"]),
        lambda: gnp.full(1, None),
        lambda: gnp.zeros(2, "V8"),
        lambda: gnp.max(gnp.array([b"x"])),
    ):
        with pytest.raises(GuardError, match="numbers only"):
            make()
    mask = np.array([True, False])
    with pytest.raises(GuardError, match="where="):
        gnp.divide(np.ones(2), 2.0, where=mask)
    with pytest.raises(GuardError, match="where="):
        gnp.sqrt(np.ones(2), None, where=mask)
    out = gnp.divide(np.ones(2), 2.0, out=np.zeros(2), where=mask)
    assert out.tolist() == [0.5, 0.0]
    assert gnp.sum(np.ones(2), where=mask) == 1.0
    a = np.linspace(0.1, 3.0, 7)
    assert gnp.linalg.norm(a).tobytes() == np.linalg.norm(a).tobytes()
