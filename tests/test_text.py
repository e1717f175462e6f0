import numpy as np

from algae.text import MAX_VERDICT_CHARACTERS, capped, redacted, verdict


def test_redacted_removes_addresses_object_reprs_and_paths_but_keeps_arithmetic():
    text = redacted(repr((np, np.sum, map(abs, []))) + " at /work/x/y.py, 1/2, a / b, 0xdeadbeef")
    assert "0x" not in text and "/work" not in text and "numpy.py" not in text
    assert "<module>" in text and "<function>" in text and "<map>" in text
    assert "1/2" in text and "a / b" in text


def test_capped_says_how_much_was_left_out():
    assert capped("short", 10) == "short"
    long = capped("x" * 5000, 100)
    assert len(long) <= 100 and "more characters" in long


def test_a_verdict_is_printable_redacted_and_bounded():
    text = verdict("\x1b]0;t\x07 " * 2000 + repr(np.sum))
    assert text.isprintable() and len(text) <= MAX_VERDICT_CHARACTERS and "0x" not in text
