"""Trajectory playback in meshcat: live in a browser, or as one HTML file.

:func:`play` streams a :class:`~underact.Trajectory` to a live
meshcat viewer; :func:`export_html` records the same scene as a meshcat
animation in a single page that carries the viewer (three.js included) and
the meshes, so it opens offline from disk, autoplays, and has meshcat's
play/pause/scrub controls ("Open Controls", then "Animations").

The robot is drawn from the URDF's visual geometry, meshes included. A
model without visuals (or built in code) is drawn from its kinematic tree:
a rod from each joint to the next, and for an end link a rod out to its tip
(twice its centre of mass, the end of a uniform rod) with a bob at the centre
of mass. Every joint gets a sphere, coloured by its role: passive joints
yellow, active joints purple. The camera looks along the joints' rotation
axis (across the plane of motion of a planar robot) and frames the whole
reach of the robot, whatever its size.

Scene layout under ``/meshcat/underact``:

``robot/<joint>/<body>``
    one node per joint, moved with it; the bodies of its link fixed under it
``ghost/<joint>/<body>``
    an optional translucent copy at a target configuration
``mode/<mode>``
    one text label per controller mode, shown while that mode runs
"""

from __future__ import annotations

import atexit
import html
import json
import os
import subprocess
import sys
import time
import warnings
from base64 import b64encode
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.animation import Animation
from meshcat.visualizer import ViewerWindow

from .._checks import check_vector, positive_number
from .._files import PAGE_SUFFIXES, atomic_write, output_path
from ..exceptions import InputError, MeshWarning, ModelError, UnderactWarning
from ..model.system import System, check_system
from ..model.urdf import MeshReport, build_visual_model, read_urdf, resolve_meshes
from ..simulation.trajectory import Trajectory

__all__ = ["play", "export_html", "check_visuals", "PAGE_SUFFIXES"]

#: What :func:`export_html` writes.
#: The most frames a page or a live playback holds (11 minutes at 30 fps).
MAX_FRAMES = 20_000
#: The longest playback, in seconds of wall time.
MAX_PLAY_SECONDS = 24 * 3600.0

_ROOT = "underact"

# joint markers: yellow and purple stay apart for colour-blind eyes too
_PASSIVE_COLOR = 0xF2C200
_ACTIVE_COLOR = 0x7B3294
_LINK_COLOR = 0x9DA5AE
_GHOST_OPACITY = 0.3
# Sizes of the drawn parts, as fractions of the robot's reach.
_MARKER_RADIUS = 0.03
_ROD_RADIUS = 0.012
_BOB_RADIUS = 0.045
_LABEL_SIZE = 0.8
_LABEL_HEIGHT = 1.18  # the label's centre above the reach
# The frame holds the reach with room for the mode label above it.
_FRAME_MARGIN = 1.2
_FIELD_OF_VIEW = np.radians(75.0)  # meshcat's default camera, vertical
_ELEVATION = np.radians(15.0)  # look slightly down onto the plane of motion
# never straight down or up: the orbiting camera keeps z as its up
_MAX_ELEVATION = np.radians(75.0)

_VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
_MESH_FORMATS = (".stl", ".obj", ".dae")
_DRAWN = f"it draws boxes, cylinders, spheres and {', '.join(_MESH_FORMATS)} meshes"

# meshcat's cylinders stand along y (three.js), URDF ones along z.
_Y_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def play(
    system: System,
    trajectory: Trajectory,
    viewer: meshcat.Visualizer | None = None,
    speed: float = 1.0,
    loop: bool = False,
    fps: float = 30.0,
    ghost=None,
) -> meshcat.Visualizer:
    """Play a trajectory in a live meshcat viewer, in real time.

    Parameters
    ----------
    system
        The system that produced ``trajectory``.
    trajectory
        The run to show; ``q`` must have one column per coordinate of ``system``.
    viewer
        An open viewer to draw into (its ``underact`` subtree is replaced).
        Without one, a viewer is started whose server listens on loopback
        only, its web port too (meshcat's own listens on every interface;
        :mod:`underact.viz._meshcat_server`). It prints its URL (on a
        remote machine, forward its port), is reused by later calls, and
        stops when Python exits; playback then waits until a browser has
        the page open.
    speed
        Playback rate: 2 plays twice as fast as real time.
    loop
        Repeat until interrupted (Ctrl-C).
    fps
        Frames sent per second of trajectory time.
    ghost
        A configuration (minimal coordinates) to draw as a translucent
        target, e.g. ``system.upright_configuration()``.

    Returns
    -------
    meshcat.Visualizer
        The viewer, still showing the last frame.

    Raises
    ------
    InputError
        A trajectory that does not fit the system, a bad ``speed``, ``fps``
        or ``ghost``.
    ModelError
        A mesh file of the URDF cannot be found or drawn.
    """
    speed = positive_number(speed, "speed")
    times, frames, modes = _resample(system, trajectory, positive_number(fps, "fps"), speed)
    ghost = _check_ghost(system, ghost)
    scene = _Scene(system, _unique(modes))  # may refuse a mesh format: before any viewer starts
    if viewer is None:
        viewer = _shared_viewer()
        viewer.wait()  # frames sent before a browser connects are never seen
    scene.draw(viewer, frames[0], ghost)
    while True:
        start = time.perf_counter()
        shown = None
        for t, q, mode in zip(times, frames, modes):
            time.sleep(max(0.0, start + t / speed - time.perf_counter()))
            scene.place(viewer, "robot", q)
            if mode != shown:
                scene.show_mode(viewer, mode)
                shown = mode
        if not loop:
            return viewer


def export_html(
    system: System,
    trajectory: Trajectory,
    path: str | Path,
    fps: float = 30.0,
    ghost=None,
    loop: bool = False,
) -> Path:
    """Write a trajectory as a self-contained, autoplaying meshcat animation.

    The page inlines meshcat's viewer, three.js and the meshes: it opens from
    disk with no server and no network access. The trajectory is resampled
    at ``fps``; the animation has ``round(duration * fps) + 1`` frames and
    lasts the trajectory's duration to within half a frame.

    Parameters
    ----------
    system
        The system that produced ``trajectory``.
    trajectory
        The run to record.
    path
        The ``.html`` file to write.
    fps
        Animation frames per second.
    ghost
        A configuration to draw as a translucent target (see :func:`play`).
    loop
        Repeat the animation forever instead of stopping at the end.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        A trajectory that does not fit the system, a bad ``fps`` or
        ``ghost``, or a path that cannot be written.
    ModelError
        A mesh file of the URDF cannot be found or drawn.

    Examples
    --------
    >>> import underact as ua
    >>> from underact.viz.playback import export_html
    >>> acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)
    >>> run = ua.simulate(acrobot, ua.swing_up(acrobot), [-1.5708, 0.0], [0.0, 0.0], duration=4.0)
    >>> export_html(acrobot, run, "acrobot.html", ghost=acrobot.upright_configuration())
    PosixPath('acrobot.html')
    """
    path = output_path(path, PAGE_SUFFIXES)
    fps = positive_number(fps, "fps")
    _, frames, modes = _resample(system, trajectory, fps)
    ghost = _check_ghost(system, ghost)
    page = _Page()
    viewer = meshcat.Visualizer(window=page)
    scene = _Scene(system, _unique(modes))
    scene.draw(viewer, frames[0], ghost)
    viewer.set_animation(scene.animation(viewer, frames, modes, fps), play=True,
                         repetitions=float("inf") if loop else 1)
    title = f"{system.model.name}: {trajectory.duration:g} s (underact)"
    try:
        with atomic_write(path) as handle:
            handle.write(page.html(title))
    except OSError as err:
        raise InputError(f"cannot write the animation to {path}: {err.strerror}") from None
    return path


# -- the scene ---------------------------------------------------------


@dataclass(frozen=True)
class _Body:
    """One drawn piece, fixed in the frame of a joint (0: the world)."""

    name: str
    joint: int
    placement: np.ndarray  # 4x4 in the joint frame, mesh scale included
    geometry: mg.Geometry
    color: int
    opacity: float = 1.0


class _Scene:
    """The robot as meshcat objects, where its joints are at q, the mode
    labels and the camera."""

    def __init__(self, system: System, modes: list[str]) -> None:
        self.system = system
        self.modes = modes  # the controller modes, one label each
        self.model = system.model
        self.data = system.data  # a long chain's Data costs hundreds of MB: the system's is reused
        self.reach = _reach(system)
        visuals, bare = _visual_bodies(system)
        self.bodies = visuals + _skeleton_bodies(system, self.reach, bare) if visuals else \
            _skeleton_bodies(system, self.reach)
        self.bodies += _joint_markers(system, self.reach)
        self.view = _View.of(system, self.reach)

    def node(self, layer: str, joint: int) -> str:
        return f"{_ROOT}/{layer}/{_node_name(self.model.names[joint])}"

    def draw(self, viewer, q0: np.ndarray, ghost: np.ndarray | None) -> None:
        """Replace the ``underact`` subtree by the robot at ``q0``, the ghost,
        a hidden label per mode, and frame the camera on them."""
        viewer[_ROOT].delete()
        self._add_bodies(viewer, "robot", self.bodies, 1.0)
        self.place(viewer, "robot", q0)
        if ghost is not None:
            moving = [body for body in self.bodies if body.joint > 0]
            self._add_bodies(viewer, "ghost", moving, _GHOST_OPACITY)
            self.place(viewer, "ghost", ghost)
        for mode in self.modes:
            label = viewer[_label_node(mode)]
            label.set_object(_text_label(mode, _LABEL_SIZE * self.reach))
            label.set_transform(self.view.label_pose())
            label.set_property("visible", False)
        self.view.apply(viewer)

    def _add_bodies(self, viewer, layer: str, bodies: list[_Body], opacity: float) -> None:
        for body in bodies:
            node = viewer[f"{self.node(layer, body.joint)}/{_node_name(body.name)}"]
            material = mg.MeshPhongMaterial(color=body.color, opacity=body.opacity * opacity)
            node.set_object(body.geometry, material)
            node.set_transform(body.placement)

    def place(self, viewer, layer: str, q: np.ndarray) -> None:
        """Move the joint nodes of ``layer`` to ``q``, in a live viewer or an
        animation frame alike."""
        pin.forwardKinematics(self.model, self.data, self.system.to_pinocchio(q))
        for joint in range(1, self.model.njoints):
            viewer[self.node(layer, joint)].set_transform(self.data.oMi[joint].homogeneous)

    def show_mode(self, viewer, mode: str) -> None:
        for label in self.modes:
            viewer[_label_node(label)].set_property("visible", label == mode)

    def animation(self, viewer, frames: np.ndarray, modes: np.ndarray, fps: float) -> Animation:
        """Keyframes of every joint node at every frame, and of the labels'
        visibility wherever the mode changes (boolean tracks hold their value)."""
        animation = Animation(default_framerate=fps)
        for k, q in enumerate(frames):
            self.place(animation.at_frame(viewer, k), "robot", q)
        for k in np.flatnonzero(np.r_[True, modes[1:] != modes[:-1]]):
            frame = animation.at_frame(viewer, int(k))
            for label in self.modes:
                frame[_label_node(label)].set_property("visible", "boolean", bool(modes[k] == label))
        return animation


@dataclass(frozen=True)
class _View:
    """The camera: it orbits ``center`` from ``direction``, far enough to
    see a sphere of ``radius`` (the robot's reach) with room for the label."""

    center: np.ndarray
    direction: np.ndarray  # unit, from the center toward the camera
    radius: float

    @classmethod
    def of(cls, system: System, reach: float) -> _View:
        model = system.model
        data = system.data
        jacobian = pin.computeJointJacobians(model, data, pin.neutral(model))
        roots = [j for j in range(1, model.njoints) if model.parents[j] == 0]
        origins = np.array([data.oMi[j].translation for j in roots])
        center = origins.mean(axis=0)
        spread = float(np.max(np.linalg.norm(origins - center, axis=1)))
        return cls(center, _view_direction(jacobian[3:].T), reach + spread)

    @property
    def distance(self) -> float:
        return _FRAME_MARGIN * self.radius / np.sin(_FIELD_OF_VIEW / 2)

    def screen_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """World directions of the screen's right and up."""
        right = np.cross(-self.direction, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        return right, np.cross(right, -self.direction)

    def label_pose(self) -> np.ndarray:
        """Above the reach, facing the camera."""
        right, up = self.screen_axes()
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([right, up, self.direction])
        pose[:3, 3] = self.center + _LABEL_HEIGHT * self.radius * up
        return pose

    def apply(self, viewer) -> None:
        viewer["/Cameras/default"].set_transform(_translation(self.center))
        camera = viewer["/Cameras/default/rotated/<object>"]
        x, y, z = self.distance * self.direction
        camera.set_property("position", [x, z, -y])  # "rotated" is three.js's y-up frame
        camera.set_property("near", self.distance / 100)
        camera.set_property("far", self.distance * 100)
        # meshcat's grid (0.5 m cells) and axes (0.5 m), scaled by a power of
        # ten to the robot's size
        scale = [10.0 ** np.round(np.log10(self.radius / 2))] * 3
        viewer["/Grid"].set_property("scale", scale)
        viewer["/Axes"].set_property("scale", scale)


def _view_direction(axes: np.ndarray) -> np.ndarray:
    """Unit vector from the robot toward the camera, from the joints' world
    axes (one row per joint, zero for prismatic joints).

    Along their common rotation axis, so a planar robot is seen across its
    plane of motion, from the side where positive rotations turn
    counter-clockwise; then raised by ``_ELEVATION``. Without a revolute
    joint: the front view (from -y, x to the right).
    """
    axes = axes[np.linalg.norm(axes, axis=1) > 0.5]
    normal = np.array([0.0, -1.0, 0.0])
    if len(axes):
        summed = (np.sign(axes @ axes[0])[:, None] * axes).sum(axis=0)  # axes of either sign
        if np.linalg.norm(summed) > 1e-6:
            normal = summed / np.linalg.norm(summed)
    azimuth = np.arctan2(normal[1], normal[0])
    elevation = np.clip(np.arcsin(np.clip(normal[2], -1.0, 1.0)) + _ELEVATION, -_MAX_ELEVATION, _MAX_ELEVATION)
    return np.array([np.cos(elevation) * np.cos(azimuth),
                     np.cos(elevation) * np.sin(azimuth),
                     np.sin(elevation)])


def _reach(system: System) -> float:
    """How far the robot extends from its root joints, from its kinematics:
    link lengths (joint to joint) and prismatic travel summed along each
    chain, plus twice each link's centre-of-mass lever (a uniform rod's tip)."""
    model = system.model
    lower, upper = system.sampling_bounds()
    depth = np.zeros(model.njoints)
    tips = []
    for j, joint in enumerate(system.joints, start=1):
        parent = model.parents[j]
        link = np.linalg.norm(model.jointPlacements[j].translation) if parent > 0 else 0.0
        travel = max(abs(lower[j - 1]), abs(upper[j - 1])) if joint.kind == "prismatic" else 0.0
        depth[j] = depth[parent] + link + travel
        tips.append(depth[j] + 2 * np.linalg.norm(model.inertias[j].lever))
    return max(float(max(tips)), 1e-3)  # a point robot still gets a frame


# -- what is drawn -----------------------------------------------------


def check_visuals(system: System) -> MeshReport | None:
    """Find the meshes of a system's URDF visuals before anything is drawn
    (a command checks this before a long run, so nothing fails after it).

    A missing mesh is warned about (a :class:`~underact.exceptions.MeshWarning`)
    with its path (the link is drawn as a rod); so is a mesh outside the URDF's folder and the package folders,
    which is not read (an exported page would carry its file). A mesh of a format playback cannot
    draw is an error.

    Parameters
    ----------
    system
        The system; one built in code (no URDF) has nothing to check.

    Returns
    -------
    MeshReport or None
        What was found (None without a URDF).

    Raises
    ------
    ModelError
        A found mesh is not an STL, OBJ or COLLADA file, naming it and its
        link, or one the mesh loader cannot read.
    """
    checked = _checked_visuals(system)
    return None if checked is None else checked[0]


def _checked_visuals(system: System) -> tuple[MeshReport, pin.GeometryModel] | None:
    """:func:`check_visuals`, and the visual geometry it loaded (once: a
    robot's meshes can be large)."""
    if check_system(system).urdf_path is None:
        return None
    report = resolve_meshes(read_urdf(system.urdf_path), system.package_dirs)
    for link, mesh in report.found:
        if mesh.suffix.lower() not in _MESH_FORMATS:
            raise ModelError(f"{system.urdf_path}: mesh {mesh} of link {link!r} is a file playback cannot draw; "
                             f"{_DRAWN}")
    for link, mesh in report.missing:
        warnings.warn(f"{system.urdf_path}: mesh {mesh} of link {link!r} not found (package:// paths are looked "
                      f"up in {system.package_dirs}); the link is drawn as a rod", MeshWarning, stacklevel=4)
    for link, mesh in report.outside:
        target = mesh.resolve()
        where = f"{mesh}" + (f" (a link to {target})" if target != mesh.absolute() else "")
        warnings.warn(f"{system.urdf_path}: mesh {where} of link {link!r} lies outside the URDF's folder, its ROS "
                      f"package and the package folders {[str(p) for p in system.package_dirs]}; it is not read (a "
                      f"page would carry the file) and the link is drawn as a rod: to draw it, pass "
                      f"package_dirs=[{str(target.parent)!r}] (--package-dir)", MeshWarning, stacklevel=4)
    return report, build_visual_model(system.model, report.text, system.package_dirs, system.urdf_path)


def _visual_bodies(system: System) -> tuple[list[_Body], set[int]]:
    """The URDF's visuals (none for a model built in code or without any),
    and the joints whose links lost theirs to a missing mesh."""
    checked = _checked_visuals(system)
    if checked is None:
        return [], set()
    report, visuals = checked
    model = system.model
    bare = {model.frames[model.getFrameId(link)].parentJoint for link, _ in report.missing + report.outside
            if model.existFrame(link)}
    return [_visual_body(visual, system.urdf_path) for visual in visuals.geometryObjects], bare


def _visual_body(visual: pin.GeometryObject, urdf: Path) -> _Body:
    geometry, intrinsic = _shape(visual, urdf)
    rgba = np.clip(visual.meshColor, 0.0, 1.0)
    color = int(round(rgba[0] * 255)) << 16 | int(round(rgba[1] * 255)) << 8 | int(round(rgba[2] * 255))
    return _Body(visual.name, visual.parentJoint, visual.placement.homogeneous @ intrinsic,
                 geometry, color, float(rgba[3]))


def _shape(visual: pin.GeometryObject, urdf: Path) -> tuple[mg.Geometry, np.ndarray]:
    """meshcat geometry of a URDF visual, and its transform into the visual's frame."""
    shape = visual.geometry
    kind = type(shape).__name__  # coal (pin >= 3.4) and hpp-fcl name their shapes alike
    if kind == "Box":
        return mg.Box((2 * shape.halfSide).tolist()), np.eye(4)
    if kind == "Sphere":
        return mg.Sphere(float(shape.radius)), np.eye(4)
    if kind == "Cylinder":
        return mg.Cylinder(float(2 * shape.halfLength), float(shape.radius)), _Y_TO_Z
    mesh = Path(visual.meshPath)
    if mesh.suffix.lower() in _MESH_FORMATS:
        return _MeshFile(mesh), np.diag([*visual.meshScale, 1.0])
    raise ModelError(
        f"{urdf}: visual {visual.name!r} is a {kind} ({visual.meshPath}), which playback cannot draw; {_DRAWN}"
    )


def _skeleton_bodies(system: System, reach: float, joints: set[int] | None = None) -> list[_Body]:
    """The drawing from the kinematic tree, for a model without visuals (or
    for the links of ``joints`` only)."""
    model = system.model
    bodies = []
    for j in range(1, model.njoints) if joints is None else sorted(joints - {0}):
        children = [c for c in range(j + 1, model.njoints) if model.parents[c] == j]
        ends = [(f"rod-{model.names[c]}", model.jointPlacements[c].translation) for c in children]
        lever = model.inertias[j].lever
        if not children and np.linalg.norm(lever) > 1e-9:
            ends.append(("rod-tip", 2 * lever))
            bodies.append(_Body("bob", j, _translation(lever), mg.Sphere(_BOB_RADIUS * reach), _LINK_COLOR))
        bodies += [_rod(name, j, end, _ROD_RADIUS * reach) for name, end in ends
                   if np.linalg.norm(end) > 1e-9]
    return bodies


def _rod(name: str, joint: int, end: np.ndarray, radius: float) -> _Body:
    """A cylinder from the joint's origin to ``end``, in the joint frame."""
    length = float(np.linalg.norm(end))
    pose = _translation(end / 2)
    pose[:3, :3] = pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), end / length).toRotationMatrix()
    return _Body(name, joint, pose, mg.Cylinder(length, radius), _LINK_COLOR)


def _joint_markers(system: System, reach: float) -> list[_Body]:
    """A sphere at every joint: passive yellow, active purple."""
    return [_Body("joint", j, np.eye(4), mg.Sphere(_MARKER_RADIUS * reach),
                  _PASSIVE_COLOR if info.passive else _ACTIVE_COLOR)
            for j, info in enumerate(system.joints, start=1)]


def _text_label(text: str, size: float) -> mg.Mesh:
    # meshcat's viewer paints "_text" textures on a canvas, no font file needed
    texture = mg.GenericTexture({"type": "_text", "text": text, "font_size": 48, "font_face": "sans-serif"})
    return mg.Mesh(_Plane(size, size), mg.MeshBasicMaterial(map=texture, transparent=True))


class _Plane(mg.Geometry):
    """three.js's PlaneGeometry (meshcat 0.3 has no Python class for it)."""

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data) -> dict:
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height}


class _MeshFile(mg.Geometry):
    """A mesh file, sent as is and parsed in the browser by three.js."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.format = path.suffix.lower().lstrip(".")
        contents = path.read_bytes()
        # binary STL goes as a msgpack uint8 extension, the text formats as str
        self.contents = (umsgpack.Ext(mg.threejs_type(np.uint8)[1], contents) if self.format == "stl"
                         else contents.decode("utf-8", errors="replace"))

    def lower(self, object_data) -> dict:
        return {"uuid": self.uuid, "type": "_meshfile_geometry", "format": self.format,
                "data": self.contents}


# -- the page ----------------------------------------------------------

_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{policy}">
<title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>{viewer}</script>
<script id="underact-commands" type="application/json">{commands}</script>
<script>
// Replay the recorded meshcat commands in order and at once (meshcat's own
// static_html goes through fetch() promises, whose order is not guaranteed).
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
for (const command of JSON.parse(document.getElementById("underact-commands").textContent)) {{
  viewer.handle_command_bytearray(Uint8Array.from(atob(command), (c) => c.charCodeAt(0)));
}}
</script>
</body>
</html>
"""


#: Nothing from outside the page (a mesh file may name a texture on a
#: server): the viewer and the commands are inline, and its images data: or
#: blob: URLs it makes.
_POLICY = "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:"


class _Page:
    """Stands in for meshcat's server connection: keeps every command, then
    writes them with the viewer into one page."""

    def __init__(self) -> None:
        self.commands: list[str] = []

    def send(self, command) -> None:
        self.commands.append(b64encode(umsgpack.packb(command.lower())).decode("ascii"))

    def html(self, title: str) -> str:
        return _PAGE.format(title=html.escape(title), policy=_POLICY,
                            viewer=_VIEWER_JS.read_text(encoding="utf-8"), commands=json.dumps(self.commands))


# -- helpers -----------------------------------------------------------

_shared: meshcat.Visualizer | None = None


def _shared_viewer() -> meshcat.Visualizer:
    """The viewer :func:`play` uses when given none: started on first use
    (meshcat prints its URL), reused while its server runs."""
    global _shared
    if _shared is None or _shared.window.server_proc.poll() is not None:
        _shared = _loopback_viewer()
    return _shared


def _loopback_viewer() -> meshcat.Visualizer:
    """A viewer on a server of its own whose web port, too, listens on
    loopback only (:mod:`underact.viz._meshcat_server`); the server stops
    when Python exits."""
    # the file itself, not the module: no import of underact (Pinocchio, numba) in the server
    script = Path(__file__).with_name("_meshcat_server.py")
    paths = [str(Path(meshcat.__file__).parents[1]), os.environ.get("PYTHONPATH", "")]  # meshcat as here
    server = subprocess.Popen([sys.executable, "-u", str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              env={**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, paths))},
                              start_new_session=True)  # Ctrl-C reaches Python only
    atexit.register(_stop, server)
    for line in iter(server.stdout.readline, b""):  # until it says where it listens, or stops
        if line.startswith(b"zmq_url="):
            zmq_url = line.decode().strip().removeprefix("zmq_url=")
            break
    else:
        raise RuntimeError(f"meshcat's server stopped as it started: {server.stderr.read().decode(errors='replace')}")
    window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])  # prints the page's URL
    window.server_proc = server
    return meshcat.Visualizer(window=window)


def _stop(server: subprocess.Popen) -> None:
    server.kill()
    server.wait()


def _resample(system: System, trajectory: Trajectory, fps: float,
              speed: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frames every 1/fps s from the trajectory's start: times (from 0),
    configurations interpolated linearly, and the mode in force.

    A span that would play longer than :data:`MAX_PLAY_SECONDS` at ``speed``
    is refused; more than :data:`MAX_FRAMES` frames are thinned to that
    many (a lower frame rate), with a warning."""
    q = _columns(system, trajectory)
    t = trajectory.t
    span = float(t[-1] - t[0])
    if span / speed > MAX_PLAY_SECONDS:
        raise InputError(f"the trajectory spans {span:g} s: played at speed {speed:g} it would last "
                         f"{span / speed / 3600:.3g} h, past the {MAX_PLAY_SECONDS / 3600:g} h that playback shows; "
                         "play a part of it or raise the speed")
    count = int(round(span * fps)) + 1
    if count > MAX_FRAMES:
        fps = (MAX_FRAMES - 1) / span
        warnings.warn(f"the trajectory's {span:g} s would take {count} frames; showing {MAX_FRAMES} "
                      f"({fps:.3g} per second of trajectory time)", UnderactWarning, stacklevel=3)
        count = MAX_FRAMES
    times = np.arange(count) / fps
    at = np.minimum(t[0] + times, t[-1])
    frames = np.column_stack([np.interp(at, t, column) for column in q.T])
    modes = trajectory.mode[np.searchsorted(t, at, side="right") - 1]
    return times, frames, modes


def _columns(system: System, trajectory: Trajectory) -> np.ndarray:
    """The trajectory's q with its columns in the system's joint order,
    matched by name (a file's columns may come in another order); unnamed
    columns (``q0, q1, ...``) are taken in order."""
    _check_trajectory(system, trajectory)
    torques = list(trajectory.active_joints)
    if torques != [f"tau{i}" for i in range(len(torques))] and sorted(torques) != sorted(system.active_joints):
        warnings.warn(f"the trajectory's torques are for {torques}, but {system.source}'s active joints are "
                      f"{list(system.active_joints)}: is it a run of another robot? (playback shows its positions)",
                      UnderactWarning, stacklevel=4)
    names = list(trajectory.joint_names)
    if names == [f"q{i}" for i in range(system.n)] or names == list(system.joint_names):
        return trajectory.q
    if sorted(names) != sorted(system.joint_names):
        raise InputError(f"the trajectory's columns are for joints {names}, but {system.source} has joints "
                         f"{list(system.joint_names)}: is it a run of another robot?")
    return trajectory.q[:, [names.index(joint) for joint in system.joint_names]]


def _check_trajectory(system: System, trajectory: Trajectory) -> None:
    check_system(system)
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"expected a Trajectory, got {type(trajectory).__name__}")
    t, q = trajectory.t, trajectory.q
    if len(t) == 0:
        raise InputError("the trajectory is empty")
    if q.shape[1] != system.n:
        raise InputError(
            f"trajectory q has shape {q.shape} (coordinates {list(trajectory.joint_names)}), but "
            f"{system.source} has n = {system.n} (joints {list(system.joint_names)}): "
            f"expected shape ({len(t)}, {system.n})"
        )
    trajectory.check()  # its arrays may have been edited since it was built


def _check_ghost(system: System, ghost) -> np.ndarray | None:
    return None if ghost is None else check_vector(ghost, system.n, "ghost")


def _unique(modes) -> list[str]:
    """Distinct non-empty modes, in order of first appearance."""
    return list(dict.fromkeys(mode for mode in modes if mode))


def _label_node(mode: str) -> str:
    return f"{_ROOT}/mode/{_node_name(mode)}"


def _node_name(name: str) -> str:
    """``name`` as one meshcat path element, one to one: "/" separates path
    elements, so it (and "%", the escape) are percent-encoded."""
    return name.replace("%", "%25").replace("/", "%2F") or "%"


def _translation(p: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = p
    return pose
