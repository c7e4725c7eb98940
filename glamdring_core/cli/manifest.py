"""``glamdring manifest DIR``: verify a bundle's (or a prior's) artefacts against its ``manifest.json``, or re-sign
it after an intended edit (``--update``)."""

from __future__ import annotations

from pathlib import Path

import click

from glamdring_core.bundle.manifest import MANIFEST_FILE, check_all
from glamdring_core.cli.common import echo_json, handle_errors
from glamdring_core.verify.bundle_contents import resign


@click.command("manifest")
@click.argument("run_dir", metavar="DIR", type=click.Path(file_okay=False))
@click.option("--update", is_flag=True,
              help="Re-sign: check every artefact's content (robot files, ONNX shapes, policy weights, JSON schemas), "
                   "then write manifest.json anew. For an edit you made on purpose.")
@click.option("--json", "as_json", is_flag=True, help="Print the checked paths as JSON.")
@handle_errors
def manifest_cmd(run_dir: str, update: bool, as_json: bool) -> None:
    """Check that every artefact of DIR (a run directory or a pretrain output) is the one its run wrote: same size
    and SHA-256 as in DIR/manifest.json, none missing, none added. Exit 2 naming the first file that differs."""

    d = Path(run_dir)
    if update:
        paths = resign(d)
        verb = "re-signed"
    else:
        paths = check_all(d)
        verb = "verified"
    if as_json:
        echo_json({"directory": str(d), "manifest": str(d / MANIFEST_FILE), "action": verb, "paths": paths})
        return
    click.echo(f"{d / MANIFEST_FILE}: {verb} {len(paths)} artefacts")
