from tests.viewer.conftest import wait_for

def test_probe(app, open_page):
    page = open_page(app)
    page.tab("Run")
    page.choose("Speed", "x100")
    page.page.get_by_role("checkbox", name="Keep running").check()
    page.page.get_by_role("button", name="Start").click()
    wait_for(lambda: app.runner.snapshot().time_s > 300, timeout_s=60, what="t")
    over = page.page.locator(".u-over").first
    box = over.bounding_box()
    page.page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5)
    for i in range(8):
        page.page.wait_for_timeout(300)
        print(app.runner.status, "legend:", page.page.locator(".u-legend").first.inner_text().replace("\n", " | "),
              page.page.evaluate("() => { const u = Object.values(window.__viserTestpoints.uplots)[0]; return [u.chart.cursor.idx, u.chart.data[0].length, u.chart.cursor.left, u.createCount]; }"))
    page.page.screenshot(path="/tmp/h12a/plot.png")
