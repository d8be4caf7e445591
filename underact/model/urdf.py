"""Reading URDF files as others publish them, before Pinocchio sees them.

Pinocchio's parser (urdfdom) refuses some legal files, silently drops what
it cannot parse, and reports on the process's stderr. So underact parses the
XML itself first and hands Pinocchio a normalized text:

- a joint whose parent ``world`` is never defined as a link loads as in
  Drake, where the world is implicit: ``<link name="world"/>`` is added;
- relative mesh paths (``./meshes/link1.obj``) are made absolute against
  the URDF's folder, ``file://`` paths lose their scheme;
- urdfdom's own stderr lines never reach the user: they are captured, and
  an error names the file and the culprit instead.

urdfdom drops an ``<inertial>`` whose numbers it cannot parse (a decimal
comma, ``nan``) and loads the link massless, and it accepts empty or
inverted limits and negative damping; so every number of the file is read
here first, and refused with the link or joint and the attribute named:
not a number, not finite, a lower limit above the upper one, negative
damping, friction, effort or speed, a movable joint with a zero-length
axis. So are duplicate names, joints that name undefined links, a link
with two parents, a cycle, and mimic joints (Pinocchio would make them
independent degrees of freedom). Files over :data:`URDF_MAX_BYTES` are
refused before parsing. :func:`resolve_meshes` finds every mesh of the visuals before
anything is drawn, so a missing one is known before a run, not after it.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from .._files import check_size, read_limit
from ..exceptions import InputError, ModelError

__all__ = ["UrdfDocument", "read_urdf", "build_model", "resolve_meshes", "MeshReport", "build_visual_model"]

#: The link Drake and others treat as defined even when a file does not define it.
WORLD = "world"

#: Largest URDF read by default (bytes): 16 MiB; the environment variable
#: ``UNDERACT_MAX_FILE_BYTES`` overrides it.
URDF_MAX_BYTES = 16 * 2**20

#: The numeric attributes of a URDF: element -> {attribute: count of numbers}.
_NUMBERS = {
    "origin": {"xyz": 3, "rpy": 3},
    "mass": {"value": 1},
    "inertia": {name: 1 for name in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "axis": {"xyz": 3},
    "limit": {"lower": 1, "upper": 1, "effort": 1, "velocity": 1},
    "dynamics": {"damping": 1, "friction": 1},
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {"scale": 3},
    "color": {"rgba": 4},
}
#: Attributes that must not be negative.
_NON_NEGATIVE = {("mass", "value"), ("limit", "effort"), ("limit", "velocity"), ("dynamics", "damping"),
                 ("dynamics", "friction")}
_MOVABLE = ("revolute", "continuous", "prismatic", "floating", "planar")


@dataclass(frozen=True)
class UrdfDocument:
    """A parsed URDF: its file, its ``<robot>`` element and the normalized
    text that Pinocchio is given.

    Attributes
    ----------
    path : pathlib.Path
        The file.
    robot : xml.etree.ElementTree.Element
        The ``<robot>`` element as written (annotations are read from it).
    text : str
        The normalized document (implicit world added, mesh paths absolute).
    """

    path: Path
    robot: ET.Element
    text: str

    @property
    def folder(self) -> Path:
        """The folder the URDF's relative paths are resolved against."""
        return self.path.parent


def read_urdf(path: str | Path) -> UrdfDocument:
    """Parse a URDF file and normalize it for Pinocchio.

    Raises
    ------
    ModelError
        If the file is missing, unreadable, not XML, not a ``<robot>``, or
        has a mimic joint; each message names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"URDF file not found: {path}")
    try:
        check_size(path, read_limit(URDF_MAX_BYTES))
    except InputError as err:
        raise ModelError(str(err)) from None
    try:
        tree = ET.parse(path)
    except ET.ParseError as err:
        raise ModelError(f"malformed URDF {path}: {err}") from None
    except OSError as err:
        raise ModelError(f"cannot read URDF {path}: {err}") from None
    robot = tree.getroot()
    if robot.tag != "robot":
        raise ModelError(f"{path}: root element is <{robot.tag}>, expected <robot>")
    _refuse_mimic_joints(robot, path)
    _check_numbers(robot, path)
    _check_tree(robot, path)
    normalized = ET.fromstring(ET.tostring(robot))
    _add_implicit_world(normalized)
    _absolute_mesh_paths(normalized, path.parent)
    return UrdfDocument(path, robot, ET.tostring(normalized, encoding="unicode"))


def build_model(document: UrdfDocument) -> pin.Model:
    """The Pinocchio model of a document, urdfdom's stderr captured.

    Raises
    ------
    ModelError
        Pinocchio refuses the file; the message names it and carries
        urdfdom's own explanation.
    """
    with _captured_stderr() as captured:
        try:
            return pin.buildModelFromXML(document.text)
        except (RuntimeError, ValueError) as err:
            failure = err
    detail = " ".join(captured.text.split()) or str(failure)
    raise ModelError(f"Pinocchio cannot build a model from {document.path}: {detail}")


@dataclass(frozen=True)
class MeshReport:
    """What :func:`resolve_meshes` found.

    Attributes
    ----------
    text : str
        The document with every found mesh path absolute and the visuals of
        missing and outside meshes removed.
    missing : tuple of (str, str)
        (link, mesh path as written) of every mesh that was not found.
    outside : tuple of (str, pathlib.Path)
        (link, file) of every mesh that lies outside the URDF's folder and
        the package folders: not read (a shared HTML page would carry the
        file), its link drawn as a rod.
    found : tuple of (str, pathlib.Path)
        (link, file) of every mesh that was found inside them.
    """

    text: str
    missing: tuple[tuple[str, str], ...]
    outside: tuple[tuple[str, Path], ...]
    found: tuple[tuple[str, Path], ...] = ()


def resolve_meshes(document: UrdfDocument, package_dirs: Sequence[str | Path]) -> MeshReport:
    """Find the file of every visual mesh: ``package://NAME/rest`` in
    ``package_dirs`` (each a folder holding package folders), other paths as
    the normalized document has them (absolute). A mesh whose file (symlinks
    followed) lies outside the URDF's folder, its ROS package (the nearest
    folder above it with a ``package.xml``: ``pkg/urdf/`` beside
    ``pkg/meshes/``) and the package folders is left out like a missing
    one: no path a URDF names leaves the folders the user chose."""
    robot = ET.fromstring(document.text)
    roots = [document.folder.resolve(), *_package_roots(document.folder), *(Path(p).resolve() for p in package_dirs)]
    missing, outside, meshes = [], [], []
    for link in robot.iter("link"):
        for visual in list(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            written = mesh.get("filename", "")
            found = _mesh_file(written, package_dirs)
            if found is None:
                missing.append((link.get("name", ""), written))
                link.remove(visual)
                continue
            if not any(found.resolve().is_relative_to(root) for root in roots):  # resolve: symlinks too
                outside.append((link.get("name", ""), found))
                link.remove(visual)  # never read: a page would carry the file
                continue
            check_size(found)  # before the mesh loader and a page read it whole
            mesh.set("filename", str(found))
            meshes.append((link.get("name", ""), found))
    return MeshReport(ET.tostring(robot, encoding="unicode"), tuple(missing), tuple(outside), tuple(meshes))


def _package_roots(folder: Path) -> list[Path]:
    """The ROS package holding ``folder`` (the nearest folder at or above it
    with a ``package.xml``), as it is and where its ``package.xml`` links to
    (a colcon ``--symlink-install`` tree links into the sources); none
    outside a package."""
    for candidate in [folder.absolute(), *folder.absolute().parents]:
        if (candidate / "package.xml").is_file():
            return [candidate.resolve(), (candidate / "package.xml").resolve().parent]
    return []


def build_visual_model(model: pin.Model, text: str, package_dirs: Sequence[str | Path],
                       source: str | Path) -> pin.GeometryModel:
    """The visual geometry of a URDF text (from :func:`resolve_meshes`),
    urdfdom's stderr captured; :class:`ModelError` names ``source``."""
    with _captured_stderr() as captured:
        try:
            return pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL,
                                               package_dirs=[str(p) for p in package_dirs])
        except (RuntimeError, ValueError) as err:
            failure = err
    detail = " ".join(captured.text.split()) or " ".join(str(failure).split())
    unreadable = re.search(r"Could not load resource (.+?\.(?:stl|obj|dae)) (.*?)(?: Hint:.*)?$", detail,
                           re.IGNORECASE)
    if unreadable:  # coal's message, with its C++ source location
        detail = f"mesh {unreadable.group(1)} cannot be read: {unreadable.group(2)}"
    raise ModelError(f"{source}: cannot load the visual geometry: {detail}")


def _mesh_file(written: str, package_dirs: Sequence[str | Path]) -> Path | None:
    if written.startswith("package://"):
        rest = written.removeprefix("package://")
        candidates = [Path(folder) / rest for folder in package_dirs]
    else:
        candidates = [Path(written)]
    return next((path for path in candidates if path.is_file()), None)


def _refuse_mimic_joints(robot: ET.Element, path: Path) -> None:
    # Pinocchio's URDF parser ignores <mimic>: the joint would become an
    # independent degree of freedom, silently dropping the coupling.
    for joint in robot.iter("joint"):
        if joint.find("mimic") is not None:
            raise ModelError(
                f"{path}: joint {joint.get('name')!r} is a mimic joint; underact refuses mimic "
                "joints (Pinocchio would treat it as an independent degree of freedom)"
            )


def _check_numbers(robot: ET.Element, path: Path) -> None:
    """Every numeric attribute of every link and joint, read as urdfdom would
    read it but refused when it cannot be (urdfdom drops it silently)."""
    for kind in ("link", "joint"):
        for owner in robot.findall(kind):
            name = owner.get("name")
            for element in owner.iter():
                for attribute, count in _NUMBERS.get(element.tag, {}).items():
                    text = element.get(attribute)
                    if text is not None:
                        _numbers(text, count, f"{path}: {kind} {name!r}: <{element.tag} {attribute}=...>",
                                 (element.tag, attribute) in _NON_NEGATIVE)
            if kind == "joint":
                _check_joint(owner, path)


def _numbers(text: str, count: int, where: str, non_negative: bool) -> list[float]:
    parts = text.split()
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = None
    if values is None or len(values) != count:
        raise ModelError(f"{where} must be {count} number{'s' * (count > 1)}, got {text!r}")
    if not all(math.isfinite(value) for value in values):
        raise ModelError(f"{where} must be finite, got {text!r}")
    if non_negative and any(value < 0 for value in values):
        raise ModelError(f"{where} must not be negative, got {text!r}")
    return values


def _check_joint(joint: ET.Element, path: Path) -> None:
    """Limits that describe a range, and an axis that is a direction."""
    name, kind = joint.get("name"), joint.get("type")
    limit = joint.find("limit")
    if kind in ("revolute", "prismatic") and limit is not None and \
            limit.get("lower") is not None and limit.get("upper") is not None:
        lower, upper = float(limit.get("lower")), float(limit.get("upper"))
        if lower > upper:
            raise ModelError(f"{path}: joint {name!r}: <limit lower={lower:g} upper={upper:g}> is an empty range "
                             "(lower above upper)")
    axis = joint.find("axis")
    if kind in _MOVABLE and axis is not None and axis.get("xyz") is not None:
        if math.hypot(*(float(x) for x in axis.get("xyz").split())) < 1e-12:
            raise ModelError(f"{path}: joint {name!r} has a zero-length axis {axis.get('xyz')!r}")


def _check_tree(robot: ET.Element, path: Path) -> None:
    """Unique names, joints between defined links, one parent per link, no cycle."""
    links = [link.get("name") for link in robot.findall("link")]
    joints = robot.findall("joint")
    for kind, names in (("link", links), ("joint", [joint.get("name") for joint in joints])):
        seen = set()
        for name in names:
            if name in seen:
                raise ModelError(f"{path}: {kind} name {name!r} appears twice")
            seen.add(name)
    known = set(links) | {WORLD}
    parent_of = {}
    for joint in joints:
        ends = [joint.find(end) for end in ("parent", "child")]
        if any(end is None or end.get("link") is None for end in ends):
            raise ModelError(f"{path}: joint {joint.get('name')!r} needs <parent link=...> and <child link=...>")
        parent, child = (end.get("link") for end in ends)
        for end, link in (("parent", parent), ("child", child)):
            if link not in known:
                raise ModelError(f"{path}: joint {joint.get('name')!r} names {end} link {link!r}, which the file "
                                 "does not define")
        if child in parent_of:
            raise ModelError(f"{path}: link {child!r} is the child of two joints, {parent_of[child][0]!r} and "
                             f"{joint.get('name')!r}")
        parent_of[child] = (joint.get("name"), parent)
    for start in parent_of:
        link, visited = start, [start]
        while link in parent_of:
            link = parent_of[link][1]
            if link == start:
                raise ModelError(f"{path}: the joints form a cycle: link {start!r} is its own ancestor "
                                 f"(through {' -> '.join(visited)})")
            visited.append(link)


def _add_implicit_world(robot: ET.Element) -> None:
    links = {link.get("name") for link in robot.findall("link")}
    parents = {parent.get("link") for parent in robot.iter("parent")}
    if WORLD in parents and WORLD not in links:
        robot.insert(0, ET.Element("link", name=WORLD))


def _absolute_mesh_paths(robot: ET.Element, folder: Path) -> None:
    for mesh in robot.iter("mesh"):
        written = mesh.get("filename")
        if not written or written.startswith("package://"):
            continue
        path = Path(written.removeprefix("file://"))
        # ".." removed, symlinks kept: what the file names (resolve_meshes checks where links lead)
        mesh.set("filename", os.path.normpath(path if path.is_absolute() else folder.absolute() / path))


class _Captured:
    text = ""


@contextmanager
def _captured_stderr() -> Iterator[_Captured]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom's
    console_bridge), so it never reaches the user's terminal."""
    captured = _Captured()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read().decode("utf-8", errors="replace")
