"""The JSON Schema files of summary.json and montecarlo.json (``docs/schema/``), written from
the summary models' schemas (:func:`ops_replay.products.schema.schema_texts`)::

    python -m ops_replay.sinks.schemas docs/schema/          # write them
    python -m ops_replay.sinks.schemas docs/schema/ --check  # exit 1 if one is out of date

Each file is written atomically (:mod:`.atomic`), all of them as one group: an interrupted or
failed regeneration leaves every previous file as it was and no temporary, and a symlink at a
file's path (or at the folder) is refused (one line, exit 2), never followed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import UserError, one_line
from ..products.schema import SCHEMAS, schema_texts
from ..products.summary import SummaryModel
from .atomic import atomic_group, output_folder, write_text

__all__ = ["PROG", "main", "stale_schemas", "write_schemas"]

PROG = "python -m ops_replay.sinks.schemas"


def write_schemas(out_dir: Path, schemas: dict[str, type[SummaryModel]] = SCHEMAS) -> list[Path]:
    """Write every schema file into ``out_dir`` (created), atomically and as one group;
    returns their paths. Raises ``OutputError`` for a symlink at a path, ``OSError`` when the
    folder cannot be written."""
    out_dir = output_folder(Path(out_dir))
    written = []
    with atomic_group():
        for name, text in schema_texts(schemas).items():
            written.append(write_text(out_dir / name, text))
    return written


def stale_schemas(out_dir: Path, schemas: dict[str, type[SummaryModel]] = SCHEMAS) -> list[str]:
    """The names of the schema files in ``out_dir`` that are missing or differ from the
    models' (nothing written)."""
    out_dir = Path(out_dir)
    return [
        name
        for name, text in schema_texts(schemas).items()
        if not (out_dir / name).is_file() or (out_dir / name).read_text(encoding="utf-8") != text
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog=PROG, description="Write the JSON Schemas of summary.json and montecarlo.json."
    )
    parser.add_argument("out_dir", type=Path, help="folder to write them to (docs/schema/)")
    parser.add_argument(
        "--check", action="store_true", help="write nothing; exit 1 if a file is out of date"
    )
    args = parser.parse_args(argv)
    if not args.check:
        try:
            paths = write_schemas(args.out_dir)
        except UserError as err:
            print(f"{PROG}: {err}", file=sys.stderr)
            return err.exit_code
        except OSError as err:
            print(f"{PROG}: {one_line(f'{args.out_dir}: cannot write: {err}')}", file=sys.stderr)
            return 2
        for path in paths:
            print(f"wrote {path}")
        return 0
    stale = stale_schemas(args.out_dir)
    for name in stale:
        print(f"{args.out_dir / name}: out of date (run {PROG} {args.out_dir})", file=sys.stderr)
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
