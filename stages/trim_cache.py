"""trim-cache: keep the `sandbox.cache` store (features' counts, arm sets) within a size."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from algae.errors import AlgaeError
from algae.params import number
from algae.store import trim_store
from stages.shared.running import clear_errors
from stages.shared.settings import PARAMS_OPTION, load_params, sandbox_cache_folder


@clear_errors
def trim_cache(
    max_mb: float = typer.Option(
        None, help="Most megabytes to keep; default: params.yaml's sandbox.cache_mb."
    ),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Remove the least recently used counts and sets from the `sandbox.cache` folder until it
    holds at most `max_mb` megabytes. What a stage writes is the same with or without them; every
    change of algae's code makes new keys, so an untrimmed store only grows. `make pipeline`
    runs this after `dvc repro`."""
    params = load_params(params_file, "sandbox")
    section = params["sandbox"]
    folder = sandbox_cache_folder(section, f"{params_file}: sandbox")
    if folder is None:
        typer.echo("trim-cache: sandbox.cache names no folder; nothing to trim", err=True)
        return
    if max_mb is None:
        if "cache_mb" not in section:
            raise AlgaeError(
                f"{params_file}: field 'sandbox.cache_mb' is missing: the most megabytes the "
                "store keeps (or pass --max-mb)"
            )
        max_mb = number(section, "cache_mb", f"{params_file}: sandbox", at_least=0)
    elif max_mb < 0:
        raise AlgaeError(f"--max-mb is {max_mb:g}, expected a number of megabytes >= 0")
    if not folder.is_dir():
        typer.echo(f"trim-cache: {folder} does not exist yet; nothing to trim", err=True)
        return
    done = trim_store(folder, int(max_mb * (1 << 20)))
    print(
        f"trim-cache: {folder}: removed {done.removed} files ({done.freed / (1 << 20):.0f} MB), "
        f"kept {done.kept} ({done.kept_bytes / (1 << 20):.0f} MB of at most {max_mb:g})",
        file=sys.stderr,
    )
