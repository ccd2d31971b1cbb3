"""graphsim's HTML reports in a real browser: Debian's chromium, headless, through its
chromedriver. Each report is written by this build's `graphsim` (GRAPHSIM_BIN) with the
run's CSV beside it, opened from a file:// URL, and checked for what a user does with it."""

import csv
import os
import subprocess
from pathlib import Path

import pytest
from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

GRAPHSIM = os.environ.get("GRAPHSIM_BIN", "graphsim")
OUT = Path(os.environ.get("GRAPHSIM_BROWSER_OUT", "target/browser-tests")).resolve()
SHOTS = OUT / "screenshots"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver")

# Every shipped model with the scenario its report shows.
REPORTS = [
    ("torque_converter", "paper-forward"),
    ("rotational_msd", "step"),
    ("rlc_network", "switch-on"),
    ("driveline", "launch"),
]


def write_report(model, scenario):
    OUT.mkdir(parents=True, exist_ok=True)
    html, table = OUT / f"{model}-{scenario}.html", OUT / f"{model}-{scenario}.csv"
    subprocess.run(
        [GRAPHSIM, "simulate", model, "--scenario", scenario, "--out", table, "--report", html],
        check=True, capture_output=True, env={**os.environ, "SYMBOLICA_HIDE_BANNER": "1"},
    )
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    return html, rows


@pytest.fixture(scope="module")
def browser():
    options = Options()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--window-size=1400,1000"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


def open_report(browser, html):
    browser.get_log("performance")  # drop what earlier pages logged
    browser.get(html.as_uri())
    WebDriverWait(browser, 20).until(
        lambda d: d.execute_script("return document.body.dataset.ready") in ("true", "failed")
    )
    assert browser.execute_script("return document.body.dataset.ready") == "true"


def requests_made(browser, page):
    """Every URL the page asked for besides itself and inline data."""
    import json

    urls = []
    for entry in browser.get_log("performance"):
        message = json.loads(entry["message"])["message"]
        if message["method"] == "Network.requestWillBeSent":
            url = message["params"]["request"]["url"]
            if url != page and not url.startswith("data:"):
                urls.append(url)
    return urls


@pytest.mark.parametrize("model,scenario", REPORTS)
def test_each_report_opens_with_no_error_and_no_request(browser, model, scenario):
    html, rows = write_report(model, scenario)
    open_report(browser, html)
    errors = [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert errors == []
    assert requests_made(browser, html.as_uri()) == []
    # The plot holds the run the CSV holds: as many points, the same times.
    points = browser.execute_script("return window.graphsimReport.plot.data[0].length")
    assert points == len(rows)
    last = browser.execute_script("return window.graphsimReport.plot.data[0][arguments[0] - 1]", points)
    assert last == float(rows[-1]["t"])
    SHOTS.mkdir(parents=True, exist_ok=True)
    browser.save_screenshot(str(SHOTS / f"{model}-{scenario}.png"))


def test_the_omega_p_plot_zooms_and_reads_the_csv_at_the_cursor(browser):
    html, rows = write_report("torque_converter", "paper-forward")
    open_report(browser, html)
    series = browser.execute_script(
        "return window.graphsimReport.plot.series.findIndex(s => s.label.startsWith('omega_p '))"
    )
    assert series > 0
    values = browser.execute_script("return Array.from(window.graphsimReport.plot.data[arguments[0]])", series)
    assert values == [float(r["omega_p"]) for r in rows]
    # A zoom by the library's API, as a drag would make it, narrows the visible span.
    before = browser.execute_script("const s = window.graphsimReport.plot.scales.x; return [s.min, s.max]")
    browser.execute_script("window.graphsimReport.plot.setScale('x', {min: 5, max: 9})")
    after = browser.execute_script("const s = window.graphsimReport.plot.scales.x; return [s.min, s.max]")
    assert after == [5, 9] and before != after
    # A mouse drag across the plot zooms too.
    over = browser.find_element(By.CSS_SELECTOR, "#run-plot .u-over")
    webdriver.ActionChains(browser).move_to_element_with_offset(over, -200, 0).click_and_hold() \
        .move_by_offset(150, 0).release().perform()
    dragged = browser.execute_script("const s = window.graphsimReport.plot.scales.x; return [s.min, s.max]")
    assert 5 <= dragged[0] < dragged[1] <= 9 and dragged != after
    # Hovering: the legend reads the sample under the cursor, as the CSV has it.
    webdriver.ActionChains(browser).move_to_element_with_offset(over, 40, 0).perform()
    index = browser.execute_script("return window.graphsimReport.plot.cursor.idx")
    shown = browser.execute_script(
        "return document.querySelectorAll('#run-plot .u-legend tr.u-series')[arguments[0]]"
        ".querySelector('td.u-value').textContent", series)
    assert index is not None
    assert float(shown) == float(f"{float(rows[index]['omega_p']):.7g}")
    SHOTS.mkdir(parents=True, exist_ok=True)
    browser.save_screenshot(str(SHOTS / "torque_converter-zoomed.png"))


def test_the_free_stator_mode_shows_its_mass_matrix(browser):
    html, _ = write_report("torque_converter", "paper-forward")
    open_report(browser, html)
    entries = browser.execute_script(
        "return Array.from(document.querySelectorAll("
        "\"details[data-mode='22=free,flow=forward'] mtd[data-source]\")).map(e => e.dataset.source)"
    )
    for wanted in ("rho*Sp", "rho*St", "rho*Ss", "rho*L/A"):
        assert wanted in entries, entries
    # MathML is rendered as mathematics, not as text: each math element lays out a box.
    height = browser.execute_script(
        "return document.querySelector(\"details[data-mode='22=locked,flow=forward'] math\").getBoundingClientRect().height"
    )
    assert height > 40


def test_the_graph_drawing_is_in_the_report(browser):
    html, _ = write_report("torque_converter", "paper-forward")
    open_report(browser, html)
    edges = browser.execute_script("return document.querySelectorAll('#graph g.edge').length")
    assert edges == 29
    drawing = browser.find_element(By.CSS_SELECTOR, "#graph svg")
    SHOTS.mkdir(parents=True, exist_ok=True)
    drawing.screenshot(str(SHOTS / "torque_converter-graph.png"))


def test_a_run_of_100000_samples_is_small_and_opens_fast(browser):
    import time

    OUT.mkdir(parents=True, exist_ok=True)
    html = OUT / "torque_converter-100k.html"
    # paper-forward stops at t = 17.214 s: a grid step of 17.2e-5 s gives 100,000 samples.
    subprocess.run(
        [GRAPHSIM, "report", "torque_converter", "--scenario", "paper-forward",
         "--output-step", "0.000172", "--out", html],
        check=True, capture_output=True, env={**os.environ, "SYMBOLICA_HIDE_BANNER": "1"},
    )
    size = html.stat().st_size
    assert size < 10e6, f"{size} bytes"
    started = time.monotonic()
    open_report(browser, html)
    opened = time.monotonic() - started
    points = browser.execute_script("return window.graphsimReport.plot.data[0].length")
    assert points >= 100_000
    assert opened < 2.0, f"{opened:.2f} s to open and draw"
    print(f"100k-sample report: {size / 1e6:.2f} MB, opened and drawn in {opened:.2f} s")


def run_graphsim(*args):
    subprocess.run([GRAPHSIM, *map(str, args)], check=True, capture_output=True,
                   env={**os.environ, "SYMBOLICA_HIDE_BANNER": "1"})


def test_the_characteristic_report_plots_the_map_with_its_coupling_point(browser):
    OUT.mkdir(parents=True, exist_ok=True)
    html, table = OUT / "torque_converter-characteristic.html", OUT / "torque_converter-characteristic.csv"
    run_graphsim("characteristic", "torque_converter", "--out", table, "--report", html)
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    open_report(browser, html)
    assert [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")] == []
    assert requests_made(browser, html.as_uri()) == []
    plot = "window.graphsimPlots.characteristic"
    labels = browser.execute_script(f"return {plot}.plot.series.map(s => s.label)")
    for wanted in ("torque_ratio [1]", "capacity_factor [rpm/sqrt(N*m)]", "efficiency [1]"):
        assert wanted in labels
    ratio = browser.execute_script(f"return Array.from({plot}.plot.data[0])")
    torque_ratio = browser.execute_script(f"return Array.from({plot}.plot.data[1])")
    assert ratio == [float(r["speed_ratio"]) for r in rows]
    assert torque_ratio == [float(r["torque_ratio"]) for r in rows]
    marks = browser.execute_script(f"return {plot}.meta.marks.map(m => m.x)")
    assert len(marks) == 1 and 0.7 < marks[0] < 0.8  # the coupling point, 0.7449
    SHOTS.mkdir(parents=True, exist_ok=True)
    browser.save_screenshot(str(SHOTS / "torque_converter-characteristic.png"))


def test_the_sensitivity_report_opens_with_its_columns(browser):
    OUT.mkdir(parents=True, exist_ok=True)
    html = OUT / "torque_converter-sensitivity.html"
    run_graphsim("sensitivity", "torque_converter", "--scenario", "paper-forward", "--params", "Rp", "--report", html)
    open_report(browser, html)
    assert [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")] == []
    labels = browser.execute_script("return window.graphsimReport.plot.series.map(s => s.label)")
    assert any(label.startswith("d(omega_t)/d(Rp)") for label in labels), labels


def test_the_sweep_report_sorts_and_scatters_the_summary(browser):
    OUT.mkdir(parents=True, exist_ok=True)
    html, table = OUT / "torque_converter-sweep.html", OUT / "torque_converter-sweep.csv"
    run_graphsim("sweep", "torque_converter", "--scenario", "paper-forward", "--param", "Rp=0.11:0.12:4",
                 "--param", "Cf=0.1:0.3:3", "--out", table, "--report-html", html)
    with open(table, newline="") as f:
        rows = list(csv.reader(f))
    open_report(browser, html)
    assert [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")] == []
    assert requests_made(browser, html.as_uri()) == []
    # The table holds the CSV, and a click on a heading sorts by that column.
    cells = browser.execute_script(
        "return Array.from(document.querySelectorAll('#sweep-table tr')).map(r => Array.from(r.children).map(c => c.textContent))")
    assert [c.rstrip(" ▲▼") for c in cells[0]] == rows[0]
    assert cells[1:] == rows[1:]
    column = rows[0].index("t_final")
    browser.find_elements(By.CSS_SELECTOR, "#sweep-table th")[column].click()
    ordered = browser.execute_script(
        "return Array.from(document.querySelectorAll('#sweep-table tr')).slice(1).map(r => r.children[arguments[0]].textContent)",
        column)
    assert [float(v) for v in ordered] == sorted(float(r[column]) for r in rows[1:])
    # The scatter plots any two numeric columns: here Rp against the final turbine speed.
    browser.execute_script("""
        const xs = document.getElementById('sweep-x'), ys = document.getElementById('sweep-y');
        xs.value = [...xs.options].find(o => o.textContent === 'Rp').value;
        ys.value = [...ys.options].find(o => o.textContent === 'final_omega_t').value;
        ys.dispatchEvent(new Event('change'));""")
    data = browser.execute_script("return window.graphsimSweepState.plot.data.map(a => Array.from(a))")
    (rp, wt) = (rows[0].index("Rp"), rows[0].index("final_omega_t"))
    # Runs that share an Rp are a part in 1e12 apart on the x axis, so that all are drawn.
    found = sorted(zip(data[0], data[1]))
    wanted = sorted((float(r[rp]), float(r[wt])) for r in rows[1:])
    assert len(found) == len(wanted)
    for (x, y), (wx, wy) in zip(found, wanted):
        assert y == wy and abs(x - wx) <= 1e-10 * abs(wx)
    SHOTS.mkdir(parents=True, exist_ok=True)
    browser.save_screenshot(str(SHOTS / "torque_converter-sweep.png"))


def test_a_model_of_components_reports_its_dotted_names_and_instances(browser):
    # Two instances of one component file: the plot's series carry the instances' names,
    # the drawing boxes each instance, and the page opens as every report does.
    model = Path(__file__).resolve().parents[2] / "models" / "components" / "two_disks.toml"
    OUT.mkdir(parents=True, exist_ok=True)
    html, table = OUT / "two_disks-spin-up.html", OUT / "two_disks-spin-up.csv"
    run_graphsim("simulate", model, "--scenario", "spin-up", "--out", table, "--report", html)
    open_report(browser, html)
    errors = [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert errors == []
    labels = browser.execute_script("return window.graphsimReport.plot.series.map(s => s.label)")
    for name in ("first.omega", "second.twist"):
        assert any(label.startswith(name + " ") or label == name for label in labels), labels
    instances = browser.execute_script(
        "return Array.from(document.querySelectorAll('#graph g.instance')).map(g => g.id)")
    assert instances == ["instance-first", "instance-second"]
    SHOTS.mkdir(parents=True, exist_ok=True)
    browser.save_screenshot(str(SHOTS / "two_disks-spin-up.png"))
