"""The operator page in a real browser (headless Chromium via selenium) on a running
`cranecat demo --hmi` (EtherCAT through the emulated segment in a network namespace; the
in-process simulation where namespaces are not allowed): read-outs change, Heave and Start
Path act on the loop (seen in the recording), and the screenshot is not blank."""
import os
import shutil
import time

import matplotlib.image
import numpy as np
import pytest

from cranecat.netns import namespace_support
from cranecat.record import read_recording

from .conftest import wait_until

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="needs Debian's chromium and chromium-driver")


@pytest.fixture
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1500,1400",
              "--disable-dev-shm-usage"):
        opts.add_argument(a)
    opts.binary_location = CHROMIUM
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    yield driver
    driver.quit()


def text(driver, element_id: str) -> str:
    return driver.find_element("id", element_id).text


def lamp_on(driver, element_id: str) -> bool:
    return "on" in driver.find_element("id", element_id).get_attribute("class").split()


def test_page_on_a_running_demo(station_factory, browser, tmp_path):
    over_ethercat = namespace_support() is None
    args = ["demo", "--duration", "25"] if over_ethercat else ["sim", "--scenario", "heave", "--duration", "25"]
    st = station_factory(args)
    browser.get(st.url)
    assert wait_until(lambda: text(browser, "status") == "LOOP RUNNING", 30), text(browser, "status")
    # Read-outs move: the clock and the joints.
    t1, q1 = text(browser, "t"), text(browser, "ro-q1")
    time.sleep(1.0)
    assert text(browser, "t") != t1
    assert wait_until(lambda: text(browser, "ro-mode") == "AUTO", 15)
    assert wait_until(lambda: lamp_on(browser, "lamp-heave_active"), 15)
    assert text(browser, "ro-q1") != q1 or text(browser, "ro-pos_s-2") != "–"
    # Heave OFF from the page: the lamp goes out.
    browser.find_element("id", "sw-heave").click()
    assert wait_until(lambda: not lamp_on(browser, "lamp-heave_active"), 15)
    assert "OFF · HMI" in text(browser, "sw-heave")
    # PATH, then Start Path: the path runs.
    browser.find_element("id", "sw-path_mode").click()
    assert wait_until(lambda: "PATH · HMI" in text(browser, "sw-path_mode"), 15)
    browser.find_element("id", "sw-start_path").click()
    assert wait_until(lambda: lamp_on(browser, "lamp-running"), 15)
    assert lamp_on(browser, "lamp-solution_found") and not lamp_on(browser, "lamp-sensors_lost")
    time.sleep(1.5)                     # plots fill
    shot = tmp_path / "hmi.png"
    assert browser.save_screenshot(str(shot))
    if os.environ.get("CRANECAT_HMI_SCREENSHOT"):
        shutil.copy(shot, os.environ["CRANECAT_HMI_SCREENSHOT"])
    pixels = matplotlib.image.imread(shot)[..., :3]
    assert pixels.shape[0] > 800 and pixels.shape[1] > 1200
    assert pixels.std() > 0.1                                   # not one flat colour
    assert len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 200

    assert st.wait(120) == 0, "".join(st.stderr[-20:])
    assert wait_until(lambda: "LOOP STOPPED" in text(browser, "status"), 20), text(browser, "status")
    rec = read_recording(st.record)
    assert rec.complete and rec.end_reason == "finished"
    commands = {e["detail"]: e["cycle"] for e in rec.topic("/bus/events") if e["kind"] == "hmi-command"}
    assert set(commands) == {"heave = False", "path_mode = True", "start_path = True"}
    states = {s["cycle"]: s for s in rec.topic("/controller/state")}
    ops = {o["cycle"]: o for o in rec.topic("/operator/input")}
    k = commands["heave = False"]
    assert ops[k - 1]["heave"] and not ops[k]["heave"] and ops[k]["hmi"]["heave"] is False
    assert states[k - 1]["heave_active"] and not states[k + 1]["heave_active"]      # within two cycles
    k = commands["start_path = True"]
    assert not states[k - 1]["path_running"] and states[k + 1]["path_running"]
    frames = rec.topic("/pdo/frames")
    if over_ethercat:
        assert frames[10]["source"] == "bus" and frames[10]["rtt_us"] > 0
        assert rec.metadata["run"]["transport"] == "ethercat"


def test_page_shows_a_dropped_connection(station_factory, browser):
    st = station_factory(["sim", "--scenario", "path", "--duration", "30"])
    browser.get(st.url)
    assert wait_until(lambda: text(browser, "status") == "LOOP RUNNING", 30)
    st.proc.kill()                       # the loop's process dies: no "stopped" status ever comes
    st.proc.wait()
    assert wait_until(lambda: "CONNECTION LOST" in text(browser, "status"), 10), text(browser, "status")
    assert "disconnected" in browser.find_element("id", "status").get_attribute("class")
