"""The `algae` command: one subcommand per pipeline step."""

from __future__ import annotations

import os

# One BLAS thread: on these 2-core machines one thread is faster than two for this work, and
# it keeps floating-point sums in a fixed order. Set before numpy loads.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import typer  # noqa: E402

from stages.answer import answer  # noqa: E402
from stages.ask import ask  # noqa: E402
from stages.baselines import baselines  # noqa: E402
from stages.check_feature import check_feature  # noqa: E402
from stages.collect_demos import collect_demos  # noqa: E402
from stages.evaluate import evaluate  # noqa: E402
from stages.fit_irl import fit_irl  # noqa: E402
from stages.import_demos import import_demos  # noqa: E402
from stages.init_features import init_features  # noqa: E402
from stages.optimize import optimize  # noqa: E402
from stages.propose import propose  # noqa: E402
from stages.report import report  # noqa: E402
from stages.sanity import sanity  # noqa: E402
from stages.show_queries import show_queries  # noqa: E402
from stages.summarize import summarize  # noqa: E402
from stages.synthesize import synthesize  # noqa: E402
from stages.validate import validate  # noqa: E402

app = typer.Typer(
    no_args_is_help=True,
    add_completion=False,
    help="ALGAE: learn reward features from demonstrations. Each command is one pipeline stage.",
)
app.command("collect-demos")(collect_demos)
app.command("import-demos")(import_demos)
app.command("init-features")(init_features)
app.command("ask")(ask)
app.command("answer")(answer)
app.command("fit-irl")(fit_irl)
app.command("optimize")(optimize)
app.command("validate")(validate)
app.command("propose")(propose)
app.command("synthesize")(synthesize)
app.command("baselines")(baselines)
app.command("evaluate")(evaluate)
app.command("report")(report)
app.command("sanity")(sanity)
app.command("summarize")(summarize)
app.command("check-feature")(check_feature)
app.command("show-queries")(show_queries)

if __name__ == "__main__":
    app()
