"""The `algae` command: one subcommand per pipeline step."""

from __future__ import annotations

import typer

from stages.collect_demos import collect_demos
from stages.fit_irl import fit_irl
from stages.optimize import optimize
from stages.sanity import sanity
from stages.validate import validate

app = typer.Typer(
    no_args_is_help=True,
    add_completion=False,
    help="ALGAE: learn reward features from demonstrations. Each command is one pipeline stage.",
)
app.command("collect-demos")(collect_demos)
app.command("fit-irl")(fit_irl)
app.command("optimize")(optimize)
app.command("validate")(validate)
app.command("sanity")(sanity)

if __name__ == "__main__":
    app()
