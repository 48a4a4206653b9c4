"""Write the API's OpenAPI document (create_app().openapi()) as JSON, for the type generator."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from backend.api.app import create_app
from backend.settings import Settings


def main(out: Path) -> None:
    """Dump the schema of an app built on a throwaway data directory (nothing is served)."""
    with tempfile.TemporaryDirectory() as data_dir:
        settings = Settings(data_dir=Path(data_dir), secret_key="x" * 32, dashboard_dir=None)
        schema = create_app(settings).openapi()
    out.write_text(json.dumps(schema, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
