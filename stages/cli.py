"""The `algae` command: one subcommand per pipeline step."""

from __future__ import annotations

import typer

from stages.baselines import baselines
from stages.check_feature import check_feature
from stages.collect_demos import collect_demos
from stages.evaluate import evaluate
from stages.fit_irl import fit_irl
from stages.init_features import init_features
from stages.optimize import optimize
from stages.propose import propose
from stages.report import report
from stages.sanity import sanity
from stages.synthesize import synthesize
from stages.validate import validate

app = typer.Typer(
    no_args_is_help=True,
    add_completion=False,
    help="ALGAE: learn reward features from demonstrations. Each command is one pipeline stage.",
)
app.command("collect-demos")(collect_demos)
app.command("init-features")(init_features)
app.command("fit-irl")(fit_irl)
app.command("optimize")(optimize)
app.command("validate")(validate)
app.command("propose")(propose)
app.command("synthesize")(synthesize)
app.command("baselines")(baselines)
app.command("evaluate")(evaluate)
app.command("report")(report)
app.command("sanity")(sanity)
app.command("check-feature")(check_feature)

if __name__ == "__main__":
    app()
