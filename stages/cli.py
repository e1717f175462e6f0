"""The `algae` command: one subcommand per pipeline step."""

from __future__ import annotations

import os

# One BLAS thread: on these 2-core machines one thread is faster than two for this work, and
# it keeps floating-point sums in a fixed order. Set before numpy loads.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
# No transparent huge pages for numpy's large arrays (numpy asks the kernel for them on Linux):
# sampling an arm's trajectory set, a stage's commonest large work, makes and drops arrays of a
# few megabytes by the dozen, and took 1.6-1.9 times as long with them on this 2-core machine
# (benchmarks/huge_pages.py). The sandbox's process keeps numpy's default: its jobs fork.
os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")

import importlib  # noqa: E402
import sys  # noqa: E402
from typing import Any  # noqa: E402

import typer  # noqa: E402

#: subcommand -> (module, function). A stage's process imports only its own module: importing
#: every stage (pandas for the importers, matplotlib for the report, ...) cost each of the
#: pipeline's ~120 stage runs about half a second before any work (0.93 s -> 0.46 s for a
#: light stage's start-up).
COMMANDS = {
    "collect-demos": ("stages.collect_demos", "collect_demos"),
    "import-demos": ("stages.import_demos", "import_demos"),
    "init-features": ("stages.init_features", "init_features"),
    "ask": ("stages.ask", "ask"),
    "answer": ("stages.answer", "answer"),
    "fit-irl": ("stages.fit_irl", "fit_irl"),
    "optimize": ("stages.optimize", "optimize"),
    "validate": ("stages.validate", "validate"),
    "propose": ("stages.propose", "propose"),
    "synthesize": ("stages.synthesize", "synthesize"),
    "baselines": ("stages.baselines", "baselines"),
    "evaluate": ("stages.evaluate", "evaluate"),
    "report": ("stages.report", "report"),
    "sanity": ("stages.sanity", "sanity"),
    "summarize": ("stages.summarize", "summarize"),
    "check-intended": ("stages.check_intended", "check_intended"),
    "check-feature": ("stages.check_feature", "check_feature"),
    "show-queries": ("stages.show_queries", "show_queries"),
    "trim-cache": ("stages.trim_cache", "trim_cache"),
    "estimate-cost": ("stages.estimate_cost", "estimate_cost_command"),
}


def build_app(names: list[str]) -> typer.Typer:
    """The `algae` command with the named subcommands (in COMMANDS' order)."""
    app = typer.Typer(
        no_args_is_help=True,
        add_completion=False,
        help="ALGAE: learn reward features from demonstrations. Each command is one pipeline "
        "stage.",
    )

    @app.callback()
    def _group() -> None:
        """Keeps `algae <stage>` a subcommand even where only that stage is loaded."""

    for name, (module, function) in COMMANDS.items():
        if name in names:
            app.command(name)(getattr(importlib.import_module(module), function))
    return app


def main() -> None:
    """The console script: `algae <stage> ...` loads that stage alone; anything else (no
    argument, --help, an unknown name) loads them all, so that help lists every stage."""
    name = sys.argv[1] if len(sys.argv) > 1 else ""
    build_app([name] if name in COMMANDS else list(COMMANDS))()


def __getattr__(attribute: str) -> Any:
    """`stages.cli.app`: every subcommand (what tests invoke through typer's CliRunner)."""
    if attribute == "app":
        return build_app(list(COMMANDS))
    raise AttributeError(f"module {__name__!r} has no attribute {attribute!r}")


if __name__ == "__main__":
    main()
