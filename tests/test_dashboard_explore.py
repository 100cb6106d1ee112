"""The "Explore" tab in a real browser: headless chromium against ``python -m app``.

The page is driven by the widgets' names, as in test_dashboard_cycles.py; the checks
are on the progress bar, the plot (``layout.meta`` of the Explore figure) and the
widgets as the browser shows them.
"""

from __future__ import annotations

import pytest
from test_dashboard import field_input, set_value

pytestmark = pytest.mark.browser

LOAD_TIMEOUT_MS = 60_000
RUN_TIMEOUT_MS = 30_000

PLOT_META_JS = """() => {
  for (const e of document.querySelectorAll('.js-plotly-plot')) {
    const m = e._fullLayout && e._fullLayout.meta;
    if (m && m.recs === 'explore') return m;
  }
  return null;
}"""

# Record the progress bar's value every 40 ms (null while it is hidden).
RECORD_PROGRESS_JS = """() => {
  window.__recsProgress = [];
  window.__recsTimer = setInterval(() => {
    const bar = document.querySelector('[role=progressbar]');
    window.__recsProgress.push(bar ? Number(bar.getAttribute('aria-valuenow')) : null);
  }, 40);
}"""


def open_explore_tab(page) -> None:
    page.locator(".recs-table").wait_for(timeout=LOAD_TIMEOUT_MS)
    page.get_by_role("tab", name="Explore").click()


def set_axis(page, start: float, stop: float, n: int) -> None:
    set_value(page, "From 1", start)
    set_value(page, "To 1", stop)
    set_value(page, "Points 1", n)
    page.keyboard.press("Escape")  # the Tab focused the Case dropdown, which opened


def run(page) -> None:
    page.get_by_role("button", name="Run", exact=True).click()


def wait_plot(page, rev: int, timeout: int = RUN_TIMEOUT_MS) -> dict:
    page.wait_for_function(f"(() => {{ const m = ({PLOT_META_JS})(); "
                           f"return m !== null && m.rev === {rev}; }})()", timeout=timeout)
    return page.evaluate(PLOT_META_JS)


def explore_status(page) -> str:
    return page.locator(".recs-explore-status").inner_text()


def test_a_sweep_shows_a_moving_progress_bar_then_its_plot(dashboard):
    page, record = dashboard
    open_explore_tab(page)
    set_axis(page, 20, 60, 200)
    page.wait_for_timeout(200)
    page.evaluate(RECORD_PROGRESS_JS)
    run(page)
    page.wait_for_function("window.__recsProgress.some(v => v !== null)", timeout=2000)
    meta = wait_plot(page, 1)
    page.wait_for_timeout(200)
    values = page.evaluate("window.__recsProgress")
    shown = [v for v in values if v is not None]
    assert any(0 < v < 100 for v in shown), values
    assert len(set(shown)) >= 2 and shown[-1] == 100, values
    assert meta["current"] == {"scenario.v0_kmh": 30.0}  # the paper's V0
    result = page.locator(".recs-explore-result").inner_text()
    assert "Best of case F" in result and " at V0 [km/h] = " in result
    assert "done" in explore_status(page)
    assert record.page_errors == []


def test_changing_v0_during_a_run_cancels_it_and_reruns_with_the_new_v0(dashboard):
    page, _ = dashboard
    open_explore_tab(page)
    set_axis(page, 20, 80, 900)
    page.wait_for_timeout(200)
    run(page)
    page.wait_for_function(
        "(() => { const b = document.querySelector('[role=progressbar]'); "
        "return b && Number(b.getAttribute('aria-valuenow')) >= 2; })()", timeout=5000)
    assert page.evaluate(PLOT_META_JS) is None  # still running
    set_value(page, "V0 [km/h]", 50)
    page.get_by_text("restarted: the inputs changed").first.wait_for(timeout=RUN_TIMEOUT_MS)
    meta = wait_plot(page, 1, timeout=45_000)  # the first run never drew: it was cancelled
    assert meta["current"] == {"scenario.v0_kmh": 50.0}
    assert "current: V0 [km/h] = 50" in page.locator(".recs-explore-result").inner_text()
    assert "restarted: the inputs changed" in explore_status(page)


def test_use_best_sets_v0_and_a_too_large_grid_is_refused(dashboard):
    page, _ = dashboard
    open_explore_tab(page)
    run(page)  # the default: V0 20:60:9
    wait_plot(page, 1)
    page.get_by_role("button", name="Use best").click()
    page.wait_for_function(
        "document.querySelector('.recs-status').innerText.includes('V0 = 60 km/h')",
        timeout=RUN_TIMEOUT_MS)
    assert float(field_input(page, "V0 [km/h]").input_value()) == 60.0
    set_axis(page, 20, 60, 5000)
    run(page)
    error = page.locator(".recs-explore-status-error")
    error.wait_for(timeout=5000)
    assert "RECS_MAX_SWEEP_POINTS = 2000" in error.inner_text()
    assert page.evaluate(PLOT_META_JS)["rev"] == 1  # the last result stays
