"""Every page of the demo lab at 1280 and 390 px wide (the login page; the technician's pages and forms,
the auditor's, the customer's and the lab administrator's; a 404), as each of them sees it: no page wider
than its viewport, no table cut off at its box's edge (none scrolling on a desktop), figure text no
smaller than the page's small text, a label for every field, a text for every image, text that meets
WCAG AA contrast, a visible keyboard focus, and the structure axe would check. The screenshots go to
bench/out/screens/ (ignored by git), the CI run's artefacts."""

from pathlib import Path

import pytest
from django.core.management import call_command

from calibration.models import Calibration, Plate
from reports.models import Certificate

SCREENS = Path(__file__).resolve().parents[2] / "bench" / "out" / "screens"
WIDTHS = (1280, 390)

# Fields a person fills: each needs a label (a <label for>, a wrapping <label> or aria-label).
UNLABELLED = """() => [...document.querySelectorAll("input, select, textarea")]
    .filter((e) => e.type !== "hidden" && e.offsetParent !== null)
    .filter((e) => !(e.labels && e.labels.length) && !e.getAttribute("aria-label"))
    .map((e) => e.outerHTML.slice(0, 120))"""
# WCAG 2 AA: text against its background at 4.5:1, large text (24 px, or 18.7 px bold) at 3:1. The
# background is the nearest opaque one up the tree; text inside SVG figures and placeholders are not checked.
LOW_CONTRAST = """() => {
  const rgb = (text) => (text.match(/[\\d.]+/g) || []).map(Number);
  const linear = (c) => { c /= 255; return c <= 0.03928 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4; };
  const luminance = ([r, g, b]) => 0.2126 * linear(r) + 0.7152 * linear(g) + 0.0722 * linear(b);
  const background = (e) => { for (; e; e = e.parentElement) { const c = rgb(getComputedStyle(e).backgroundColor);
    if (c.length === 3 || (c.length === 4 && c[3] > 0.9)) return c.slice(0, 3); } return [255, 255, 255]; };
  const found = [];
  for (const e of document.querySelectorAll("body *")) {
    if (e.closest("svg") || !e.offsetParent) continue;
    const own = [...e.childNodes].some((n) => n.nodeType === 3 && n.textContent.trim());
    if (!own) continue;
    const style = getComputedStyle(e);
    const fg = rgb(style.color).slice(0, 3), bg = background(e);
    const [hi, lo] = [luminance(fg), luminance(bg)].sort((a, b) => b - a);
    const ratio = (hi + 0.05) / (lo + 0.05);
    const size = parseFloat(style.fontSize), bold = parseInt(style.fontWeight) >= 700;
    const needed = size >= 24 || (bold && size >= 18.66) ? 3 : 4.5;
    const text = e.textContent.trim().slice(0, 30);
    if (ratio < needed) found.push(`${e.tagName}.${e.className} "${text}" ${ratio.toFixed(2)}`);
  }
  return found.slice(0, 5);
}"""
# The figures' text as drawn (SVG text scales with its figure): at least the page's small text on a desktop
# (12 px, 0.8 rem) and 9 px on a phone, where the figures scale to the screen.
FIGURE_TEXT_PX = {1280: 12, 390: 9}
SMALL_FIGURE_TEXT = """(least) => [...document.querySelectorAll("svg.plot text")].filter((t) => t.textContent.trim())
    .map((t) => { const m = t.getScreenCTM(), size = parseFloat(getComputedStyle(t).fontSize);
                  return [t.textContent.trim().slice(0, 20), size * Math.hypot(m.a, m.b)]; })
    .filter(([, px]) => px < least)"""
# A table wider than its box must scroll inside it, never be cut off at the box's edge.
CLIPPED_TABLES = """() => [...document.querySelectorAll("table")].filter((t) => t.offsetParent !== null).filter((t) => {
  const right = t.getBoundingClientRect().right;
  for (let e = t.parentElement; e && e !== document.body; e = e.parentElement) {
    const overflow = getComputedStyle(e).overflowX;
    if (overflow === "auto" || overflow === "scroll") return false;
    if (right > e.getBoundingClientRect().right + 1) return true;
  }
  return false;
}).map((t) => (t.querySelector("th") || t).textContent.trim().slice(0, 30))"""
# On a desktop every table fits its box: nothing to scroll sideways (a phone may scroll a table in its box).
SCROLLING_TABLES = """() => [...document.querySelectorAll("table")].filter((t) => t.offsetParent !== null)
  .filter((t) => {
  for (let e = t; e && e !== document.body; e = e.parentElement) {
    const overflow = getComputedStyle(e).overflowX;
    if ((overflow === "auto" || overflow === "scroll") && e.scrollWidth > e.clientWidth + 1) return true;
  }
  return false;
}).map((t) => (t.querySelector("th") || t).textContent.trim().slice(0, 30))"""
# What axe-core's rules would also ask, written here (axe cannot be downloaded on this machine): the
# page's language, one main landmark, one h1 and no skipped heading level, a name for every link and
# button, and ids that are unique (a label's for="" must find one field).
STRUCTURE = """() => {
  const found = [];
  if (!document.documentElement.lang) found.push("no lang");
  const mains = document.querySelectorAll("main").length;
  if (mains !== 1) found.push(`main landmarks: ${mains}`);
  const headings = [...document.querySelectorAll("h1, h2, h3, h4, h5, h6")].filter((h) => h.offsetParent !== null);
  if (headings.filter((h) => h.tagName === "H1").length !== 1) found.push("h1 count");
  let level = 0;
  for (const h of headings) {
    const l = +h.tagName[1];
    if (l > level + 1) found.push(`${h.tagName} after h${level}: ${h.textContent.trim().slice(0, 30)}`);
    level = l;
  }
  for (const e of document.querySelectorAll("a[href], button")) {
    const name = (e.getAttribute("aria-label") || e.textContent || e.title || "").trim();
    if (!name && !e.querySelector("img[alt]:not([alt=''])")) found.push(`unnamed ${e.outerHTML.slice(0, 60)}`);
  }
  const ids = [...document.querySelectorAll("[id]")].map((e) => e.id);
  for (const id of new Set(ids)) if (ids.filter((x) => x === id).length > 1) found.push(`id ${id} twice`);
  return found.slice(0, 5);
}"""
# Issue #22, 8: on the customers' pages and the public verify page nothing a person reads or presses lies
# beyond the viewport, not even inside a box that scrolls sideways (a phone's tables become cards); #31, 7:
# nor on the staff's dashboards, lists and audit log, nor in a calibration's table of certificates (its
# tables of data, Tables 5 and 8, may scroll in their boxes). ``scope``: the part of the page checked.
BEYOND_VIEWPORT = """([width, scope]) => [...document.querySelectorAll(["td", "a", "button", "input"].map(
        (tag) => `${scope} ${tag}`).join(", "))]
    .filter((e) => e.offsetParent !== null && !e.closest("thead"))
    .filter((e) => { const r = e.getBoundingClientRect();
                     const spills = e.tagName === "TD" && e.scrollWidth > e.clientWidth + 1;
                     return r.right > width + 1 || r.left < -1 || spills; })
    .map((e) => `${e.tagName} ${e.textContent.trim().slice(0, 30)}`)"""
# The staff's pages whose tables are lists of records: cards on a phone, nothing beyond the screen (#31, 7)
CARDS = {"dashboard", "calibrations", "customers", "cameras", "calibrators", "customer", "camera", "audit",
         "staff"}
CARDS_IN = {"calibration-issued": "#certificates"}
NO_ALT = """() => [...document.querySelectorAll("img")].filter((e) => !e.getAttribute("alt")).map((e) => e.src)"""


@pytest.fixture
def demo(transactional_db):
    call_command("load_demo", verbosity=0)
    issued = Calibration.objects.get(status="issued")
    draft = Calibration.objects.get(status="in_progress")
    return {"issued": issued, "draft": draft, "certificate": Certificate.objects.get(calibration=issued)}


def pages_of(role, demo):
    issued, draft = demo["issued"], demo["draft"]
    camera = issued.camera
    if role == "customer":
        certificate = demo["certificate"]
        return {"portal": "/portal/", "portal-camera": f"/portal/cameras/{camera.pk}/",
                "verify": f"/verify/{certificate.number}/?key={certificate.verification_key}"}
    pages = {"dashboard": "/dashboard/", "calibrations": "/calibrations/", "customers": "/customers/",
             "cameras": "/cameras/", "calibrators": "/calibrators/", "customer": camera.customer.get_absolute_url(),
             "camera": camera.get_absolute_url(), "calibrator": draft.configuration.calibrator.get_absolute_url(),
             "calibration-issued": issued.get_absolute_url(), "calibration-draft": draft.get_absolute_url()}
    pages |= {f"plate-{p.label}": p.get_absolute_url() for p in Plate.objects.filter(calibration=draft)}
    pages |= {"customer-new": "/customers/new/", "camera-edit": f"/cameras/{camera.pk}/edit/",
              "calibration-edit": f"/calibrations/{draft.pk}/edit/", "password": "/accounts/password/",
              "not-found": "/no-such-page/"}
    if role == "auditor":  # the technician's pages, read only; and the audit log
        return {"dashboard": pages["dashboard"], "calibration-draft": pages["calibration-draft"],
                "plate-1A": pages["plate-1A"], "audit": "/audit/"}
    if role == "labadmin":
        return {"staff": "/staff/", "calibrator-new": "/calibrators/new/"}
    return pages


def test_every_page_fits_its_viewport_and_labels_its_fields(browser, live_server, demo):
    SCREENS.mkdir(parents=True, exist_ok=True)
    for role, width in ((role, width) for role in ("tech", "auditor", "customer", "labadmin") for width in WIDTHS):
        context = browser.new_context(viewport={"width": width, "height": 900})
        page = context.new_page()
        page.set_default_timeout(15_000)
        page.goto(f"{live_server.url}/accounts/login/")
        if role == "tech":  # the login page itself, before anyone is logged in
            page.screenshot(path=str(SCREENS / f"anonymous-login-{width}.png"))
            assert page.evaluate("document.documentElement.scrollWidth") <= width
            assert page.evaluate(UNLABELLED) == [] and page.evaluate(STRUCTURE) == []
            assert page.evaluate(LOW_CONTRAST) == []
            certificate = demo["certificate"]
            page.goto(f"{live_server.url}/verify/{certificate.number}/")  # anyone's check of a number
            page.screenshot(path=str(SCREENS / f"anonymous-verify-{width}.png"))
            assert page.evaluate(BEYOND_VIEWPORT, [width, "body"]) == [], width
            page.goto(f"{live_server.url}/accounts/login/")
        page.fill("input[name=username]", role)
        page.fill("input[name=password]", "calibrate")
        page.click("button[type=submit]")
        page.wait_for_load_state()
        for name, url in pages_of(role, demo).items():
            response = page.goto(f"{live_server.url}{url}")
            assert response.status == (404 if name == "not-found" else 200), (role, name)
            page.screenshot(path=str(SCREENS / f"{role}-{name}-{width}.png"))
            wide = page.evaluate("document.documentElement.scrollWidth")
            assert wide <= width, f"{role}: {name} is {wide} px wide at {width} px"
            assert page.evaluate(UNLABELLED) == [], (role, name)
            assert page.evaluate(NO_ALT) == [], (role, name)
            assert page.evaluate(STRUCTURE) == [], (role, name, width)
            assert page.evaluate(LOW_CONTRAST) == [], (role, name, width)
            assert page.evaluate(SMALL_FIGURE_TEXT, FIGURE_TEXT_PX[width]) == [], (role, name, width)
            assert page.evaluate(CLIPPED_TABLES) == [], (role, name, width)
            if width == 1280:
                assert page.evaluate(SCROLLING_TABLES) == [], (role, name)
            scope = "body" if role == "customer" or name in CARDS else CARDS_IN.get(name)
            if scope:
                assert page.evaluate(BEYOND_VIEWPORT, [width, scope]) == [], (role, name, width)
            if name == "audit":  # each event's details folded until asked for
                assert page.locator("pre.event-data").count() > 0
                assert not any(pre.is_visible() for pre in page.locator("pre.event-data").all()), width
            page.keyboard.press("Tab")  # the keyboard's first stop shows where it is
            focused = page.evaluate("(s => s.outlineStyle + ' ' + s.outlineWidth)"
                                    "(getComputedStyle(document.activeElement))")
            assert focused == "solid 3px", (role, name, width, focused)  # the lab's focus ring, not none
        context.close()
