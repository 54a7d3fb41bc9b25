"""Write the synthetic C3D fixture of tests/data (run from the repository root).

    python tests/data/make_fixtures.py

The file is the analytic countermovement jump of jumpctl.study.synthetic written as a lab's
C3D trial (jumpctl.study.c3d_write); its truth is tests/data/synthetic_cmj_2plates.json.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from jumpctl.io.results import to_jsonable
from jumpctl.study.c3d_write import write_analytic_c3d

HERE = Path(__file__).resolve().parent


def build_fixture(out_dir: Path = HERE) -> dict:
    truth = write_analytic_c3d(out_dir / "synthetic_cmj_2plates.c3d", analog_rate_Hz=1000.0)
    truth.pop("ankle_angle_rad")
    (out_dir / "synthetic_cmj_2plates.json").write_text(
        json.dumps(to_jsonable(truth), indent=2) + "\n"
    )
    return truth


def main(argv: list[str] | None = None) -> int:
    build_fixture()
    return 0


if __name__ == "__main__":
    sys.exit(main())
