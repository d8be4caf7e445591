"""underact.viz.playback: the exported page in a real headless Chromium, live
play against a local meshcat server, the recorded animation, the CLI, and
bad input."""

from __future__ import annotations

import base64
import json
import os
import re
import subprocess
import sys
import sysconfig
import warnings
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import meshcat
import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from PIL import Image

import underact as ua
from support import CART_POLE, URDF
from underact.apps.cli import main
from underact.exceptions import InputError
from underact.viz import playback
from underact.viz.playback import check_visuals, export_html, play

ACROBOT = URDF / "acrobot.urdf"
SHARE = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"
DOUBLE_PENDULUM = SHARE / "example-robot-data/robots/double_pendulum_description/urdf/double_pendulum.urdf"

#: A two-link pendulum of 5 cm links (10 cm reach) without a single <visual>.
BARE_URDF = """<?xml version="1.0"?>
<robot name="bare">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0 0 -0.025"/><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-6"/></inertial>
  </link>
  <link name="lower">
    <inertial><origin xyz="0 0 -0.025"/><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="hip" type="continuous">
    <parent link="base"/><child link="upper"/><axis xyz="1 0 0"/>
  </joint>
  <joint name="knee" type="continuous">
    <parent link="upper"/><child link="lower"/><origin xyz="0 0 -0.05"/><axis xyz="1 0 0"/>
  </joint>
</robot>
"""

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    # WebGL without a GPU: SwiftShader, opted into explicitly (the silent
    # fallback to it is deprecated)
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    # any host name fails to resolve, so a request cannot leave the machine;
    # the NetLog still records that it was made
    "--host-resolver-rules=MAP * ~NOTFOUND",
    "--window-size=800,600", "--enable-logging=stderr", "--v=0",
]
WIDTH, HEIGHT = 800, 600
# Chromium's virtual time is loose with a page that renders every frame: a
# shot at 300 ms lands anywhere up to the end of a 3 s animation on a busy
# machine. Only a shot well after the end is certain: a finished animation
# holds its last frame. The start is shown by holding the animation at t = 0.
AFTER_END_MS = 5000
CONSOLE = re.compile(r':CONSOLE[^\]]*\] "(.*)", source: ')
# SwiftShader's notes on pixel read-back for the screenshot, not the page's
GL_NOTE = re.compile(r"GL Driver Message \(OpenGL, Performance")
PROBLEM = re.compile(r"uncaught|error|fail|unsupported|deprecated", re.IGNORECASE)
DELETE_ROBOT = '<script>viewer.handle_command({type: "delete", path: "/meshcat/underact/robot"});</script>'
HOLD_AT_START = "<script>viewer.animator.pause(); viewer.animator.seek(0);</script>"

NO_CHROMIUM = "needs headless Chromium at /usr/bin/chromium (CI installs the Debian package)"


def browser_test(test):
    """Marked ``browser``; skipped, saying why, where Chromium is absent."""
    return pytest.mark.browser(pytest.mark.skipif(not CHROMIUM.exists(), reason=NO_CHROMIUM)(test))


# -- helpers -------------------------------------------------------------


def swing(system: ua.System, offset, duration: float = 3.0) -> ua.Trajectory:
    """A swing-up run from off hanging rest: the robot moves whatever the
    default gains do."""
    q0 = system.hanging_configuration() + np.asarray(offset, dtype=float)
    return ua.simulate(system, ua.swing_up(system), q0, np.zeros(system.n), duration=duration, dt=2e-3)


def sweep(system: ua.System, duration: float = 3.0) -> ua.Trajectory:
    """A hand-made run: the joints turn steadily in opposite senses, so every
    pose differs from the last."""
    t = np.linspace(0.0, duration, 301)
    q = system.hanging_configuration() + np.outer(t / duration, np.resize([2.4, -2.4], system.n))
    return ua.Trajectory(t, q, np.gradient(q, t, axis=0), np.zeros((len(t), system.n_active)),
                         ["swing-up"] * len(t), system.joint_names)


def two_modes(system: ua.System, switch: float = 1.2, duration: float = 2.0) -> ua.Trajectory:
    """A hand-made trajectory: both joints turn at 1 rad/s; the mode goes
    from swing-up to balance at ``switch``."""
    t = np.linspace(0.0, duration, 201)
    q = system.hanging_configuration() + np.outer(t, np.ones(system.n))
    mode = np.where(t < switch, "swing-up", "balance")
    return ua.Trajectory(t, q, np.ones_like(q), np.zeros((len(t), system.n_active)), mode, system.joint_names)


def joint_positions(system: ua.System, q) -> dict[str, np.ndarray]:
    data = system.model.createData()
    pin.forwardKinematics(system.model, data, system.to_pinocchio(np.asarray(q, dtype=float)))
    return {name: data.oMi[j].translation.copy() for j, name in enumerate(system.joint_names, start=1)}


def page_commands(page: Path) -> list[dict]:
    """The meshcat commands recorded in an exported page."""
    blob = re.search(r'<script id="underact-commands" type="application/json">(.*?)</script>',
                     page.read_text(), re.S).group(1)
    return [umsgpack.unpackb(base64.b64decode(command)) for command in json.loads(blob)]


def server_commands(viewer: meshcat.Visualizer) -> list[dict]:
    """The scene a meshcat server holds, as the commands it would replay."""
    blobs = re.findall(r'base64,([A-Za-z0-9+/=]+)"', viewer.static_html())
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def animation_clips(commands: list[dict]) -> dict[str, dict]:
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    return {entry["path"]: entry["clip"] for entry in animation["animations"]}


def track(clip: dict, name: str) -> dict:
    (found,) = [t for t in clip["tracks"] if t["name"] == "." + name]
    return found


def objects(commands: list[dict]) -> dict[str, dict]:
    return {c["path"].removesuffix("/<object>"): c["object"] for c in commands if c["type"] == "set_object"}


def last_transform(commands: list[dict], path: str) -> np.ndarray:
    matrices = [c["matrix"] for c in commands if c["type"] == "set_transform" and c["path"] == path]
    return np.array(matrices[-1]).reshape(4, 4).T  # meshcat sends column-major


def last_property(commands: list[dict], path: str, name: str):
    return [c["value"] for c in commands
            if c["type"] == "set_property" and c["path"] == path and c["property"] == name][-1]


@contextmanager
def meshcat_server():
    """A meshcat server in a child process on loopback, killed on exit."""
    viewer = meshcat.Visualizer()
    try:
        yield viewer
    finally:
        viewer.window.server_proc.kill()
        viewer.window.server_proc.wait(timeout=10)


def assert_gone(process: subprocess.Popen) -> None:
    assert process.poll() is not None
    with pytest.raises(ProcessLookupError):  # reaped: no such process, not even a zombie
        os.kill(process.pid, 0)


# -- the browser ---------------------------------------------------------


@dataclass
class Render:
    """One page in headless Chromium: the screenshot, the console messages
    that look like problems, and the URLs requested over the network."""

    image: np.ndarray
    problems: list[str]
    requests: list[str]


def render(page: Path, time_ms: int, workdir: Path) -> Render:
    """Open ``page`` from file:// in a fresh profile and take a screenshot
    once ``time_ms`` of virtual time have passed."""
    workdir.mkdir(parents=True)
    shot, netlog = workdir / "shot.png", workdir / "netlog.json"
    result = subprocess.run(
        [str(CHROMIUM), *CHROMIUM_FLAGS, f"--user-data-dir={workdir / 'profile'}",
         f"--screenshot={shot}", f"--virtual-time-budget={time_ms}", f"--log-net-log={netlog}",
         page.as_uri()],
        capture_output=True, text=True, timeout=120,
    )
    assert shot.exists(), f"Chromium wrote no screenshot (exit {result.returncode}):\n{result.stderr[-3000:]}"
    messages = CONSOLE.findall(result.stderr)
    return Render(
        image=np.asarray(Image.open(shot).convert("RGB"), dtype=np.int16),
        problems=[m for m in messages if PROBLEM.search(m) and not GL_NOTE.search(m)],
        requests=_page_requests(netlog),
    )


def _page_requests(netlog: Path) -> list[str]:
    """URLs the page requested. Chromium's own background requests carry no
    initiator; a file:// page's requests carry its opaque origin."""
    log = json.loads(netlog.read_text())
    start_job = log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    starts = [e["params"] for e in log["events"] if e["type"] == start_job and "url" in e.get("params", {})]
    return [start["url"] for start in starts if start.get("initiator") != "not an origin"]


def changed(a: Render, b: Render) -> np.ndarray:
    """Pixels that differ clearly between two screenshots."""
    return np.abs(a.image - b.image).max(axis=2) > 40


def bounding_box(mask: np.ndarray) -> tuple[int, int, int, int]:
    rows, cols = np.nonzero(mask)
    return int(cols.min()), int(rows.min()), int(cols.max()), int(rows.max())


@dataclass
class Shown:
    """An exported run after its end, held at its start, and after its end
    without the robot."""

    trajectory: ua.Trajectory
    end: Render
    start: Render
    no_robot: Render


def show(system: ua.System, trajectory: ua.Trajectory, workdir: Path) -> Shown:
    page = export_html(system, trajectory, workdir / "page.html", ghost=system.upright_configuration())
    pages = [page, _with_script(page, "start", HOLD_AT_START), _with_script(page, "no-robot", DELETE_ROBOT)]
    after_end = int(trajectory.duration * 1000) + AFTER_END_MS
    with ThreadPoolExecutor(max_workers=2) as pool:  # one browser per core
        end, start, bare = pool.map(lambda p: render(p, after_end, workdir / p.stem), pages)
    return Shown(trajectory, end, start, bare)


def _with_script(page: Path, name: str, script: str) -> Path:
    """A copy of ``page`` that runs ``script`` once the scene is loaded."""
    head, _, tail = page.read_text().rpartition("</body>")
    variant = page.with_name(f"{name}.html")
    variant.write_text(head + script + "</body>" + tail)
    return variant


@pytest.fixture(scope="module", params=["acrobot", "double_pendulum", "no_visuals"])
def shown(request, tmp_path_factory) -> Shown:
    """The Acrobot swinging up, and the two other models sweeping, each
    exported and rendered once per module."""
    if not CHROMIUM.exists():
        pytest.skip(NO_CHROMIUM)
    workdir = tmp_path_factory.mktemp(request.param)
    if request.param == "acrobot":
        acrobot = request.getfixturevalue("acrobot")
        return show(acrobot, swing(acrobot, [1.0, 0.0]), workdir)
    if request.param == "double_pendulum":
        system = ua.load(DOUBLE_PENDULUM, passive=["joint1"], package_dirs=[SHARE])
    else:
        (workdir / "bare.urdf").write_text(BARE_URDF)
        system = ua.load(workdir / "bare.urdf", passive=["hip"])
    return show(system, sweep(system), workdir)


@browser_test
def test_a_texture_on_a_server_is_not_fetched(tmp_path):
    """The page's policy keeps it offline whatever its meshes name: this
    COLLADA triangle's texture is an http:// URL (without the policy the
    page requests it)."""
    robot = tmp_path / "robot"
    robot.mkdir()
    (robot / "tri.dae").write_bytes((Path(__file__).parent / "textured_triangle.dae").read_bytes())
    (robot / "r.urdf").write_text(BARE_URDF.replace(
        '<link name="upper">', '<link name="upper"><visual><geometry><mesh filename="tri.dae"/></geometry></visual>'))
    system = ua.load(robot / "r.urdf", passive=["hip"])
    page = export_html(system, sweep(system, 0.5), tmp_path / "page.html")
    assert "http://leak.invalid/skin.png" in str(_drawn_meshes(page))  # premise: the page carries the URL
    assert render(page, 1500, tmp_path / "browser").requests == []


@browser_test
def test_page_draws_the_robot_well_in_view(shown):
    robot = changed(shown.end, shown.no_robot)
    left, top, right, bottom = bounding_box(robot)
    # big enough to see, inside the frame (not clipped), and only the robot changed
    assert max((right - left) / WIDTH, (bottom - top) / HEIGHT) > 0.15, (left, top, right, bottom)
    assert left > 0.02 * WIDTH and right < 0.98 * WIDTH, (left, right)
    assert top > 0.02 * HEIGHT and bottom < 0.98 * HEIGHT, (top, bottom)
    assert robot.mean() < 0.2


@browser_test
def test_page_autoplays_to_the_end(shown):
    run = shown.trajectory
    assert np.abs(run.q[-1] - run.q[0]).max() > 0.3, "premise: the run ends away from its start"
    # the scene is loaded at the first frame; by now the animation has moved it
    moved = changed(shown.start, shown.end)
    assert moved.sum() > 200
    robot = changed(shown.end, shown.no_robot) | changed(shown.start, shown.no_robot)
    assert (moved & ~robot).sum() < 0.05 * moved.sum()  # what moved is the robot


@browser_test
def test_page_is_offline_and_error_free(shown):
    for rendered in (shown.end, shown.start, shown.no_robot):
        assert rendered.requests == []
        assert rendered.problems == []


@browser_test
def test_harness_sees_requests_and_errors(tmp_path):
    """The checks above can fail: a page that fetches from a CDN and throws."""
    page = tmp_path / "bad.html"
    page.write_text('<html><body><script src="https://cdn.example.org/three.js"></script>'
                    '<script>undefinedFunction();</script></body></html>')
    rendered = render(page, 500, tmp_path / "render")
    assert rendered.requests == ["https://cdn.example.org/three.js"]
    assert any(m.startswith("Uncaught ReferenceError") for m in rendered.problems)


# -- the recorded animation ----------------------------------------------


def test_animation_has_one_frame_per_tick_over_the_whole_run(acrobot, tmp_path):
    run = swing(acrobot, [1.0, 0.0], duration=2.05)  # not a whole number of frames
    fps = 24
    clips = animation_clips(page_commands(export_html(acrobot, run, tmp_path / "a.html", fps=fps)))
    frames = 50  # 2.05 s at 24 fps: frames at 0, 1/24, ..., 49/24 s, the last within half a frame of the end
    expected = [joint_positions(acrobot, [np.interp(k / fps, run.t, column) for column in run.q.T])
                for k in range(frames)]
    for joint in acrobot.joint_names:
        clip = clips[f"/meshcat/underact/robot/{joint}"]
        assert clip["fps"] == fps
        position = track(clip, "position")
        assert [key["time"] for key in position["keys"]] == list(range(frames))
        assert [key["time"] for key in track(clip, "quaternion")["keys"]] == list(range(frames))
        np.testing.assert_allclose([key["value"] for key in position["keys"]],
                                   [frame[joint] for frame in expected], atol=1e-9)


def test_animation_autoplays_once_or_loops(acrobot, tmp_path):
    run = two_modes(acrobot)
    (once,) = [c for c in page_commands(export_html(acrobot, run, tmp_path / "once.html"))
               if c["type"] == "set_animation"]
    (looped,) = [c for c in page_commands(export_html(acrobot, run, tmp_path / "loop.html", loop=True))
                 if c["type"] == "set_animation"]
    assert once["options"] == {"play": True, "repetitions": 1}
    assert looped["options"] == {"play": True, "repetitions": float("inf")}


def test_mode_labels_show_while_their_mode_runs(acrobot, tmp_path):
    commands = page_commands(export_html(acrobot, two_modes(acrobot, switch=1.2), tmp_path / "m.html", fps=30))
    clips = animation_clips(commands)
    swinging = track(clips["/meshcat/underact/mode/swing-up"], "visible")["keys"]
    balancing = track(clips["/meshcat/underact/mode/balance"], "visible")["keys"]
    assert swinging == [{"time": 0, "value": True}, {"time": 36, "value": False}]
    assert balancing == [{"time": 0, "value": False}, {"time": 36, "value": True}]
    label = objects(commands)["/meshcat/underact/mode/balance"]
    assert label["textures"][0]["text"] == "balance"


def test_ghost_is_a_translucent_robot_at_the_target(acrobot, tmp_path):
    upright = acrobot.upright_configuration()
    commands = page_commands(export_html(acrobot, two_modes(acrobot), tmp_path / "g.html", ghost=upright))
    at_upright = joint_positions(acrobot, upright)
    for joint in acrobot.joint_names:
        pose = last_transform(commands, f"/meshcat/underact/ghost/{joint}")
        np.testing.assert_allclose(pose[:3, 3], at_upright[joint], atol=1e-12)
    ghosts = {path: obj for path, obj in objects(commands).items() if "/ghost/" in path}
    assert ghosts
    for obj in ghosts.values():
        (material,) = obj["materials"]
        assert material["transparent"] and material["opacity"] < 0.5


def test_passive_and_active_joints_differ_in_colour(acrobot, tmp_path):
    drawn = objects(page_commands(export_html(acrobot, two_modes(acrobot), tmp_path / "c.html")))
    colour = {joint: drawn[f"/meshcat/underact/robot/{joint}/joint"]["materials"][0]["color"]
              for joint in acrobot.joint_names}
    assert colour["shoulder"] != colour["elbow"]


def test_urdf_visuals_and_meshes_are_drawn(acrobot, tmp_path):
    drawn = objects(page_commands(export_html(acrobot, two_modes(acrobot), tmp_path / "a.html")))
    cylinder = drawn["/meshcat/underact/robot/shoulder/link1_0"]["geometries"][0]
    assert (cylinder["type"], cylinder["height"], cylinder["radiusTop"]) == ("CylinderGeometry", 1.0, 0.04)
    pendulum = ua.load(DOUBLE_PENDULUM, passive=["joint1"], package_dirs=[SHARE])
    drawn = objects(page_commands(export_html(pendulum, two_modes(pendulum), tmp_path / "d.html")))
    meshes = {path: obj["geometries"][0] for path, obj in drawn.items()
              if obj["geometries"][0]["type"] == "_meshfile_geometry"}
    assert set(meshes) == {"/meshcat/underact/robot/universe/base_link_0",
                           "/meshcat/underact/robot/joint1/link1_0",
                           "/meshcat/underact/robot/joint2/link2_0"}
    stl = (DOUBLE_PENDULUM.parents[1] / "meshes" / "link2.stl").read_bytes()
    assert meshes["/meshcat/underact/robot/joint2/link2_0"]["data"].data == stl


def test_a_model_built_in_code_is_drawn_from_its_tree(acrobot, tmp_path):
    system = ua.System.from_pinocchio(acrobot.model, passive=["shoulder"])
    drawn = objects(page_commands(export_html(system, two_modes(system), tmp_path / "p.html")))
    robot = sorted(path.removeprefix("/meshcat/underact/robot/") for path in drawn if "/robot/" in path)
    assert robot == ["elbow/bob", "elbow/joint", "elbow/rod-tip", "shoulder/joint", "shoulder/rod-elbow"]
    rod = drawn["/meshcat/underact/robot/shoulder/rod-elbow"]["geometries"][0]
    assert rod["height"] == pytest.approx(1.0)  # shoulder to elbow


def test_camera_frames_the_reach_whatever_the_size(acrobot, tmp_path):
    """The same robot at 1/20 scale: the camera comes 20 times closer."""
    small = acrobot.model.copy()
    for j in range(1, small.njoints):
        small.jointPlacements[j].translation *= 0.05
        small.inertias[j].lever *= 0.05
    distance = {}
    for name, model in (("large", acrobot.model), ("small", small)):
        system = ua.System.from_pinocchio(model, passive=["shoulder"])
        commands = page_commands(export_html(system, two_modes(system), tmp_path / f"{name}.html"))
        position = last_property(commands, "/Cameras/default/rotated/<object>", "position")
        distance[name] = np.linalg.norm(position)
    assert distance["small"] == pytest.approx(0.05 * distance["large"])
    assert 2.0 < distance["large"] < 10.0  # a 2 m reach, seen whole


def test_page_is_self_contained(acrobot, tmp_path):
    text = export_html(acrobot, two_modes(acrobot), tmp_path / "a.html").read_text()
    assert "<script src" not in text and "<link" not in text
    assert "MeshCat" in text  # the viewer is inlined


# -- live play -----------------------------------------------------------


def test_play_streams_the_trajectory_to_a_live_viewer(acrobot):
    run = two_modes(acrobot, switch=1.2, duration=2.0)
    with meshcat_server() as viewer:
        server = viewer.window.server_proc
        assert viewer.url().startswith("http://127.0.0.1:")
        assert play(acrobot, run, viewer=viewer, speed=4.0, ghost=acrobot.upright_configuration()) is viewer
        scene = server_commands(viewer)
    assert_gone(server)
    at_end = joint_positions(acrobot, run.q[-1])
    for joint in acrobot.joint_names:
        pose = last_transform(scene, f"/meshcat/underact/robot/{joint}")
        np.testing.assert_allclose(pose[:3, 3], at_end[joint], atol=1e-9)
    assert last_property(scene, "/meshcat/underact/mode/balance", "visible") is True
    assert last_property(scene, "/meshcat/underact/mode/swing-up", "visible") is False
    assert any("/meshcat/underact/ghost/" in c["path"] for c in scene if c["type"] == "set_object")


def test_play_paces_frames_at_trajectory_time_over_speed(acrobot, monkeypatch):
    """Frame k is due at t_k / speed after the start (a fake clock: no timing)."""

    class Clock:
        now = 100.0
        deadlines: list[float] = []

        def perf_counter(self):
            return self.now

        def sleep(self, seconds):
            self.now += seconds
            self.deadlines.append(self.now - 100.0)

    class Viewer:
        def __getitem__(self, path):
            return self

        def __getattr__(self, name):
            return lambda *args, **kwargs: None

    clock = Clock()
    monkeypatch.setattr(playback, "time", clock)
    run = two_modes(acrobot, switch=0.5, duration=1.0)
    play(acrobot, run, viewer=Viewer(), speed=4.0, fps=10)
    np.testing.assert_allclose(clock.deadlines, np.arange(11) / 10 / 4.0, atol=1e-12)


def listening_addresses(port: int) -> set[str]:
    """The local addresses of the sockets listening on TCP ``port`` (IPv4 as
    dotted quads, IPv6 as 32 hex digits), from the kernel's tables."""
    addresses = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for row in Path(table).read_text().splitlines()[1:] if Path(table).exists() else []:
            local, state = row.split()[1], row.split()[3]
            address, at = local.split(":")
            if state == "0A" and int(at, 16) == port:  # 0A: LISTEN
                addresses.add(".".join(str(b) for b in bytes.fromhex(address)[::-1]) if len(address) == 8 else address)
    return addresses


def test_play_without_a_viewer_starts_one_and_reuses_it(acrobot, monkeypatch, capsys):
    monkeypatch.setattr(playback, "_shared", None)
    monkeypatch.setattr(meshcat.Visualizer, "wait", lambda self: "no browser in a test")
    run = two_modes(acrobot, duration=0.5)
    first = play(acrobot, run, speed=10.0)
    server = first.window.server_proc
    try:
        assert play(acrobot, run, speed=10.0) is first
        assert "http://127.0.0.1:" in capsys.readouterr().out  # meshcat prints where to point the browser
        web_port = int(first.window.web_url.split(":")[2].split("/")[0])
        if Path("/proc/net/tcp").exists():  # Linux: what listens on the page's port, and where
            assert listening_addresses(web_port) == {"127.0.0.1"}
    finally:
        server.kill()
        server.wait(timeout=10)
    assert_gone(server)


# -- the command line ----------------------------------------------------


def test_cli_swingup_writes_the_animation(tmp_path, capsys):
    page = tmp_path / "swing.html"
    code = main(["swingup", str(ACROBOT), "--duration", "1", "--dt", "0.002", "--offset", "0.5",
                 "--html", str(page)])
    assert code in (0, 3)  # balanced or not within 1 s: the file is written either way
    assert f"animation:       {page}" in capsys.readouterr().out
    assert animation_clips(page_commands(page))


def test_cli_swingup_says_a_mesh_warning_once(tmp_path):
    """Said before the run (so nothing surprises after it), not again when the page is written."""
    page = tmp_path / "swing.html"
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        code = main(["swingup", str(_mesh_outside_the_folder(tmp_path)), "--passive", "joint1",
                     "--method", "noncollocated", "--duration", "0.1", "--html", str(page)])
    assert code == 3 and page.exists()  # 3: too short to balance, written all the same
    assert [str(w.message).count("outside the URDF's folder") for w in said if w.category is ua.MeshWarning] == [1]
    # and from the shell, as the command's errors are said: one line each, no Python source quoted
    done = subprocess.run([sys.executable, "-m", "underact", "swingup", str(tmp_path / "robot" / "moved.urdf"),
                           "--passive", "joint1", "--method", "noncollocated", "--duration", "0.1", "--html",
                           str(page)], capture_output=True, text=True, timeout=600)
    lines = [line for line in done.stderr.splitlines() if "outside the URDF's folder" in line]
    assert len(lines) == 1 and lines[0].startswith("underact: warning: ") and "cli.py" not in done.stderr


def test_cli_play_html_writes_the_file_and_exits(acrobot, tmp_path, capsys):
    saved = swing(acrobot, [1.0, 0.0], duration=1.0).save(tmp_path / "run.csv")
    page = tmp_path / "run.html"
    assert main(["play", str(saved), str(ACROBOT), "--gravity", "9.8", "--html", str(page)]) == 0
    assert str(page) in capsys.readouterr().out
    clip = animation_clips(page_commands(page))["/meshcat/underact/robot/elbow"]
    assert len(track(clip, "position")["keys"]) == 31
    assert main(["play", str(saved), str(ACROBOT), "--gravity", "9.8", "--html", str(page), "--loop"]) == 0
    (animation,) = [c for c in page_commands(page) if c["type"] == "set_animation"]
    assert animation["options"]["repetitions"] == float("inf")  # --loop reaches the page
    assert main(["play", str(saved), str(ACROBOT), "--html", str(page), "--speed", "2"]) == 2
    assert "--speed: only for live playback" in capsys.readouterr().err


def test_cli_play_reports_a_trajectory_of_another_robot(tmp_path, capsys):
    t = np.linspace(0, 1, 11)
    other = ua.Trajectory(t, np.zeros((11, 3)), np.zeros((11, 3)), np.zeros((11, 1)), ["swing-up"] * 11)
    saved = other.save(tmp_path / "three.csv")
    assert main(["play", str(saved), str(ACROBOT), "--html", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert "(11, 3)" in err and "(11, 2)" in err
    assert not (tmp_path / "x.html").exists()


# -- bad input -----------------------------------------------------------


def test_trajectory_of_the_wrong_width_names_both_shapes(acrobot, tmp_path):
    t = np.linspace(0, 1, 5)
    wrong = ua.Trajectory(t, np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 1)), ["swing-up"] * 5)
    with pytest.raises(InputError, match=r"\(5, 3\).*\(5, 2\)"):
        export_html(acrobot, wrong, tmp_path / "x.html")
    with pytest.raises(InputError, match=r"\(5, 3\)"):
        play(acrobot, wrong)  # refused before any viewer is started


def test_unwritable_output_is_named(acrobot, tmp_path):
    missing = tmp_path / "no-such-folder" / "x.html"
    with pytest.raises(InputError, match=re.escape(str(missing))):
        export_html(acrobot, two_modes(acrobot), missing)
    with pytest.raises(InputError, match=re.escape(str(tmp_path))):
        export_html(acrobot, two_modes(acrobot), tmp_path)  # a folder


def test_a_missing_mesh_is_named_and_its_link_drawn_as_a_rod(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text(DOUBLE_PENDULUM.read_text().replace("meshes/link2.stl", "meshes/nowhere.stl"))
    pendulum = ua.load(broken, passive=["joint1"])
    with pytest.warns(ua.UnderactWarning, match=r"nowhere\.stl of link 'link2' not found.*drawn as a rod"):
        page = export_html(pendulum, two_modes(pendulum), tmp_path / "x.html")
    drawn = objects(page_commands(page))
    assert "/meshcat/underact/robot/joint1/link1_0" in drawn  # the meshes that exist
    assert drawn["/meshcat/underact/robot/joint2/rod-tip"]["geometries"][0]["type"] == "CylinderGeometry"
    assert not any(path.startswith("/meshcat/underact/robot/joint2/link2") for path in drawn)


def test_a_mesh_playback_cannot_draw_is_refused_before_anything_runs(tmp_path):
    """check_visuals (which the command line calls before a run) names the file
    and its link; before, a PLY mesh failed only when the page was drawn."""
    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    (tmp_path / "robot" / "meshes" / "tri.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    path = tmp_path / "robot" / "ply.urdf"
    path.write_text(re.sub(r"package://[^\"]*/link2\.stl", "meshes/tri.ply", DOUBLE_PENDULUM.read_text()))
    pendulum = ua.load(path, passive=["joint1"])
    message = re.escape(f"mesh {tmp_path / 'robot' / 'meshes' / 'tri.ply'} of link 'link2' is a file playback "
                        "cannot draw; it draws boxes, cylinders, spheres and .stl, .obj, .dae meshes")
    with pytest.raises(ua.ModelError, match=message):
        check_visuals(pendulum)
    with pytest.raises(ua.ModelError, match=message):
        export_html(pendulum, two_modes(pendulum), tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


def test_a_mesh_file_that_cannot_be_read_is_refused_before_the_run(tmp_path):
    robot = tmp_path / "robot"
    robot.mkdir()
    (robot / "bad.stl").write_text("solid x\n" + "not a facet\n" * 50)
    path = robot / "bad.urdf"
    path.write_text(DOUBLE_PENDULUM.read_text().replace("package://example-robot-data/robots/"
                                                        "double_pendulum_description/meshes/link2.stl", "bad.stl"))
    pendulum = ua.load(path, passive=["joint1"])
    with pytest.raises(ua.ModelError, match=re.escape(f"{path}: cannot load the visual geometry: mesh "
                                                      f"{robot / 'bad.stl'} cannot be read: ")):
        check_visuals(pendulum)


def test_example_robot_data_meshes_need_no_package_dir(tmp_path):
    pendulum = ua.load(DOUBLE_PENDULUM, passive=["joint1"])  # no package_dirs
    page = export_html(pendulum, two_modes(pendulum), tmp_path / "dp.html")
    meshes = [obj for obj in objects(page_commands(page)).values()
              if obj["geometries"][0]["type"] == "_meshfile_geometry"]
    assert len(meshes) == 3


def _mesh_outside_the_folder(tmp_path):
    """example-robot-data's double pendulum with link2's mesh in a sibling folder."""
    elsewhere = tmp_path / "elsewhere" / "link2.stl"
    elsewhere.parent.mkdir()
    elsewhere.write_bytes((DOUBLE_PENDULUM.parents[1] / "meshes" / "link2.stl").read_bytes())
    moved = tmp_path / "robot" / "moved.urdf"
    moved.parent.mkdir()
    moved.write_text(DOUBLE_PENDULUM.read_text().replace("package://example-robot-data/robots/"
                                                         "double_pendulum_description/meshes/link2.stl",
                                                         "../elsewhere/link2.stl"))
    return moved


def _drawn_meshes(page: Path) -> dict[str, bytes]:
    """Each mesh file's contents the page carries (STL as bytes, text formats as str), by object path."""
    meshes = {path: obj["geometries"][0]["data"] for path, obj in objects(page_commands(page)).items()
              if obj["geometries"][0]["type"] == "_meshfile_geometry"}
    return {path: getattr(data, "data", data) for path, data in meshes.items()}


def test_a_mesh_outside_the_urdf_folder_is_not_read(tmp_path):
    """No path a URDF names leaves the folders the user chose: the page does
    not carry the file, the link is a rod, and naming the folder draws it."""
    moved = _mesh_outside_the_folder(tmp_path)
    pendulum = ua.load(moved, passive=["joint1"])
    with pytest.warns(ua.MeshWarning, match=r"link2\.stl of link 'link2' lies outside the URDF's folder, .* not read"):
        meshes = _drawn_meshes(export_html(pendulum, two_modes(pendulum), tmp_path / "x.html"))
    secret = (tmp_path / "elsewhere" / "link2.stl").read_bytes()
    assert "/meshcat/underact/robot/joint2/link2_0" not in meshes and secret not in meshes.values()
    assert "/meshcat/underact/robot/joint2/rod-tip" in objects(page_commands(tmp_path / "x.html"))
    allowed = ua.load(moved, passive=["joint1"], package_dirs=[tmp_path / "elsewhere"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", ua.MeshWarning)
        meshes = _drawn_meshes(export_html(allowed, two_modes(allowed), tmp_path / "y.html"))
    assert meshes["/meshcat/underact/robot/joint2/link2_0"] == secret


def test_a_ros_packages_meshes_beside_its_urdf_folder_are_drawn(tmp_path):
    """pkg/urdf/robot.urdf naming ../meshes/link2.stl: the package is the folder chosen."""
    package = tmp_path / "pkg"
    (package / "meshes").mkdir(parents=True)
    (package / "package.xml").write_text("<package format='3'><name>pkg</name></package>")
    stl = (DOUBLE_PENDULUM.parents[1] / "meshes" / "link2.stl").read_bytes()
    (package / "meshes" / "link2.stl").write_bytes(stl)
    moved = _mesh_outside_the_folder(tmp_path)
    urdf = package / "urdf" / "robot.urdf"
    urdf.parent.mkdir()
    urdf.write_text(moved.read_text().replace("../elsewhere/link2.stl", "../meshes/link2.stl"))
    pendulum = ua.load(urdf, passive=["joint1"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", ua.MeshWarning)
        assert _drawn_meshes(export_html(pendulum, two_modes(pendulum), tmp_path / "x.html"))[
            "/meshcat/underact/robot/joint2/link2_0"] == stl
    (package / "package.xml").unlink()  # no package: the URDF's folder alone
    with pytest.warns(ua.MeshWarning, match="lies outside the URDF's folder"):
        export_html(pendulum, two_modes(pendulum), tmp_path / "y.html")


def test_a_symlink_out_of_the_urdf_folder_is_not_followed(tmp_path):
    moved = _mesh_outside_the_folder(tmp_path)
    (moved.parent / "link2.stl").symlink_to(tmp_path / "elsewhere" / "link2.stl")
    moved.write_text(moved.read_text().replace("../elsewhere/link2.stl", "link2.stl"))
    pendulum = ua.load(moved, passive=["joint1"])
    with pytest.warns(ua.MeshWarning, match=rf"link2.stl \(a link to {tmp_path / 'elsewhere' / 'link2.stl'}\)"):
        meshes = _drawn_meshes(export_html(pendulum, two_modes(pendulum), tmp_path / "x.html"))
    assert (tmp_path / "elsewhere" / "link2.stl").read_bytes() not in meshes.values()


def test_a_package_path_cannot_climb_out_of_its_folder(tmp_path):
    moved = _mesh_outside_the_folder(tmp_path)
    (tmp_path / "packages" / "robot").mkdir(parents=True)
    moved.write_text(moved.read_text().replace("../elsewhere/link2.stl", "package://robot/../../elsewhere/link2.stl"))
    pendulum = ua.load(moved, passive=["joint1"], package_dirs=[tmp_path / "packages"])
    with pytest.warns(ua.MeshWarning, match="outside the URDF's folder"):
        meshes = _drawn_meshes(export_html(pendulum, two_modes(pendulum), tmp_path / "x.html"))
    assert (tmp_path / "elsewhere" / "link2.stl").read_bytes() not in meshes.values()


def test_a_relative_package_folder_is_the_working_folders(tmp_path, monkeypatch):
    (tmp_path / "packages" / "robot").mkdir(parents=True)
    (tmp_path / "packages" / "robot" / "link2.stl").write_bytes(
        (DOUBLE_PENDULUM.parents[1] / "meshes" / "link2.stl").read_bytes())
    moved = _mesh_outside_the_folder(tmp_path)
    moved.write_text(moved.read_text().replace("../elsewhere/link2.stl", "package://robot/link2.stl"))
    monkeypatch.chdir(tmp_path)
    pendulum = ua.load(moved, passive=["joint1"], package_dirs=["packages"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", ua.MeshWarning)
        assert "/meshcat/underact/robot/joint2/link2_0" in _drawn_meshes(export_html(pendulum, two_modes(pendulum),
                                                                                     tmp_path / "x.html"))


def test_a_mesh_over_the_read_limit_is_refused_before_it_is_loaded(tmp_path, monkeypatch):
    pendulum = ua.load(DOUBLE_PENDULUM, passive=["joint1"])
    monkeypatch.setenv("UNDERACT_MAX_FILE_BYTES", "100000")  # over the URDF, under its base's 604 kB mesh
    with pytest.raises(ua.InputError, match=r"base_link\.stl is \d+ bytes, over the 100000-byte limit"):
        export_html(pendulum, two_modes(pendulum), tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


def test_a_run_of_another_robot_with_the_same_joints_is_warned_about(acrobot, pendubot, tmp_path):
    """Same joint names, another active joint: the Acrobot's run on the Pendubot."""
    assert acrobot.joint_names == pendubot.joint_names and acrobot.active_joints != pendubot.active_joints
    made = two_modes(acrobot)
    run = ua.Trajectory(made.t, made.q, made.v, made.tau, made.mode, made.joint_names, acrobot.active_joints)
    with pytest.warns(ua.UnderactWarning, match=r"the trajectory's torques are for \['elbow'\], but .*pendubot"
                                                r"\.urdf's active joints are \['shoulder'\]"):
        export_html(pendubot, run, tmp_path / "x.html")
    with warnings.catch_warnings():
        warnings.simplefilter("error", ua.UnderactWarning)
        export_html(acrobot, run, tmp_path / "y.html")
        export_html(pendubot, made, tmp_path / "z.html")  # unnamed torques: nothing to compare


def test_a_package_folder_that_does_not_exist_is_refused(tmp_path):
    with pytest.raises(ua.ModelError, match=re.escape(f"package folder '{tmp_path / 'nowhere'}' does not exist")):
        ua.load(DOUBLE_PENDULUM, passive=["joint1"], package_dirs=[tmp_path / "nowhere"])


@pytest.mark.parametrize("bad", [dict(fps=0), dict(fps=float("nan")), dict(ghost=[0.0, 0.0, 0.0])])
def test_bad_options_are_refused(acrobot, tmp_path, bad):
    with pytest.raises(InputError):
        export_html(acrobot, two_modes(acrobot), tmp_path / "x.html", **bad)


def test_bad_times_are_refused(acrobot, tmp_path):
    run = two_modes(acrobot)
    run.t[5] = run.t[4]
    with pytest.raises(InputError, match=r"t\[5\]"):
        export_html(acrobot, run, tmp_path / "x.html")


def test_cli_play_refuses_a_bad_speed_before_starting_a_viewer(acrobot, tmp_path, capsys):
    saved = swing(acrobot, [1.0, 0.0], duration=0.1).save(tmp_path / "run.csv")
    with pytest.raises(SystemExit) as done:
        main(["play", str(saved), str(ACROBOT), "--speed", "0"])
    err = capsys.readouterr().err
    assert done.value.code == 2 and "argument --speed: must be positive" in err and "meshcat URL" not in err


def test_a_joint_has_one_colour_in_every_panel_and_the_shading_is_named():
    """The gymnast's passive joint comes first: its torque panel starts with
    an active joint, which must keep the colour it has above."""
    from underact.viz.plots import plot_time_history

    t = np.linspace(0.0, 1.0, 11)
    run = ua.Trajectory(t, np.zeros((11, 3)), np.zeros((11, 3)), np.zeros((11, 2)), ["swing-up"] * 6 + ["balance"] * 5,
                        ("hands", "shoulder", "hip"), ("shoulder", "hip"))
    angles, _, torques = plot_time_history(run).axes
    def colours(axes):  # of the curves (the switch's marker line has no label)
        return {line.get_label(): line.get_color() for line in axes.lines if not line.get_label().startswith("_")}

    colour = colours(angles)
    assert colours(torques) == {"shoulder": colour["shoulder"], "hip": colour["hip"]}
    assert len(set(colour.values())) == 3
    assert [text.get_text() for text in torques.get_legend().get_texts()] == ["shoulder", "hip", "swing-up", "balance"]


def test_the_units_shown_follow_the_joint_kinds(acrobot, tmp_path, capsys):
    """A cart-pole's cart is in m, m/s and N; mixed joints say both."""
    from underact.viz.plots import plot_time_history

    (tmp_path / "cartpole.urdf").write_text(CART_POLE)
    cartpole = ua.load(tmp_path / "cartpole.urdf", passive=["pole_joint"])
    run = ua.simulate(cartpole, ua.LQR(cartpole), cartpole.upright_configuration(), np.zeros(2), duration=0.05)
    labels = [axes.get_ylabel() for axes in plot_time_history(run, cartpole).axes]
    assert labels == ["position [rad or m]", "velocity [rad/s or m/s]", "force [N]"]
    labels = [axes.get_ylabel() for axes in plot_time_history(swing(acrobot, [1.0, 0.0], 0.05), acrobot).axes]
    assert labels == ["angle [rad]", "velocity [rad/s]", "torque [N m]"]
    assert main(["swingup", str(tmp_path / "cartpole.urdf"), "--passive", "pole_joint", "--duration", "0.1"]) == 3
    out = capsys.readouterr().out
    assert re.search(r"peak torque: +\[[-0-9.e]+\] N\n", out)
    assert re.search(r"final error: +[-0-9.e]+ rad or m \(largest over the whole run\)", out)


def test_plot_arguments_are_checked(acrobot, tmp_path):
    from underact.viz.plots import plot_time_history, save_figure
    from underact.viz.zero_dynamics import plot_reference

    run = swing(acrobot, [1.0, 0.0], duration=0.1)
    with pytest.raises(ua.InputError, match="plot_time_history needs a Trajectory"):
        plot_time_history("run.csv", acrobot)
    with pytest.raises(ua.InputError, match="system must be an underact System"):
        plot_time_history(run, "acrobot.urdf")
    with pytest.raises(ua.InputError, match="save_figure needs a matplotlib Figure"):
        save_figure("figure", tmp_path / "a.png")
    with pytest.raises(ua.InputError, match="dpi must be positive"):
        save_figure(plot_time_history(run, acrobot), tmp_path / "a.png", dpi=-1)
    with pytest.raises(ua.InputError, match=r"joint must index the passive joints \['shoulder'\] \(0..0\), got 5"):
        plot_reference(ua.ArctanReference(acrobot, alpha=1.0), acrobot, joint=5)
    with pytest.raises(ua.InputError, match="a file to write must be a path"):
        run.save(5)


# -- hostile files (the defects of the hardening issue) -------------------------


def test_a_tiny_csv_spanning_years_is_refused_at_once(acrobot, tmp_path):
    """Two rows, t = 0 and 1e9 s: it tried to allocate 224 GiB."""
    path = ua.Trajectory([0.0, 1e9], np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 1)), ["a", "a"],
                         acrobot.joint_names, acrobot.active_joints).save(tmp_path / "long.csv")
    done = subprocess.run([sys.executable, "-m", "underact.apps.cli", "play", str(path), str(ACROBOT), "--html",
                           str(tmp_path / "long.html")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and "spans 1e+09 s" in done.stderr and "Traceback" not in done.stderr


def test_a_long_trajectory_is_thinned_to_the_frame_cap(acrobot, tmp_path, monkeypatch):
    monkeypatch.setattr(playback, "MAX_FRAMES", 50)
    run = two_modes(acrobot, duration=100.0)
    with pytest.warns(ua.UnderactWarning, match=r"would take 3001 frames; showing 50"):
        page = export_html(acrobot, run, tmp_path / "long.html")
    clip = animation_clips(page_commands(page))["/meshcat/underact/robot/elbow"]
    assert len(track(clip, "position")["keys"]) == 50


def test_columns_are_matched_to_joints_by_name(acrobot, tmp_path):
    run = two_modes(acrobot)
    run.q[:, 1] += 0.5  # the elbow differs from the shoulder
    swapped = ua.Trajectory(run.t, run.q[:, ::-1], run.v[:, ::-1], run.tau, run.mode, ("elbow", "shoulder"))
    same = export_html(acrobot, run, tmp_path / "a.html")
    reordered = export_html(acrobot, swapped, tmp_path / "b.html")
    assert animation_clips(page_commands(same)) == animation_clips(page_commands(reordered))
    foreign = ua.Trajectory(run.t, run.q, run.v, run.tau, run.mode, ("foo", "bar"))
    with pytest.raises(InputError, match=r"columns are for joints \['foo', 'bar'\].*another robot"):
        export_html(acrobot, foreign, tmp_path / "c.html")


def test_node_names_stay_apart(tmp_path):
    text = (URDF / "acrobot.urdf").read_text().replace('"shoulder"', '"arm/1"').replace('"elbow"', '"arm_1"')
    path = tmp_path / "names.urdf"
    path.write_text(text)
    system = ua.load(path)
    page = export_html(system, two_modes(system), tmp_path / "names.html")
    clips = animation_clips(page_commands(page))
    assert {"/meshcat/underact/robot/arm%2F1", "/meshcat/underact/robot/arm_1"} <= set(clips)
