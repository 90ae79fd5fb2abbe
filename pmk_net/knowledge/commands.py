"""``pmk ontology``: check the release with HermiT, or export it as one file."""

from __future__ import annotations

import sys

import click

from pmk_net.errors import OntologyError


@click.group("ontology")
def ontology() -> None:
    """Check the PMK ontology with HermiT, or export it."""


@ontology.command("check")
@click.option("--profile/--no-profile", default=True, show_default=True,
              help="Also check the OWL 2 DL profile with the OWL API (needs a JDK).")
def check(profile: bool) -> None:
    """Check the release with HermiT and the OWL 2 DL profile.

    Exits 1 when it is inconsistent, a class is unsatisfiable or it breaks the profile.
    """
    from pmk_net.knowledge.ontology import (check_owl2_dl, check_with_hermit, ontology_files,
                                            ontology_hash)

    try:
        report = check_with_hermit()
    except OntologyError as exc:
        raise click.ClickException(str(exc)) from exc
    click.echo("files: " + ", ".join(p.name for p in ontology_files()))
    click.echo(f"release sha256: {ontology_hash()}")
    click.echo(str(report))
    ok = report.ok
    if profile:
        try:
            dl = check_owl2_dl()
        except OntologyError as exc:  # a JRE without a compiler: say so, do not fail
            click.echo(f"OWL 2 DL profile: not checked ({exc})")
        else:
            click.echo(str(dl))
            ok = ok and dl.ok
    if not ok:
        sys.exit(1)


@ontology.command("export")
@click.option("--format", "fmt", type=click.Choice(["ttl", "xml"]), default="ttl",
              show_default=True, help="Turtle, or RDF/XML (what owlready2 and old tools read).")
@click.option("-o", "--output", type=click.Path(dir_okay=False, writable=True), default=None,
              help="File to write (default: standard output).")
def export(fmt: str, output: str | None) -> None:
    """Write all layers as one Turtle or RDF/XML document.

    The owl:imports between the layers are left out: the one document holds them all.
    """
    from pmk_net.knowledge.ontology import export_text

    try:
        text = export_text(fmt)
    except OntologyError as exc:
        raise click.ClickException(str(exc)) from exc
    if output is None:
        click.echo(text, nl=False)
    else:
        with open(output, "w", encoding="utf-8") as fh:
            fh.write(text)
