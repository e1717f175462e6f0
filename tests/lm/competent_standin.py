"""A stand-in for a competent language model, to test the prompts a real model reads.

It answers `propose` from the scene's hidden preference (the one term beyond the reward's
that a person would name, as a model that understood the contrast would), and it writes a
feature's code from the synthesize prompt's text alone: where the cup, the body or the hand
is in a state, how a rotation or a quaternion says which way an axis points, how objects are
looked up and what several objects of one type mean, and which numpy names the checks allow.
Where the prompt does not say one of these, it cannot write the code (PromptGap), so a test
through it fails when a prompt stops documenting what the code needs.

Its geometry is its own, as a model's would be: a kind's name says what is measured (hand_,
robot_ or none: from what; xy: in the horizontal plane; proximity: within a radius; ...).
With `wrong_first`, every first answer to a code question comes in a form the checks refuse
(an import of os), so that the re-ask is exercised on every question.

Served by tests/lm/fake_messages_api.FakeMessagesAPI (loopback only) as its responder.
"""

from __future__ import annotations

import json
import re
import threading
from collections.abc import Mapping, Sequence

from algae.lm.estimate import tokens
from algae.results import TOKEN_KINDS

ALLOWED = "What the code may use (the checks refuse anything else):"


class PromptGap(Exception):
    """What the prompt should have said for the code to be written."""


#: Which scene a prompt is about: texts that all appear in its prompts (its task line, or its
#: objects and its start and goal as rendered) -> its hidden terms beyond the reward's
#: first, (name, description) each.
Hidden = Mapping[tuple[str, ...], Sequence[tuple[str, str]]]


def propose_answer(user: str, hidden: Hidden) -> dict:
    """The first hidden term (name, description) of the prompt's scene that the reward does
    not account for yet, as a confident proposal."""
    terms = next((t for key, t in hidden.items() if all(k in user for k in key)), None)
    if not terms:
        raise PromptGap("no hidden preference is known for this prompt's scene")
    listed = user.split("already accounts for:", 1)[-1].split("\n\n", 1)[0]
    known = set(re.findall(r"^- ([^:]+):", listed, flags=re.M))
    for name, description in terms:
        if name not in known:
            return {"name": name, "description": description, "confidence": 0.9}
    name, description = terms[-1]
    return {"name": name, "description": description, "confidence": 0.1}


#: A common-sense guess from the task and the objects alone (LM-Feature, LM-Reward): keep
#: away from every object (the domain's plain distances to it, from each point that moves),
#: keep the carried thing upright, reach the goal. No radius: a model shown no motion has no
#: size to give one.
SCENE_ONLY = {
    "grid": (("nearest_distance",), ()),
    "arm": (("distance", "xy_distance"), ("tilt",)),
    "mobile": (("distance", "hand_distance"), ("hand_tilt",)),
}


def scene_only_answer(user: str, with_weights: bool) -> dict:
    """LM-Feature's (or, `with_weights`, LM-Reward's) answer: SCENE_ONLY's features of every
    object type the prompt lists; the reward's weights +0.5 on each distance, -1 on a tilt
    and on the distance to the goal."""
    family = "grid" if "The world is a grid" in user else "arm" if "(the cup)" in user else "mobile"
    listed = user.split("Objects in the scene", 1)[-1].split("\n\n", 1)[0]
    types = list(dict.fromkeys(re.findall(r"^- (\w+) \(", listed, flags=re.M)))
    if not types:
        raise PromptGap("the prompt lists no objects")
    distances, tilts = SCENE_ONLY[family]
    features = [
        (f"{kind}({t})", f"{kind.replace('_', ' ')} to the {t}", 0.5)
        for t in types
        for kind in distances
    ]
    features += [
        (f"{kind}(z)", "how far the carried thing tilts from upright", -1.0) for kind in tilts
    ]
    if with_weights:
        features.insert(0, ("distance(goal)", "distance to the goal", -1.0))
    keys = ("name", "description", "weight") if with_weights else ("name", "description")
    return {"features": [dict(zip(keys, f, strict=False)) for f in features]}


def feature_code(user: str) -> str:
    """The code of the prompt's feature, from what the prompt documents."""
    line = _field(user, r"^  ([^\n:]+\)?): ", "the feature's name")
    found = re.fullmatch(r"(\w+)\((\w+)(?:, r=([-0-9.e]+))?\)", line.strip())
    if found is None:
        raise PromptGap(f"the name {line!r} is not one this stand-in can read")
    kind, target, value = found.group(1), found.group(2), found.group(3)
    used: set[str] = set()
    if "tilt" in kind:
        body = _tilt(user, kind, target, used)
    else:
        body = _about_object(user, kind, target, None if value is None else float(value), used)
    allowed = user.split(ALLOWED, 1)[-1] if ALLOWED in user else ""
    for name in sorted(used):
        if not re.search(rf"\b{name}\b", allowed):
            raise PromptGap(f"the prompt does not list np.{name} among what the code may use")
    return "import numpy as np\n\n\ndef feature(states, scene):\n" + body


def _about_object(user: str, kind: str, target: str, value: float | None, used: set) -> str:
    start, stop = _measured_from(user, kind)
    several = _several_objects_rule(user, kind)
    used |= {"array", "sqrt", "maximum", several}
    lines = [
        f"    targets = np.array([o['position'] for o in scene['objects'] "
        f"if o['type'] == {target!r}], dtype=float)",
        f"    offset = states[:, None, {start}:{stop}] - targets[None, :, :]",
    ]
    planar = "xy" in kind.split("_") or kind == "on"
    if "z" in kind.split("_") or kind.endswith("height_above"):
        if value is None and kind.endswith("height_above"):
            raise PromptGap("a height feature without its height")
        height = 0.0 if value is None else value
        used.add("abs")
        lines.append(f"    per_object = np.abs(offset[:, :, -1] - {height!r})")
        lines.append(f"    return np.{several}(per_object, axis=1)")
        return "\n".join(lines) + "\n"
    squares = "offset[:, :, :2] ** 2" if planar else "offset ** 2"
    lines.append(f"    d = np.{several}(np.sqrt(({squares}).sum(axis=-1)), axis=1)")
    if kind.endswith("proximity"):
        if value is None:
            raise PromptGap("a proximity feature without its radius")
        lines.append(f"    return np.maximum(0.0, {value!r} - d)")
    elif kind == "on":
        lines.append("    return (d < 0.5).astype(float)")
    else:
        lines.append("    return d")
    return "\n".join(lines) + "\n"


def _measured_from(user: str, kind: str) -> tuple[int, int]:
    """Where, in a state, the point the feature is measured from is: the slice the prompt
    gives for the hand, the robot's body, the cup, or (a grid) the whole state."""
    if re.search(r"Row i is one robot state \[x, y\]", user):
        return 0, int(_field(user, r"shape \(N, (\d+)\)", "the state's width"))
    if kind.startswith("hand_"):
        return _slice(user, r"\[(\d+):(\d+)\] the hand's xyz", "where the hand is")
    mobile = re.search(r"the robot body's xyz", user)
    if kind.startswith("robot_") or mobile:
        return _slice(user, r"\[(\d+):(\d+)\] the robot body's xyz", "where the body is")
    return _slice(user, r"\(the cup\) is at \[(\d+):(\d+)\]", "where the cup is")


def _several_objects_rule(user: str, kind: str) -> str:
    """How a feature treats several objects of its type, as the prompt says: numpy's min
    (the nearest) or mean (the average). Standing on a cell of a type is standing on any."""
    described = _field(user, r"^  [^\n:]+\)?: (.+)$", "the feature's description")
    if kind == "on" or "nearest" in described:
        return "min"
    if re.search(r"distance to a type means the average distance to its objects", user):
        return "mean"
    if re.search(r"distance to a type is the distance to its nearest object", user):
        return "min"
    raise PromptGap("the prompt does not say what a feature of a type means with several objects")


def _tilt(user: str, kind: str, axis: str, used: set) -> str:
    index = "xyz".index(axis)
    if kind == "hand_tilt":
        start, _ = _slice(
            user,
            r"\[(\d+):(\d+)\] the hand's rotation as a quaternion \(x, y, z, w\)",
            "where the hand's quaternion is and its order",
        )
        formulas = _field(
            user,
            r"the z components of its x, y and z axes are (.+?), (.+?) and (.+?), each 1",
            "how far each of the hand's axes points up",
            group=index + 1,
        )
        expression = re.sub(r"(\d|\))\s*\(", r"\1 * (", formulas)
        expression = re.sub(r"\b([xyzw])\s+(?=[xyzw]\b)", r"\1 * ", expression)
        return (
            f"    x, y, z, w = (states[:, {start} + i] for i in range(4))\n"
            f"    return 1.0 - ({expression})\n"
        )
    start, stop = _slice(user, r"its rotation matrix at \[(\d+):(\d+)\]", "the cup's rotation")
    if "row by row" not in user or "third row" not in user:
        raise PromptGap("the prompt does not say how the rotation is stored or which row is up")
    used.add("reshape")
    return f"    return 1.0 - states[:, {start}:{stop}].reshape(-1, 3, 3)[:, 2, {index}]\n"


def _slice(user: str, pattern: str, what: str) -> tuple[int, int]:
    found = re.search(pattern, user)
    if found is None:
        raise PromptGap(f"the prompt does not say {what}")
    return int(found.group(1)), int(found.group(2))


def _field(user: str, pattern: str, what: str, group: int = 1) -> str:
    found = re.search(pattern, user, flags=re.M)
    if found is None:
        raise PromptGap(f"the prompt does not say {what}")
    return found.group(group)


#: The usage fields of either API, by the kind of token the report names them (the Messages
#: API's are TOKEN_KINDS; chat completions call input and output otherwise).
_BILLED_AS = {**TOKEN_KINDS, "prompt_tokens": "input", "completion_tokens": "output"}


class CompetentModel:
    """A FakeMessagesAPI responder: Messages API and chat completions bodies alike."""

    #: Claude's smallest cacheable prefix (tokens), as the stand-in plays its cache
    MIN_CACHED = 1024

    def __init__(self, hidden: Hidden, wrong_first: bool = False) -> None:
        self.hidden = hidden
        self.wrong_first = wrong_first
        self.gaps: list[str] = []
        self._written: set[str] = set()
        self._lock = threading.Lock()
        #: what the server billed, over every request it answered: the tokens a run sent and
        #: received (a question the response cache answered never reaches it)
        self.billed: dict[str, int] = dict.fromkeys(TOKEN_KINDS.values(), 0)

    def __call__(self, body: dict) -> dict:
        messages = [m for m in body["messages"] if m.get("role") != "system"]
        first = _text(messages[0])
        query = _query_of(body, first)
        try:
            if query == "propose":
                answer: dict = propose_answer(first, self.hidden)
            elif query in ("lm_feature", "lm_reward"):
                answer = scene_only_answer(first, with_weights=query == "lm_reward")
            else:
                code = feature_code(first)
                if self.wrong_first and len(messages) == 1:
                    code = "import os\n" + code
                answer = {"code": code}
        except PromptGap as gap:
            self.gaps.append(str(gap))
            answer = {"code": f"# {gap}"} if query == "synthesize" else {"name": ""}
        reply = _reply(body, query, answer)
        if "system" in body:
            self._play_cache(body, reply["usage"])
        with self._lock:
            for counted, kind in _BILLED_AS.items():
                self.billed[kind] += int(reply["usage"].get(counted, 0))
        return reply

    def _play_cache(self, body: dict, usage: dict) -> None:
        """Claude's prompt cache, as billed: a marked prefix (tools, system text, the turn
        that carries cache_control) of at least MIN_CACHED tokens is written the first time
        and read after, and those tokens leave input_tokens."""
        content = body["messages"][0]["content"]
        if not isinstance(content, list) or "cache_control" not in content[-1]:
            return
        prefix = json.dumps([body.get("tools") or "", body.get("system") or "", content])
        size = _prefix_tokens(body)
        if size < self.MIN_CACHED:
            return
        with self._lock:
            read = prefix in self._written
            self._written.add(prefix)
        usage["cache_read_input_tokens" if read else "cache_creation_input_tokens"] = size
        usage["input_tokens"] -= size


def _query_of(body: dict, first: str) -> str:
    """Which query a request asks: its tool's name says (give_<query>_answer), else its text."""
    for tool in body.get("tools") or []:
        name = tool.get("name") or tool.get("function", {}).get("name", "")
        found = re.fullmatch(r"give_(\w+)_answer", name)
        if found:
            return found.group(1)
    if "Write the code of this reward feature" in first:
        return "synthesize"
    if "already accounts for" in first:
        return "propose"
    return "lm_reward" if '"weight"' in first else "lm_feature"


def _text(message: dict) -> str:
    content = message["content"]
    if isinstance(content, str):
        return content
    return "".join(block.get("text", "") for block in content)


def _prefix_tokens(body: dict) -> int:
    """The tokens of what comes before the conversation goes on: the tool's definition, the
    system text and the first turn (OpenAI's first turn is the system text). Counted as
    `algae estimate-cost` counts (algae/lm/estimate.tokens): the stand-in has no tokenizer
    either, so a comparison of an estimate with its counts tests the questions counted."""
    system = body.get("system") or ""
    tool = json.dumps(body["tools"]) if body.get("tools") else ""
    return (
        tokens(system if isinstance(system, str) else json.dumps(system))
        + tokens(tool)
        + tokens(_text(body["messages"][0]))
    )


def _reply(body: dict, query: str, answer: dict) -> dict:
    """The answer in the API's own shape: a tool call where the request gave a tool, else
    text (the code as one python block, a proposal as its JSON); usage counted from what was
    sent (system text, every turn, the tool's definition) and what is answered."""
    from tests.lm.fake_messages_api import chat_completion, message

    text = f"```python\n{answer['code']}```" if query == "synthesize" else json.dumps(answer)
    sent = _prefix_tokens(body) + sum(tokens(_text(m)) for m in body["messages"][1:])
    received = tokens(json.dumps(answer) if body.get("tools") else text)
    if "system" in body:  # the Messages API
        reply = message(text, input_tokens=sent, output_tokens=received)
        if body.get("tools"):
            tool = body["tools"][0]["name"]
            reply["content"] = [{"type": "tool_use", "id": "t1", "name": tool, "input": answer}]
            reply["stop_reason"] = "tool_use"
        return reply
    reply = chat_completion(text, prompt_tokens=sent, completion_tokens=received)
    if body.get("tools"):
        function = body["tools"][0]["function"]["name"]
        call = {"name": function, "arguments": json.dumps(answer)}
        reply["choices"][0]["message"] = {
            "role": "assistant",
            "content": None,
            "tool_calls": [{"id": "c1", "type": "function", "function": call}],
        }
        reply["choices"][0]["finish_reason"] = "tool_calls"
    return reply
