"""Write ``outputs.json``: the normalised digests of the golden commands' outputs.

    python tests/golden/make_fixture.py

Run it only in a commit that changes an output on purpose, and say in that commit why.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from commands import COMMANDS, run  # noqa: E402
from digests import folder_digests  # noqa: E402

from conftest import shared_data_dir  # noqa: E402

FIXTURE = HERE / "outputs.json"


def main() -> None:
    data = shared_data_dir()
    if data is None:
        raise SystemExit("the shared data folder is needed: set UAVTRACK_DATA or place ../shared/data beside the repo")
    fixture: dict[str, object] = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for name in COMMANDS:
            code, out = run(name, root, data)
            fixture[name] = {"exit_code": code,
                             "files": folder_digests(out, {str(out): "<out>", str(data): "<data>"})}
            print(f"{name}: exit {code}, {len(fixture[name]['files'])} files")  # type: ignore[index]
    FIXTURE.write_text(json.dumps(fixture, indent=1, sort_keys=True) + "\n")
    print(f"wrote {FIXTURE}")


if __name__ == "__main__":
    main()
