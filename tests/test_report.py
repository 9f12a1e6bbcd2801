"""`kneesim report` through the real command: one self-contained HTML page, parsed."""

from __future__ import annotations

import base64
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

KNEESIM = [str(Path(sys.executable).parent / "kneesim")]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

NERVOUS_LEG = """\
ligament_model: viscoelastic
deficiencies: {ACL: 0.05}
excitation: {frequencies_hz: [30, 35]}
steady_state: {max_duration_s: 0.3}
parameters: {overrides: {contact.tibiofemoral.stiffness_n_per_m2: 1.0e8}}
output: {path: %s, save_histories: true}
"""


def kneesim(*args):
    return subprocess.run([*KNEESIM, *args], capture_output=True, text=True, timeout=600)


class Page(HTMLParser):
    """Headings, image sources, table cells, preformatted text and external references."""

    def __init__(self):
        super().__init__()
        self.headings: list[str] = []
        self.images: list[str] = []
        self.cells: list[str] = []
        self.pre: list[str] = []
        self.external: list[str] = []
        self._tag: list[str] = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self._tag.append(tag)
        if tag == "img":
            self.images.append(attrs.get("src", ""))
        for key in ("src", "href"):
            value = attrs.get(key, "")
            if value and not value.startswith(("data:", "#")):
                self.external.append(value)
        if tag in ("script", "link"):
            self.external.append(tag)

    def handle_endtag(self, tag):
        if self._tag and self._tag[-1] == tag:
            self._tag.pop()

    def handle_data(self, data):
        if not self._tag:
            return
        tag = self._tag[-1]
        if tag in ("h1", "h2", "h3"):
            self.headings.append(data.strip())
        elif tag in ("td", "th"):
            self.cells.append(data.strip())
        elif tag == "pre":
            self.pre.append(data)


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    result = tmp / "run.h5"
    scenario = tmp / "s.yaml"
    scenario.write_text(NERVOUS_LEG % result)
    assert kneesim("run", str(scenario)).returncode == 0
    out = tmp / "report.html"
    proc = kneesim("report", str(result), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    page = Page()
    page.feed(out.read_text())
    return page, result, out


@pytest.mark.slow  # one two-frequency run (shared fixture)
def test_the_page_has_every_section(reported):
    page, _, _ = reported
    for heading in ("Study", "Failed cases", "Figures", "Resonance", "Summary", "Scenario",
                    "Parameters", "Provenance", "Contents of the file"):  # fmt: skip
        assert heading in page.headings


@pytest.mark.slow  # one two-frequency run (shared fixture)
def test_figures_are_embedded_png_and_nothing_is_fetched(reported):
    page, _, _ = reported
    assert len(page.images) >= 2  # a time response per case and the frequency response
    for src in page.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == PNG_SIGNATURE
    assert page.external == []


@pytest.mark.slow  # one two-frequency run (shared fixture)
def test_tables_hold_the_results_scenario_parameters_and_provenance(reported):
    page, _, _ = reported
    assert "case_000" in page.cells and "case_001" in page.cells
    assert "frequency [Hz]" in page.cells  # the run's frequency response
    assert "relative_amplitude [1]" in page.cells
    scenario = "".join(page.pre)
    assert "ACL: 0.05" in scenario and "frequencies_hz" in scenario
    row = page.cells.index("contact.tibiofemoral.stiffness_n_per_m2")
    assert page.cells[row + 1] == "1e+08"  # the value used
    assert page.cells[row + 2].startswith("override (shipped:")  # marked as an override
    assert any("Lenhart" in p for p in page.pre)  # the shipped set with its sources
    assert "git_commit" in page.cells and "kneesim_version" in page.cells
    assert "cases/case_000/fibres/force" in page.cells and "(time, fibre)" in page.cells


def test_a_sweep_report_lists_resonance_and_failed_cases(tmp_path):
    import numpy as np

    from kneesim.output.report import render_report
    from kneesim.output.sweep_results import CaseRecord, SweepLayout, create_sweep_file, write_cases

    layout = SweepLayout(conditions=("intact",), models=("elastic",), frequencies_hz=(30.0,),
                         amplitudes_m=(1e-3,), strengths=np.ones((1, 10)),
                         case_ids=("case_0000",), case_hashes=("h0",),
                         case_grid_index=np.zeros((1, 3), dtype=int))  # fmt: skip
    header = {"exercise": "nervous_leg", "scenario_yaml": "exercise: nervous_leg\n",
              "parameters_yaml": "name: lenhart2015\n", "provenance": {"git_commit": "x"},
              "solver": {}}  # fmt: skip
    path = tmp_path / "sweep.h5"
    create_sweep_file(path, layout, header, [{"label": "intact", "hash": "c0",
                                              "deficiencies": {}}])  # fmt: skip
    failed = CaseRecord(hash="h0", status="failed", message="step size underflow at t=0.1 s",
                        frequency_hz=30.0, amplitude_m=1e-3, viscoelastic=False, index=0)
    write_cases(path, layout, [failed])
    page = Page()
    page.feed(render_report(path, []))
    assert "step size underflow at t=0.1 s" in page.cells
    assert "runs/case_0000" in page.cells


@pytest.mark.slow  # one two-frequency run (shared fixture)
def test_bad_inputs_are_one_line_errors(reported, tmp_path):
    _, result, _ = reported
    missing = kneesim("report", str(tmp_path / "none.h5"), "-o", str(tmp_path / "r.html"))
    assert missing.returncode == 2 and "Traceback" not in missing.stderr
    other = tmp_path / "notes.html"
    other.write_text("<html>my notes</html>")
    refused = kneesim("report", str(result), "-o", str(other))
    assert refused.returncode == 2 and "not a kneesim report" in refused.stderr
    assert other.read_text() == "<html>my notes</html>"


def test_an_output_that_is_not_a_regular_file_is_refused_without_opening_it(tmp_path):
    """A FIFO as -o would block a reader forever: refused from its type, exit 2."""
    import os

    fifo = tmp_path / "page.html"
    os.mkfifo(fifo)
    golden = Path(__file__).parent / "data" / "golden_sweep.h5"
    r = kneesim("report", str(golden), "-o", str(fifo))
    assert r.returncode == 2
    assert "not a regular file" in r.stderr and "Traceback" not in r.stderr


def test_an_output_name_the_file_system_refuses_is_one_line(tmp_path):
    """A name longer than the file system allows (255 bytes on ext4): exit 2, no traceback."""
    golden = Path(__file__).parent / "data" / "golden_sweep.h5"
    r = kneesim("report", str(golden), "-o", str(tmp_path / ("x" * 300 + ".html")))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "file name too long" in r.stderr
