import pytest

from algae.lm.parsing import ParseError, parse_feature_list, parse_function, parse_proposal

GOOD = '{"name": "stove_proximity", "description": "closeness to the stove", "confidence": 0.7}'
CODE = "import numpy as np\n\ndef feature(states, scene):\n    return states[:, 0]\n"


@pytest.mark.parametrize("text", [GOOD, f"```json\n{GOOD}\n```", f"  {GOOD}\n"])
def test_proposal_accepts_a_bare_or_fenced_object(text):
    p = parse_proposal(text)
    assert (p.name, p.description, p.confidence) == (
        "stove_proximity",
        "closeness to the stove",
        0.7,
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("The stove matters most.", "no JSON object found"),
        (f"Here is my answer: {GOOD}", "no JSON object found"),
        (f"{GOOD}\nI hope this helps.", "nothing after the JSON object"),
        (f"Sure!\n```json\n{GOOD}\n```", "nothing outside the JSON block"),
        (GOOD.replace("0.7", "1.5"), "it should be a number from 0 to 1"),
        (GOOD.replace("0.7", "-0.1"), "it should be a number from 0 to 1"),
        (GOOD.replace("0.7", '"high"'), "'confidence' should be a number"),
        (GOOD.replace("0.7", "NaN"), "it should be a number from 0 to 1"),
        ('{"name": "x", "confidence": 0.5}', "lacks the field 'description'"),
        ('{"name": "sto', "not valid"),
        (f"```json\n{GOOD}", "not closed"),
        ("[1, 2]", "no JSON object found"),
        (GOOD.replace('"stove_proximity"', '"rm -rf /; echo"'), "'name' should be a short name"),
    ],
)
def test_malformed_proposals_say_what_is_wrong(text, message):
    with pytest.raises(ParseError, match=message):
        parse_proposal(text)


def test_function_from_a_single_block():
    assert parse_function(f"```python\n{CODE}```") == CODE


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (CODE, "no ```python code block"),
        (f"Here is the code:\n```python\n{CODE}```", "nothing outside the python code block"),
        (f"```python\n{CODE}```\nThis computes x.", "nothing outside the python code block"),
        (f"```python\n{CODE}```\n```python\n{CODE}```", "expected one python code block, found 2"),
        (
            f"```python\n{CODE}\ndef other(states, scene):\n    return 1\n```",
            "exactly one function, found 2",
        ),
        ("```python\nx = 1\n```", "exactly one function, found 0"),
        (f"```python\n{CODE[:40]}", "not closed"),
        ("```python\ndef feature(states, scene:\n    return 1\n```", "does not parse"),
        (f"```javascript\n{CODE}```", "marked as python"),
    ],
)
def test_malformed_code_answers_say_what_is_wrong(text, message):
    with pytest.raises(ParseError, match=message):
        parse_function(text)


def test_feature_lists_for_the_baselines():
    text = '{"features": [{"name": "a", "description": "d", "weight": -2}]}'
    assert parse_feature_list(text, with_weights=True)[0]["weight"] == -2
    with pytest.raises(ParseError, match="needs a numeric 'weight'"):
        parse_feature_list('{"features": [{"name": "a", "description": "d"}]}', True)
    with pytest.raises(ParseError, match="non-empty list"):
        parse_feature_list('{"features": []}', False)


@pytest.mark.parametrize(
    "code",
    [
        "def feature(states, scene):\n    return " + "-" * 3000 + "states[:, 0]\n",
        "def feature(states, scene):\n    return states" + ".T" * 4000 + "[:, 0]\n",
    ],
)
def test_deeply_nested_code_is_a_parse_error_not_a_crash(code):
    with pytest.raises(ParseError):
        parse_function("```python\n" + code + "```")


def test_deeply_nested_json_is_a_parse_error_not_a_crash():
    deep = '{"name": "x", "description": "y", "confidence": ' + "[" * 100000 + "]" * 100000 + "}"
    with pytest.raises(ParseError):
        parse_proposal(deep)


def test_answer_text_is_made_printable_where_it_enters():
    esc = "\\u001b]0;owned\\u0007\\u202e"  # JSON escapes: a window title and a bidi override
    proposal = parse_proposal(
        '{"name": "near_stove", "description": "close ' + esc + '", "confidence": 0.5}'
    )
    assert proposal.description.isprintable() and "\\x1b" in proposal.description
    (entry,) = parse_feature_list(
        '{"features": [{"name": "a' + esc + '", "description": "b' + esc + '"}]}', False
    )
    assert entry["name"].isprintable() and entry["description"].isprintable()
    with pytest.raises(ParseError) as caught:
        parse_function("```pyth\x1bon\ndef feature(states, scene):\n    return 1\n```")
    assert str(caught.value).isprintable()
