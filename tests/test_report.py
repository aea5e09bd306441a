"""`hhc report`: one self-contained HTML page whose numbers are the commands' JSON."""

from __future__ import annotations

import base64
import json
import math
import os
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest

from tests.cli import assert_refused, run

#: A smaller report than the default (two controllers, two perturbation runs, no speed
#: search, one sweep) so the test runs in well under a minute; every code path is the same.
FAST = [
    "--controllers",
    "pi-eq30,lookahead-sensor",
    "--robust-runs",
    "2",
    "--no-speed",
    "--sweep",
    "delay-v1",
]


class _Tables(HTMLParser):
    """Every ``<table id=...>``'s cells (data-key, data-value, text) and every image."""

    def __init__(self):
        super().__init__()
        self.tables: dict[str, list[tuple[str | None, str | None, str]]] = {}
        self.images: list[dict[str, str]] = []
        self._table: str | None = None
        self._cell: dict[str, str] | None = None
        self._text: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = a["id"]
            self.tables[self._table] = []
        elif tag == "td" and self._table:
            self._cell, self._text = a, []
        elif tag == "img":
            self.images.append(a)

    def handle_data(self, data):
        if self._cell is not None:
            self._text.append(data)

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self.tables[self._table].append(
                (self._cell.get("data-key"), self._cell.get("data-value"), "".join(self._text))
            )
            self._cell = None
        elif tag == "table":
            self._table = None


def _at(obj, path: str):
    """``obj`` at a dotted ``path``; a key may itself hold dots (``rows.0.actuator.delay_s``)."""
    while path and not (isinstance(obj, dict) and path in obj):
        head, _, path = path.partition(".")
        obj = obj[int(head)] if isinstance(obj, list) else obj[head]
    return obj[path] if path else obj


def _same(shown: str, value) -> bool:
    """``data-value`` (as the page writes it) against the JSON value, exactly."""
    if value is None:
        return shown == "null"
    if isinstance(value, bool):
        return shown == ("true" if value else "false")
    if isinstance(value, float):
        return float(shown) == value or (math.isnan(value) and shown == "nan")
    return shown == str(value)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    from hhc.cli import main  # in-process, as tests.cli.run does (capsys is per test)

    with pytest.raises(SystemExit) as info:
        main(["report", "--out", str(out), *FAST])
        raise SystemExit(0)
    assert (info.value.code or 0) == 0
    return out


def test_report_files_and_sections(report):
    html = (report / "report.html").read_text(encoding="utf-8")
    for section in (
        "binding",
        "machine",
        "modes",
        "limits",
        "plots",
        "experiments",
        "compare",
        "whatif",
    ):
        assert f"id='{section}'" in html
    assert "http://" not in html and "https://" not in html  # nothing fetched: self-contained
    parsed = _Tables()
    parsed.feed(html)
    # every figure is embedded as a PNG data URI and also written as a file
    assert len(parsed.images) >= 10
    prefix = "data:image/png;base64,"
    for img in parsed.images:
        assert img["src"].startswith(prefix)
        files = list((report / "figures").rglob(img["data-file"]))
        assert len(files) == 1, f"{img['data-file']}: {len(files)} files"
        assert base64.b64decode(img["src"][len(prefix) :]) == files[0].read_bytes()
    assert len(list((report / "figures").rglob("*.png"))) == len(parsed.images)
    assert "The binding limit for this machine is the transport delay" in html


@pytest.mark.slow  # runs limits, simulate, compare and sweep again to compare cell by cell
def test_report_numbers_equal_the_commands_json(report, capsys, tmp_path):
    """Every number in the report comes from the code paths of hhc limits,
    hhc simulate, hhc compare and hhc sweep; checked cell by cell against their --json."""
    parsed = _Tables()
    parsed.feed((report / "report.html").read_text(encoding="utf-8"))

    def cli_json(*args):
        code, out, err = run(capsys, *args)
        assert code == 0, err
        return json.loads(out)

    sources = {
        "machine-table": cli_json("machine", "--json"),
        "limits-table": cli_json("limits", "--json", "--out", str(tmp_path / "limits")),
        "compare-paper-blocks": cli_json(
            "compare", "paper-blocks", *FAST[:5], "--out", str(tmp_path / "cmp"), "--json"
        ),
        "sweep-delay-v1": cli_json("sweep", "delay-v1", "--out", str(tmp_path / "sweep"), "--json"),
    }
    sources["modes-table"] = sources["limits-table"]
    for name in ("paper-step", "paper-bode", "paper-blocks"):
        sources[f"sim-{name}"] = cli_json("simulate", name, "--json")
    assert set(sources) <= set(parsed.tables)
    for table_id, source in sources.items():
        keyed = [(k, v, text) for k, v, text in parsed.tables[table_id] if k is not None]
        assert len(keyed) >= 6, table_id  # the table really carries numbers
        for key, shown, _text in keyed:
            value = _at(source, key)
            assert _same(shown, value), (table_id, key, shown, value)
    # and the displayed text is that value, formatted: spot checks against the paper's tables
    limits = {k: text for k, _, text in parsed.tables["limits-table"] if k}
    i = next(
        j for j, c in enumerate(sources["limits-table"]["cases"]) if c["name"] == "PI-eq30-delay0.3"
    )
    assert (
        limits[f"cases.{i}.bandwidth_hz"]
        == f"{sources['limits-table']['cases'][i]['bandwidth_hz']:.3f}"
    )
    blocks = {k: text for k, _, text in parsed.tables["sim-paper-blocks"] if k}
    assert (
        blocks["cases.2.rms_error_m"]
        == f"{100 * sources['sim-paper-blocks']['cases'][2]['rms_error_m']:.2f}"
    )


def test_report_json_parts_are_the_commands_objects(report, capsys):
    data = json.loads((report / "report.json").read_text(encoding="utf-8"))
    code, out, _ = run(capsys, "simulate", "paper-blocks", "--json")
    assert code == 0 and data["experiments"][2] == json.loads(out)
    assert data["binding_limit"]["binding"] == "delay"


@pytest.mark.parametrize(
    "args, named",
    [
        (["--controllers", "magic"], "--controllers magic"),
        (["--scenario", "paper-bode"], "--scenario paper-bode"),
        (["--sweep", "no-such-sweep"], "no-such-sweep"),
        (["--set", "travel.speed_m_s=nan"], "travel.speed_m_s"),
        (["--budget", "0.05:2"], "coverage"),
    ],
)
def test_report_bad_input_is_one_line_exit_2_and_writes_nothing(capsys, tmp_path, args, named):
    out = tmp_path / "rep"
    code, _, err = run(capsys, "report", "--out", str(out), *args)
    assert_refused(code, err, named, out=out)


def test_report_machine_file_reaches_every_part(capsys, tmp_path):
    machine = tmp_path / "slow-valve.toml"
    # the inertia about A must exceed m_h l_cgh^2: the two header keys are only valid together
    machine.write_text(
        'name = "slow valve, light header"\ndelay_s = 0.4\nm_h_kg = 4000.0\nI_h_kg_m2 = 18000.0\n',
        encoding="utf-8",
    )
    bad = tmp_path / "bad.toml"
    bad.write_text("delay_s = nan\n", encoding="utf-8")
    code, _, err = run(capsys, "report", "--machine", str(bad), "--out", str(tmp_path / "x"))
    assert code == 2 and "delay_s" in err and not (tmp_path / "x").exists()

    from hhc.params import load_machine
    from hhc.report import ReportPlan, run_report

    plan = ReportPlan(
        params=load_machine(machine),
        controllers=("pi-eq30",),
        robust_runs=0,
        speed=False,
        sweeps=("delay-v1",),
    )
    rep = run_report(plan, tmp_path / "rep")
    data = rep.to_dict()
    assert data["machine"]["delay_s"] == 0.4 and data["machine"]["m_h_kg"] == 4000.0
    assert [
        c["delay_s"]
        for c in data["limits"]["cases"]
        if "delay" in c["name"] and "nodelay" not in c["name"]
    ] == [0.4, 0.4]
    assert data["experiments"][2]["cases"][2]["delay_s"] == 0.4  # case 3 takes the machine's delay
    assert data["binding_limit"]["delay_s"] == 0.4
    # a swept key wins over the machine file's
    assert [r["actuator.delay_s"] for r in data["sweeps"][0]["rows"]] == [
        0.0,
        0.1,
        0.2,
        0.3,
        0.4,
        0.5,
    ]


def _chromium():
    browser, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if browser and driver:
        return browser, driver
    if os.environ.get("HHC_REQUIRE_BROWSER"):
        pytest.fail("HHC_REQUIRE_BROWSER is set but chromium/chromedriver are not installed")
    pytest.skip("chromium and chromedriver are not installed (.ci/run installs them)")


def test_report_renders_in_headless_chromium(report):
    """The page in a real browser: every figure loads, nothing is wider than the
    page; a full-page screenshot is kept in $HHC_ARTIFACTS (default test-artifacts/)."""
    browser, driver_path = _chromium()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = browser
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
        "--window-size=1280,900",
    ):
        opts.add_argument(flag)
    driver = webdriver.Chrome(service=Service(driver_path), options=opts)
    try:
        driver.get((report / "report.html").resolve().as_uri())
        images = driver.execute_script(
            "return Array.from(document.images).map(i => ({ok: i.complete && i.naturalWidth > 0, "
            "right: i.getBoundingClientRect().right, name: i.dataset.file}))"
        )
        assert len(images) >= 10
        assert all(i["ok"] for i in images), [i["name"] for i in images if not i["ok"]]
        width = driver.execute_script("return document.documentElement.clientWidth")
        assert driver.execute_script("return document.documentElement.scrollWidth") <= width
        # no image, table or paragraph reaches past the right edge of the page
        wide = driver.execute_script(
            "const w = document.documentElement.clientWidth;"
            "return Array.from(document.querySelectorAll('img, table, p, h1, h2, h3, figure'))"
            ".filter(e => e.getBoundingClientRect().right > w + 0.5).map(e => e.tagName + ' ' + (e.id || ''))"
        )
        assert wide == []
        artifacts = Path(os.environ.get("HHC_ARTIFACTS", "test-artifacts"))
        artifacts.mkdir(parents=True, exist_ok=True)
        height = driver.execute_script("return document.documentElement.scrollHeight")
        shot = driver.execute_cdp_cmd(
            "Page.captureScreenshot",
            {
                "format": "png",
                "captureBeyondViewport": True,
                "clip": {"x": 0, "y": 0, "width": width, "height": height, "scale": 1},
            },
        )
        path = artifacts / "report-screenshot.png"
        path.write_bytes(base64.b64decode(shot["data"]))
        assert path.stat().st_size > 50_000
    finally:
        driver.quit()


def test_report_starts_with_its_provenance(report):
    from hhc import __version__

    html = (report / "report.html").read_text(encoding="utf-8")
    assert html.index("id='provenance'") < html.index("id='binding'")
    data = json.loads((report / "report.json").read_text(encoding="utf-8"))["provenance"]
    assert data["hhc_version"] == __version__ and f"hhc {__version__}" in html
    assert data["command"].startswith("hhc report --out ") and data["machine_file"] is None
    assert "no machine file" in html


def test_report_runs_a_sweep_past_the_confirmation_size_only_with_yes(
    capsys, tmp_path, monkeypatch
):
    # as `hhc sweep`: more than hhc.resources.CONFIRM_SWEEP_POINTS (1e5) points need --yes;
    # the threshold is lowered to 2 here so that a 3-point sweep stands for a large one
    import hhc.report.study
    import hhc.resources
    from hhc.errors import InputError

    monkeypatch.setattr(hhc.resources, "CONFIRM_SWEEP_POINTS", 2)
    sweep = tmp_path / "three.toml"
    sweep.write_text(
        'name = "three"\nscenario = "paper-blocks"\ncase = "case3-combine-delay"\n'
        '[[parameters]]\npath = "actuator.delay_s"\nvalues = [0.1, 0.2, 0.3]\n',
        encoding="utf-8",
    )
    out = tmp_path / "rep"
    code, _, err = run(capsys, "report", "--sweep", str(sweep), "--out", str(out))
    assert_refused(code, err, "3 points", "pass --yes", out=out)

    # with --yes the plan is accepted; the report is stopped at its first computation
    def planned(*args, **kwargs):
        raise InputError("planned: the sweep was accepted")

    monkeypatch.setattr(hhc.report.study, "limits_study", planned)
    code, _, err = run(capsys, "report", "--sweep", str(sweep), "--yes", "--out", str(out))
    assert_refused(code, err, "planned: the sweep was accepted", out=out)
