"""`synhand view` in a real browser: Debian's headless Chromium, driven by Playwright
(`executable_path` is the system browser; Playwright downloads nothing).

Run from the repository root after `cargo build`:
    SYNHAND_BIN=target/debug/synhand python -m pytest -q apps/viewer/tests/browser

The page is served by the real binary on 127.0.0.1 (a free port); every joint value the page
shows is compared with what `synhand map` gives for the inputs the page stepped. The latency
figures (slider input event to the joint table showing its result) are written to
$SYNHAND_VIEWER_BENCH (default target/viewer-latency.json) and printed.
"""

import csv
import json
import os
import pathlib
import statistics
import subprocess
import tempfile

import pytest
from playwright.sync_api import sync_playwright

ROOT = pathlib.Path(__file__).resolve().parents[4]
BIN = os.environ.get("SYNHAND_BIN", str(ROOT / "target" / "debug" / "synhand"))
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
CONFIG = ROOT / "apps" / "synhand" / "configs" / "santello-allegro.toml"
PROGRAM = ROOT / "apps" / "synhand" / "programs" / "reach-to-grasp.toml"
SHOTS = pathlib.Path(os.environ.get("SYNHAND_VIEWER_SHOTS", ROOT / "target" / "viewer-shots"))
BENCH = pathlib.Path(os.environ.get("SYNHAND_VIEWER_BENCH", ROOT / "target" / "viewer-latency.json"))

# Headless, software WebGL (SwiftShader: the machine has no GPU), and no connection attempts
# to anything but the page's own server.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def start_viewer(*extra):
    p = subprocess.Popen(
        [BIN, "view", str(CONFIG), "--port", "0", *extra],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    line = p.stdout.readline()
    if "http://" not in line:
        p.kill()
        raise RuntimeError(f"synhand view did not start: {line!r} {p.stderr.read()}")
    return p, line.split("http://")[1].split()[0].rstrip("/")


@pytest.fixture(scope="module")
def viewer():
    p, addr = start_viewer("--program", str(PROGRAM))
    yield f"http://{addr}/"
    p.terminate()
    p.wait(timeout=10)


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture()
def page(browser, viewer):
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = ctx.new_page()
    problems = []
    pg.on("console", lambda m: problems.append(f"console.{m.type}: {m.text}") if m.type == "error" else None)
    pg.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    pg.problems = problems
    pg.goto(viewer)
    pg.wait_for_selector("body[data-ready=true]", timeout=30_000)
    # Quiet: the first state applied and nothing in flight.
    idle(pg)
    yield pg
    ctx.close()


def idle(pg):
    pg.wait_for_function("() => window.synhand.ready && !window.synhandBusy()", timeout=30_000)


def target_joints(pg):
    return pg.eval_on_selector_all(
        "#target-joints tbody tr", "rows => rows.map(r => [r.dataset.name, r.dataset.value])"
    )


def set_slider(pg, index, value):
    """Sets a slider as a user's drag ends there: its value, then an `input` event."""
    pg.evaluate(
        """([i, v]) => { const s = document.getElementById(`slider-${i}`);
                         s.value = v; s.dispatchEvent(new Event('input', {bubbles: true})); }""",
        [index, value],
    )
    idle(pg)


def replay_with_map(pg, viewer, tmp):
    """`synhand map` over every input the page stepped (its /inputs.csv): the last row."""
    inputs = pathlib.Path(tmp) / "inputs.csv"
    inputs.write_text(pg.request.get(viewer + "inputs.csv").text())
    out = pathlib.Path(tmp) / "commands.csv"
    subprocess.run(
        [BIN, "map", str(CONFIG), "--input", str(inputs), "-o", str(out)],
        cwd=ROOT, check=True, capture_output=True,
    )
    rows = list(csv.DictReader(out.open()))
    return rows[-1], len(rows)


def canvas_pixels(pg):
    """The WebGL canvas read back in the page: how many pixels differ from the background, and
    the image kept for `canvas_difference`."""
    return pg.evaluate(
        """() => { const c = document.getElementById('view');
                   const o = document.createElement('canvas'); o.width = c.width; o.height = c.height;
                   const g = o.getContext('2d'); g.drawImage(c, 0, 0);
                   const d = g.getImageData(0, 0, o.width, o.height).data;
                   const bg = [d[0], d[1], d[2]]; let n = 0;
                   for (let i = 0; i < d.length; i += 4)
                     if (Math.abs(d[i]-bg[0]) + Math.abs(d[i+1]-bg[1]) + Math.abs(d[i+2]-bg[2]) > 24) n++;
                   (window.shots = window.shots || []).push(d);
                   return {foreground: n, total: d.length / 4}; }"""
    )


def canvas_difference(pg):
    return pg.evaluate(
        """() => { const [a, b] = window.shots.slice(-2); let n = 0;
                   for (let i = 0; i < a.length; i += 4)
                     if (Math.abs(a[i]-b[i]) + Math.abs(a[i+1]-b[i+1]) + Math.abs(a[i+2]-b[i+2]) > 24) n++;
                   return n; }"""
    )


def test_the_page_loads_with_no_console_error(page):
    scene = page.evaluate("window.synhand.scene")
    assert [i["name"] for i in scene["inputs"]] == ["z1", "z2"]
    assert scene["target"]["name"] == "allegro_right"
    assert page.locator("#sliders input[type=range]").count() == 2
    assert page.locator("#target-joints tbody tr").count() == 16
    assert page.locator("#grasp-menu option").count() > 30
    assert page.problems == [], page.problems


def test_slider_1_gives_exactly_what_synhand_map_gives(page, viewer):
    before = target_joints(page)
    set_slider(page, 0, 0.9)
    after = target_joints(page)
    assert after != before
    with tempfile.TemporaryDirectory() as tmp:
        last, steps = replay_with_map(page, viewer, tmp)
    assert steps == page.evaluate("window.synhand.state.steps")
    for name, value in after:
        # Both are the shortest exact form of the same f64.
        assert float(value) == float(last[name]), (name, value, last[name])
    # Slider 1 of santello is z1: the page's input row is [0.9, z2 unchanged].
    assert page.evaluate("window.synhand.state.input")[0] == 0.9
    assert page.problems == [], page.problems


def test_a_grasp_from_the_menu_shows_its_posture(page, viewer):
    grasps = json.loads(
        subprocess.run([BIN, "grasps", str(CONFIG), "--json"], cwd=ROOT, check=True,
                       capture_output=True, text=True).stdout
    )
    tripod = next(g for g in grasps["grasps"] if g["name"] == "tripod")
    page.select_option("#grasp-menu", "tripod")
    page.wait_for_function("() => window.synhand.state && window.synhand.state.grasp === 'tripod'")
    idle(page)
    state = page.evaluate("window.synhand.state")
    assert state["input"] == tripod["inputs"]
    # The sliders moved to the grasp's inputs, and the hands to its posture: the target joints
    # are what synhand map gives for the inputs the page stepped to get there.
    sliders = page.evaluate("[0, 1].map(i => Number(document.getElementById(`slider-${i}`).value))")
    assert sliders == pytest.approx(tripod["inputs"], abs=1e-12)
    with tempfile.TemporaryDirectory() as tmp:
        last, _ = replay_with_map(page, viewer, tmp)
    for name, value in target_joints(page):
        assert float(value) == float(last[name]), name
    assert page.problems == [], page.problems


def test_the_canvas_is_drawn_and_changes_with_the_slider(page):
    SHOTS.mkdir(parents=True, exist_ok=True)
    set_slider(page, 0, -2.0)
    page.wait_for_timeout(300)
    a = canvas_pixels(page)
    page.locator("#view").screenshot(path=str(SHOTS / "slider-low.png"))
    set_slider(page, 0, 1.7)
    page.wait_for_timeout(300)
    b = canvas_pixels(page)
    page.locator("#view").screenshot(path=str(SHOTS / "slider-high.png"))
    page.screenshot(path=str(SHOTS / "page.png"))
    # Both hands take a visible part of the frame, and they moved.
    assert a["foreground"] > 0.04 * a["total"], a
    assert b["foreground"] > 0.04 * b["total"], b
    assert canvas_difference(page) > 0.002 * a["total"]
    assert page.problems == [], page.problems


def test_the_program_timeline_plays_the_program(page):
    scene = page.evaluate("window.synhand.scene")
    assert scene["program"]["samples"] > 100
    last = scene["program"]["samples"] - 1
    page.evaluate(
        """(v) => { const t = document.getElementById('timeline'); t.value = v;
                    t.dispatchEvent(new Event('input', {bubbles: true})); }""",
        last,
    )
    page.wait_for_function(f"() => window.synhand.state.mode === 'program' && window.synhand.state.frame === {last}")
    label = page.inner_text("#program-step")
    assert f"sample {last}" in label
    assert page.problems == [], page.problems


def test_slider_latency(page):
    """Slider to updated joint values on the page, p50 and p99 over 200 moves of slider 1 (each
    a ramp of up to 50 pipeline steps in the binary, then the geometry of both hands)."""
    lo, hi = page.evaluate("[window.synhand.scene.inputs[0].lo, window.synhand.scene.inputs[0].hi]")
    page.evaluate("window.synhand.latencies.length = 0; window.synhand.breakdown.length = 0")
    for k in range(200):
        set_slider(page, 0, lo + (hi - lo) * ((k * 37) % 200) / 199)
    lat = sorted(page.evaluate("window.synhand.latencies"))
    parts = page.evaluate("window.synhand.breakdown")
    split = {k: statistics.median(p[k] for p in parts) for k in ("server", "wire", "page")}
    assert len(lat) == 200
    p50 = statistics.median(lat)
    p99 = lat[int(0.99 * (len(lat) - 1))]
    BENCH.parent.mkdir(parents=True, exist_ok=True)
    BENCH.write_text(json.dumps({"moves": len(lat), "p50_ms": p50, "p99_ms": p99, "max_ms": lat[-1], "median_split_ms": split}))
    print(f"\nslider to joint values: p50 {p50:.2f} ms, p99 {p99:.2f} ms over {len(lat)} moves; median split {split}")
    assert page.problems == [], page.problems


def test_live_follows_a_running_node(browser):
    """`--live`: the page shows what a running `synhand run` node commands. The node gets a
    CSV of inputs from `synhand send`; the page's target joints end at exactly the command
    `synhand map` gives for that CSV (the config's pipeline is stateless joint to joint)."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        cfg = tmp / "live.toml"
        cfg.write_text(CONFIG.read_text() + f'\n[runtime]\nprefix = "viewer-test-{os.getpid()}"\n')
        rows = [[0.02 * k, -0.01 * k] for k in range(1, 51)]
        inputs = tmp / "inputs.csv"
        inputs.write_text("z1,z2\n" + "".join(f"{a},{b}\n" for a, b in rows))
        out = tmp / "commands.csv"
        subprocess.run([BIN, "map", str(cfg), "--input", str(inputs), "-o", str(out)],
                       cwd=ROOT, check=True, capture_output=True)
        want = list(csv.DictReader(out.open()))[-1]
        node = subprocess.Popen([BIN, "run", str(cfg)], cwd=ROOT,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        view, addr = None, None
        try:
            p = subprocess.Popen([BIN, "view", str(cfg), "--port", "0", "--live"], cwd=ROOT,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            view = p
            addr = p.stdout.readline().split("http://")[1].split()[0]
            ctx = browser.new_context()
            pg = ctx.new_page()
            problems = []
            pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            pg.goto(f"http://{addr}")
            pg.wait_for_selector("body[data-ready=true]", timeout=30_000)
            pg.check("#follow")
            send = subprocess.run([BIN, "send", str(cfg), "--csv", str(inputs), "--rate", "1000",
                                   "--wait", "30"], cwd=ROOT, capture_output=True, text=True, timeout=60)
            assert send.returncode == 0, send.stderr
            pg.wait_for_function(
                f"() => window.synhand.state.mode === 'live' && window.synhand.state.command_input_seq === {len(rows)}",
                timeout=30_000,
            )
            # The table shows the newest command once it has been applied.
            pg.wait_for_timeout(200)
            for name, value in target_joints(pg):
                assert float(value) == float(want[name]), name
            assert pg.is_disabled("#slider-0")
            assert problems == [], problems
            ctx.close()
        finally:
            if view:
                view.terminate()
                view.wait(timeout=10)
            node.terminate()
            node.wait(timeout=10)


def box_stl():
    """An ASCII STL of the unit cube centred at the origin (12 triangles)."""
    out = ["solid box"]
    for ax in range(3):
        for s in (-0.5, 0.5):
            corners = []
            for a, b in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
                v = [0.0, 0.0, 0.0]
                v[ax], v[(ax + 1) % 3], v[(ax + 2) % 3] = s, a, b
                corners.append(v)
            tris = [(corners[0], corners[1], corners[2]), (corners[0], corners[2], corners[3])]
            if s < 0:  # outward winding on the negative faces too
                tris = [(a, c, b) for a, b, c in tris]
            for tri in tris:
                out.append("facet normal 0 0 0\n outer loop")
                out += [f"  vertex {x} {y} {z}" for x, y, z in tri]
                out.append(" endloop\nendfacet")
    out.append("endsolid box")
    return "\n".join(out) + "\n"


MESHY_URDF = """<robot name="meshy">
  <link name="palm"><visual><origin xyz="0 0 0.01"/>
    <geometry><mesh filename="meshes/box.stl" scale="0.04 0.04 0.02"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="prox"/>
    <origin xyz="0 0 0.02"/><axis xyz="1 0 0"/><limit lower="-0.2" upper="1.6" effort="1" velocity="1"/></joint>
  <link name="prox"><visual><origin xyz="0 0 0.02"/>
    <geometry><mesh filename="package://meshy/meshes/box.stl" scale="0.015 0.015 0.04"/></geometry></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="prox"/><child link="dist"/>
    <origin xyz="0 0 0.04"/><axis xyz="1 0 0"/><limit lower="-0.2" upper="1.6" effort="1" velocity="1"/></joint>
  <link name="dist"><visual><geometry><mesh filename="meshes/tip.obj"/></geometry></visual></link>
  <joint name="tip" type="fixed"><parent link="dist"/><child link="tip"/><origin xyz="0 0 0.03"/></joint>
  <link name="tip"/>
</robot>
"""

TIP_OBJ = """# a tetrahedron, 3 cm
v -0.008 -0.008 0
v 0.008 -0.008 0
v 0 0.008 0
v 0 0 0.03
f 1 3 2
f 1 2 4
f 2 3 4
f 3 1 4
"""


def test_a_urdf_hands_meshes_are_drawn_and_move(browser):
    """Meshes where the URDF names files that exist (STL, OBJ; plain and package:// names):
    loaded by the page, placed at their links' poses, and moved by the slider."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        (tmp / "meshes").mkdir()
        (tmp / "meshes" / "box.stl").write_text(box_stl())
        (tmp / "meshes" / "tip.obj").write_text(TIP_OBJ)
        (tmp / "meshy.urdf").write_text(MESHY_URDF)
        cfg = tmp / "meshy.toml"
        cfg.write_text(
            '[source]\nhand = "paradigmatic"\n[synergy]\nmethod = "santello"\ncomponents = 2\n'
            '[target]\nhand = "urdf"\nurdf = "meshy.urdf"\n[mapping]\nmethod = "joint-to-joint"\n'
            'joints = [{ source = "index_MCP_flex", target = "j1" }, { source = "index_PIP_flex", target = "j2" }]\n'
        )
        p = subprocess.Popen([BIN, "view", str(cfg), "--port", "0"], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            line = p.stdout.readline()
            assert "http://" in line, p.stderr.read()
            addr = line.split("http://")[1].split()[0]
            ctx = browser.new_context(viewport={"width": 1000, "height": 700})
            pg = ctx.new_page()
            problems = []
            pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            pg.goto(f"http://{addr}")
            pg.wait_for_selector("body[data-ready=true]", timeout=30_000)
            scene = pg.evaluate("window.synhand.scene")
            assert [m["link"] for m in scene["target"]["meshes"]] == ["palm", "prox", "dist"]
            assert scene["source"]["meshes"] == []
            pg.wait_for_function("() => window.synhand.meshesLoaded === 3", timeout=30_000)
            before = pg.evaluate("window.synhand.state.target.mesh_poses")
            pg.evaluate(
                """() => { const s = document.getElementById('slider-0'); s.value = s.max;
                           s.dispatchEvent(new Event('input', {bubbles: true})); }"""
            )
            pg.wait_for_function("() => !window.synhandBusy() && window.synhand.state.steps > 1")
            after = pg.evaluate("window.synhand.state.target.mesh_poses")
            assert before[0] == after[0], "the palm does not move"
            assert before[2] != after[2], "the distal link's mesh moves with the slider"
            SHOTS.mkdir(parents=True, exist_ok=True)
            pg.wait_for_timeout(300)
            pg.locator("#view").screenshot(path=str(SHOTS / "meshes.png"))
            assert problems == [] and pg.evaluate("window.synhand.errors") == [], problems
            ctx.close()
        finally:
            p.terminate()
            p.wait(timeout=10)
