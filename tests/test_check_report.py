"""Issue 4: ``gearcad check``: report files, HTML that names its figures, one-line errors."""

from __future__ import annotations

import base64
import json
from html.parser import HTMLParser
from pathlib import Path

import pytest

from gearcad.checks.pipeline import check_all
from gearcad.cli import main


class _Figures(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.captions, self.title = [], [], ""
        self._cap = self._title = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a)
        self._cap = tag == "figcaption"
        self._title = tag == "title"

    def handle_endtag(self, tag):
        self._cap = self._title = False

    def handle_data(self, data):
        if self._cap:
            self.captions.append(data)
        if self._title:
            self.title += data


@pytest.fixture(scope="module")
def report(reference_design, exact_analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("check") / reference_design.name
    r = check_all(reference_design, out, angles=7, cs_principle="exact", progress=None,
                  analysis=exact_analysis, run_3d=True, angles_3d=1)
    return r


def test_report_files(report):
    d = Path(report["paths"]["dir"])
    names = sorted(p.name for p in d.iterdir())
    assert names == ["assembly.glb", "backlash.png", "contact.png", "interference_map.png",
                     "mesh.png",
                     "mesh_animation.gif", "report.html", "report.json", "sections.png",
                     "trajectories.png"]
    data = json.loads((d / "report.json").read_text(),
                      parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert len(data["map"]["clearance_right"]) == 160
    assert len(data["map"]["clearance_right"][0]) == 7
    assert len(data["backlash"]) == 10
    assert [c["section"] for c in data["coning"]] == ["front", "middle", "rear"]
    s = data["summary"]
    # the coning of the reference's face width makes the set interfere (front and rear)
    assert s["verdict"] == "interferes" and len(s["teeth_in_contact"]) == 7
    assert s["design_verdict"] == "meshes"
    assert [r["section"] for r in s["face_width"]] == ["front", "middle", "rear"]
    assert data["parts_check"]["band"] <= 1e-4 and "mesh_3d" not in data


def test_html_opens_and_names_every_figure(report):
    d = Path(report["paths"]["dir"])
    p = _Figures()
    p.feed((d / "report.html").read_text(encoding="utf-8"))
    p.close()
    assert report["name"] in p.title
    pngs = {q.name for q in d.glob("*.png")} | {q.name for q in d.glob("*.gif")}
    embedded = set()
    for img, cap in zip(p.images, p.captions):
        src = img["src"]
        gif = img["alt"].endswith(".gif")
        assert src.startswith("data:image/gif;base64," if gif else "data:image/png;base64,")
        magic = base64.b64decode(src.split(",", 1)[1])[:8]
        assert magic[:6] == b"GIF89a" if gif else magic == b"\x89PNG\r\n\x1a\n"
        assert img["alt"] in pngs and cap.startswith(img["alt"])
        embedded.add(img["alt"])
    assert len(p.images) == len(p.captions) == 7
    assert embedded == pngs


@pytest.mark.parametrize("argv, needle", [
    (["check", "no-such-template.toml"], "no such file"),
    (["check", "{ref}", "--angles", "1"], "--angles"),
    (["check", "{ref}", "--tessellation", "-1"], "--tessellation"),
    (["check", "{ref}", "--coning", "1.0", "1.0", "0"], "--coning"),
])
def test_bad_input_is_one_line_exit_2(argv, needle, reference_path, tmp_path, capsys):
    argv = [a.replace("{ref}", str(reference_path)) for a in argv] + ["--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err
    assert not any(tmp_path.iterdir())


def test_report_shows_the_tooth_data_of_tooth_data_json(report, exact_analysis):
    """The report's tooth-data table holds the numbers of ``tooth_data.json`` (the same
    record, written by ``gearcad build --formats drawing``) at the precision it prints."""
    import re

    from gearcad.core.tooth_data import tooth_data

    d = Path(report["paths"]["dir"])
    data = json.loads((d / "report.json").read_text())
    td = tooth_data(exact_analysis)
    assert data["tooth_data"]["flexspline"]["measurement_over_balls_mm"] == pytest.approx(
        td["flexspline"]["measurement_over_balls_mm"], abs=1e-12)
    page = (d / "report.html").read_text(encoding="utf-8")
    i = page.index("Tooth data and inspection dimensions")
    table = page[i:page.index("</table>", i)]
    rows = dict(re.findall(r"<tr><td>([^<]*)</td><td>([^<]*)</td><td>[^<]*</td></tr>", table))
    fs, cs = td["flexspline"], td["circular_spline"]
    over = "measurement over balls (FS) / between balls (CS) [mm]"
    assert float(rows[over]) == pytest.approx(fs["measurement_over_balls_mm"], abs=5e-5)
    assert float(rows["ball diameter [mm]"]) == pytest.approx(fs["ball_diameter_mm"], abs=5e-5)
    cells = re.findall(r"<tr><td>([^<]*)</td><td>([^<]*)</td><td>([^<]*)</td></tr>", table)
    cs_rows = {a: c for a, _, c in cells}
    assert float(cs_rows[over]) == pytest.approx(cs["measurement_between_balls_mm"], abs=5e-5)
    assert int(cs_rows["teeth"]) == cs["teeth"] == 162
    assert float(cs_rows["root diameter [mm]"]) == pytest.approx(cs["root_diameter_mm"],
                                                                 abs=5e-5)
