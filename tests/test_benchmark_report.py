"""The benchmark report opens in headless Chromium with every image and video present and
no console errors. Skips, with the reason, where Chromium is not installed."""

from __future__ import annotations

import pytest

from robot_handover.eval.benchmark import runner as R
from robot_handover.eval.benchmark.browser import check_pages, find_chromium
from robot_handover.eval.benchmark.report import write_report

from test_benchmark import short_episodes


def test_report_loads_in_headless_chromium(tmp_path):
    if find_chromium() is None:
        pytest.skip("no Chromium on PATH: apt-get install chromium (make bench installs it)")
    eps = [e for e in short_episodes() if e.spec.tool in ("knife", "spoon")]
    R.run_benchmark(eps, tmp_path, progress=False)
    index = write_report(tmp_path, videos=1, gallery=2)
    pages = [index] + sorted((index.parent / "episodes").glob("*.html"))
    assert len(pages) == 3
    checks = check_pages(pages)
    for c in checks:
        assert c.ok, c
    assert checks[0].images >= 2 + 2  # two plots and two gallery renders
    assert sum(c.videos for c in checks) == 1  # the grasp that failed, filmed
    text = index.read_text()
    assert "small sample, n=2" in text and "stability" in text and "plan" in text
