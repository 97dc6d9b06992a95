"""``pinstt validate`` and ``pinstt schema``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from ..atomic import atomic_write_text
from ..errors import EXIT_BAD_INPUT, SpecError
from ..spec import load_spec, spec_json_schema, spec_sha256
from . import app
from .common import JSON_OPTION_HELP, console, handle_errors, output_console, print_json


@app.command()
@handle_errors
def validate(
    specs: list[Path] = typer.Argument(
        ..., metavar="SPEC", help="Spec files to check.", show_default=False
    ),
    as_json: bool = typer.Option(False, "--json", help=JSON_OPTION_HELP),
) -> None:
    """Check spec files: syntax, types, unknown keys and the task geometry.

    Exit 0 when every file is valid, 2 otherwise. Prints on stdout one summary line per file,
    each invalid file's problems (file:line: field: message) above its line.

    Example: pinstt validate specs/*.yaml
    """
    out = output_console(as_json)
    files: list[dict[str, Any]] = []
    for path in specs:
        try:
            spec = load_spec(path)
        except SpecError as exc:
            for problem in exc.problems:
                out.print(SpecError.format_problem(*problem), markup=False)
            out.print(f"[red]invalid[/red] {path} ({len(exc.problems)} problem(s))")
            files.append(
                {
                    "path": str(path),
                    "valid": False,
                    "problems": [
                        {"file": f, "line": line, "field": field, "message": message}
                        for f, line, field, message in exc.problems
                    ],
                }
            )
            continue
        t = spec.task
        grid = "" if t.grid_map is None else f" + map ({t.grid_map.count} boxes)"
        digest = spec_sha256(spec)
        fleet = "" if t.agents is None else f", {len(t.agents)} agents"
        out.print(
            f"[green]valid[/green]   {path}: {spec.name}, n={t.dim}{fleet}, t_c={t.horizon:g}s, "
            f"{len(t.obstacles)} obstacle(s){grid}, plant {spec.system.plant}, "
            f"sha256 {digest[:12]}"
        )
        files.append(
            {
                "path": str(path),
                "valid": True,
                "problems": [],
                "name": spec.name,
                "dim": t.dim,
                "horizon_s": t.horizon,
                "obstacles": len(t.obstacles),
                "map_boxes": 0 if t.grid_map is None else t.grid_map.count,
                "agents": None if t.agents is None else list(t.agent_names or ()),
                "plant": spec.system.plant,
                "spec_sha256": digest,
            }
        )
    code = EXIT_BAD_INPUT if any(not f["valid"] for f in files) else 0
    if as_json:
        print_json("validate", code, ok=code == 0, files=files)
    if code:
        raise typer.Exit(code)


@app.command()
@handle_errors
def schema(
    output: Path | None = typer.Option(None, "-o", "--output", help="Write to a file."),
) -> None:
    """Print the JSON Schema of the spec (for yaml-language-server and other editors).

    Example: pinstt schema -o docs/spec.schema.json
    """
    text = json.dumps(spec_json_schema(), indent=2, sort_keys=True) + "\n"
    if output is None:
        typer.echo(text, nl=False)
    else:
        atomic_write_text(output, text)
        console.print(f"wrote {output}")
