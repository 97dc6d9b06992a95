#!/usr/bin/env python3
"""Regenerate pinstt_cli/outputs/foxglove_schemas/ from the @foxglove/schemas npm package.

    python3 tools/vendor_foxglove_schemas.py            # the pinned VERSION below
    python3 tools/vendor_foxglove_schemas.py 2.2.0      # another release

Needs npm and node on PATH. ``npm pack`` downloads the package tarball (nothing is installed),
node loads its ``dist/jsonschema/index.js`` (the official JSON Schemas as JS objects) and the
schemas pinstt writes (SCHEMAS) become one JSON file each, ``<Name>.json``, with VERSION naming
the release. The tarball carries no LICENSE file (package.json says "MIT"); the committed
LICENSE is the foxglove-sdk repository's, the repository package.json names. This script checks
that the package still declares MIT and keeps that LICENSE; a tarball that does ship a LICENSE
replaces it.

After a regeneration, run ``make test``: tests/test_foxglove_schemas.py validates every scene and
map message of a real log against these files.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

PACKAGE = "@foxglove/schemas"
VERSION = "2.1.0"
SCHEMAS = ("SceneUpdate", "Grid")  # every foxglove schema pinstt's MCAP log writes
OUT = Path(__file__).resolve().parent.parent / "pinstt_cli" / "outputs" / "foxglove_schemas"

_DUMP_JS = """
const s = require(process.argv[1]);
const out = {};
for (const name of process.argv.slice(2)) {
  if (!(name in s)) { console.error("no schema " + name); process.exit(3); }
  out[name] = s[name];
}
process.stdout.write(JSON.stringify(out));
"""


def main(argv: list[str]) -> int:
    version = argv[1] if len(argv) > 1 else VERSION
    for tool in ("npm", "node"):
        if shutil.which(tool) is None:
            print(f"error: {tool} not found on PATH", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        name = subprocess.run(
            ["npm", "pack", "--silent", f"{PACKAGE}@{version}"],
            cwd=work,
            check=True,
            capture_output=True,
            text=True,
        ).stdout.split()[-1]
        with tarfile.open(work / name) as tar:
            tar.extractall(work, filter="data")
        pkg = work / "package"
        meta = json.loads((pkg / "package.json").read_text(encoding="utf-8"))
        if meta.get("version") != version or meta.get("license") != "MIT":
            print(
                f"error: {PACKAGE} {meta.get('version')} declares license "
                f"{meta.get('license')!r} (expected {version}, MIT)",
                file=sys.stderr,
            )
            return 1
        dumped = subprocess.run(
            ["node", "-e", _DUMP_JS, str(pkg / "dist" / "jsonschema" / "index.js"), *SCHEMAS],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        schemas = json.loads(dumped)
        OUT.mkdir(parents=True, exist_ok=True)
        for schema_name, schema in schemas.items():
            text = json.dumps(schema, indent=2, ensure_ascii=False) + "\n"
            (OUT / f"{schema_name}.json").write_text(text, encoding="utf-8")
        shipped = [p for p in pkg.iterdir() if p.name.upper().startswith("LICENSE")]
        if shipped:
            shutil.copyfile(shipped[0], OUT / "LICENSE")
        elif not (OUT / "LICENSE").is_file():
            print("error: the package ships no LICENSE and none is committed", file=sys.stderr)
            return 1
        (OUT / "VERSION").write_text(f"{PACKAGE} {version}\n", encoding="utf-8")
    print(f"wrote {', '.join(f'{s}.json' for s in SCHEMAS)} and VERSION ({version}) to {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
