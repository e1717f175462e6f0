"""Parse language-model answers, which are untrusted: exact shapes or a stated parse error."""

from __future__ import annotations

import ast
import json
import math
import re
from dataclasses import dataclass
from typing import Any

from algae.text import printable


class ParseError(Exception):
    """The answer does not have the requested shape; the message is told to the model, and
    printable, since it may quote the answer."""

    def __init__(self, message: object = "") -> None:
        super().__init__(printable(str(message)))


@dataclass(frozen=True)
class Proposal:
    name: str
    description: str
    confidence: float


_FENCE = re.compile(r"```([A-Za-z0-9_+-]*)[ \t]*\n(.*?)```", re.S)
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_ ()=.,-]{0,79}$")


def _only_block(text: str, languages: tuple[str, ...], what: str) -> str | None:
    """The body of the one fenced block that makes up the whole answer, or None if unfenced."""
    blocks = list(_FENCE.finditer(text))
    if not blocks:
        if "```" in text:
            raise ParseError(f"the {what} block is not closed (was the answer cut off?)")
        return None
    if len(blocks) > 1:
        raise ParseError(f"expected one {what} block, found {len(blocks)}")
    block = blocks[0]
    if text[: block.start()].strip() or text[block.end() :].strip():
        raise ParseError(f"write nothing outside the {what} block")
    if block.group(1).lower() not in languages:
        raise ParseError(f"the block should be marked as {languages[0]}, not '{block.group(1)}'")
    return block.group(2)


def parse_json_object(text: str) -> dict:
    """One JSON object, bare or as the only ```json block, with nothing around it."""
    body = _only_block(text.strip(), ("json", ""), "JSON")
    body = (text if body is None else body).strip()
    if not body.startswith("{"):
        raise ParseError("no JSON object found; reply with one JSON object and nothing else")
    try:
        value, end = json.JSONDecoder().raw_decode(body)
    except json.JSONDecodeError as exc:
        raise ParseError(f"the JSON is not valid ({exc.msg} at character {exc.pos})") from None
    except (RecursionError, MemoryError):
        raise ParseError("the JSON is nested too deeply to read; write a flat object") from None
    if body[end:].strip():
        raise ParseError("write nothing after the JSON object")
    if not isinstance(value, dict):
        raise ParseError("the answer should be a JSON object")
    return value


def parse_proposal(text: str) -> Proposal:
    value = parse_json_object(text)
    for field in ("name", "description", "confidence"):
        if field not in value:
            raise ParseError(f"the JSON object lacks the field '{field}'")
    name, description, confidence = value["name"], value["description"], value["confidence"]
    if not isinstance(name, str) or not _NAME.match(name.strip()):
        raise ParseError("'name' should be a short name of letters, digits and underscores")
    if not isinstance(description, str) or not description.strip():
        raise ParseError("'description' should be a non-empty sentence")
    if isinstance(confidence, bool) or not isinstance(confidence, int | float):
        raise ParseError("'confidence' should be a number from 0 to 1")
    if not math.isfinite(confidence) or not 0.0 <= confidence <= 1.0:
        raise ParseError(f"'confidence' is {confidence}; it should be a number from 0 to 1")
    return Proposal(name.strip(), printable(description.strip()), float(confidence))


def parse_function(text: str) -> str:
    """The source of exactly one function, given as the only ```python block of the answer."""
    body = _only_block(text.strip(), ("python", "py"), "python code")
    if body is None:
        raise ParseError("no ```python code block found; reply with one code block only")
    try:
        tree = ast.parse(body)
    except SyntaxError as exc:
        raise ParseError(f"the code does not parse: {exc.msg} (line {exc.lineno})") from None
    except (RecursionError, MemoryError):
        raise ParseError("the code is nested too deeply to read; write it plainly") from None
    functions = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
    if len(functions) != 1:
        raise ParseError(f"expected exactly one function, found {len(functions)}")
    return body.strip() + "\n"


def parse_feature_list(text: str, with_weights: bool) -> list[dict]:
    """The baselines' answers: {"features": [{"name", "description"[, "weight"]}, ...]}."""
    value = parse_json_object(text)
    features = value.get("features")
    if not isinstance(features, list) or not features:
        raise ParseError("'features' should be a non-empty list")
    out = []
    for i, entry in enumerate(features):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise ParseError(f"features[{i}] should be an object with a 'name'")
        if not isinstance(entry.get("description"), str):
            raise ParseError(f"features[{i}] lacks a 'description'")
        if with_weights:
            weight = entry.get("weight")
            if isinstance(weight, bool) or not isinstance(weight, int | float):
                raise ParseError(f"features[{i}] needs a numeric 'weight'")
            if not math.isfinite(weight):
                raise ParseError(f"features[{i}] has a weight that is not finite")
        out.append(
            {
                **entry,
                "name": printable(entry["name"]),
                "description": printable(entry["description"]),
            }
        )
    return out


#: Each query's answer as a JSON schema, for backends that take answers through a tool (tool
#: use, function calling). Its input is turned back into the text that the query's parser
#: reads (`tool_answer_text`), so that one set of checks serves both ways of answering.
_FEATURE: dict[str, Any] = {
    "type": "object",
    "properties": {
        "name": {"type": "string", "description": "a short snake_case name"},
        "description": {"type": "string", "description": "what it measures, in one sentence"},
    },
    "required": ["name", "description"],
}
ANSWER_SCHEMAS: dict[str, dict] = {
    "propose": {
        "type": "object",
        "properties": {
            **_FEATURE["properties"],
            "confidence": {"type": "number", "minimum": 0, "maximum": 1},
        },
        "required": ["name", "description", "confidence"],
    },
    "synthesize": {
        "type": "object",
        "properties": {
            "code": {"type": "string", "description": "the Python source of the one function"}
        },
        "required": ["code"],
    },
    "lm_feature": {
        "type": "object",
        "properties": {"features": {"type": "array", "items": _FEATURE}},
        "required": ["features"],
    },
    "lm_reward": {
        "type": "object",
        "properties": {
            "features": {
                "type": "array",
                "items": {
                    **_FEATURE,
                    "properties": {**_FEATURE["properties"], "weight": {"type": "number"}},
                    "required": ["name", "description", "weight"],
                },
            }
        },
        "required": ["features"],
    },
}


def tool_answer_text(query: str, given: object) -> str:
    """A tool call's input as the text answer its parser reads: the code as the one python
    block, anything else as its JSON (whose shape the parser then checks)."""
    if query == "synthesize" and isinstance(given, dict) and isinstance(given.get("code"), str):
        return f"```python\n{given['code'].strip()}\n```"
    return json.dumps(given, ensure_ascii=False)
