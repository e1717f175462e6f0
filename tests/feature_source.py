"""Feature sources for tests of the static checks and the sandbox."""


def body(line: str) -> str:
    """`feature(states, scene)` whose one line is `line`, importing numpy as np."""
    return f"import numpy as np\n\ndef feature(states, scene):\n    {line}\n"
