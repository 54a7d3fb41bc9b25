"""The sweep report: heat maps, stiffness curve and Fig. 4 from a sweep directory's files."""

import json

import numpy as np
import pytest

from jumpctl.cli.app import main
from jumpctl.exceptions import ResultFileError
from jumpctl.report.sweep import is_sweep_dir, write_sweep_report


@pytest.mark.slow
def test_sweep_report_heatmap_and_fig4(tmp_path):
    from PIL import Image

    out = tmp_path / "sweep"
    rc = main(
        ["sweep", "--cohort", "2", "--n-k", "3", "--n-t", "3", "--workers", "2", "--no-progress"]
        + ["--k-min", "2e5", "--k-max", "3.2e6", "--t-min", "0.6", "--t-max", "0.8"]
        + ["--out", str(out)]
    )
    assert rc == 0
    assert is_sweep_dir(out)
    assert main(["report", str(out)]) == 0
    for name in ("heatmap_subject0", "heatmap_subject1", "stiffness", "fig4"):
        img = np.asarray(Image.open(out / f"{name}.png").convert("L"), dtype=float)
        assert img.std() > 10, f"{name} is blank"
    page = (out / "report.md").read_text()
    assert "fig4.png" in page and "optimal k_AT" in page
    # the subjects' optima in the page are those of the summary
    s = json.loads((out / "summary.json").read_text())
    for sub in s["subjects"]:
        assert f"{sub['optimal_k_at_N_per_m']:.3g}" in page
    (out / "cases.csv").unlink()
    assert main(["report", str(out)]) == 2


def test_what_is_not_a_sweep(tmp_path):
    assert not is_sweep_dir(tmp_path)
    (tmp_path / "summary.json").write_text("{not json")
    assert not is_sweep_dir(tmp_path)
    (tmp_path / "summary.json").write_text("[1]")
    assert not is_sweep_dir(tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps({"kind": "jump"}))
    assert not is_sweep_dir(tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps({"kind": "sweep"}))
    assert is_sweep_dir(tmp_path)


def test_incomplete_sweep_directories_are_named(tmp_path):
    with pytest.raises(ResultFileError, match="sweep summary"):
        write_sweep_report(tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps({"kind": "sweep", "subjects": []}))
    with pytest.raises(ResultFileError, match="cases.csv"):
        write_sweep_report(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]
