"""Write the app's OpenAPI document to openapi/openapi.json (the checked-in copy).

python scripts/export_openapi.py          write it
python scripts/export_openapi.py --check  exit 1 when the file differs from the app
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = ROOT / "openapi" / "openapi.json"


def openapi_text() -> str:
    """The document as stable JSON text (sorted keys, 2-space indent, final newline)."""
    sys.path.insert(0, str(ROOT))
    from service.core.config import ServiceSettings
    from service.main import create_app

    # The document does not depend on settings; development mode needs no keys.
    app = create_app(ServiceSettings(development=True, host="127.0.0.1"))
    return json.dumps(app.openapi(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def main(argv: list[str]) -> int:
    text = openapi_text()
    if "--check" in argv:
        same = TARGET.exists() and TARGET.read_text(encoding="utf-8") == text
        print("openapi/openapi.json is up to date" if same else "openapi/openapi.json differs")
        return 0 if same else 1
    TARGET.parent.mkdir(parents=True, exist_ok=True)
    TARGET.write_text(text, encoding="utf-8")
    print(f"wrote {TARGET.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
