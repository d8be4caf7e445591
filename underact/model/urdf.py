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
comma, ``nan``, ``1_0``) or that lacks its ``<mass>``, its ``<inertia>`` or
one of the six moments, and loads the link massless or with no rotational
inertia; it uses the first of two ``<inertial>`` elements; and it accepts
empty or inverted limits and negative damping. So every number of the file
is read here first, as urdfdom reads it, and refused with the link or joint
and the attribute named: not a number, not finite, a lower limit above the
upper one, negative damping, friction, effort or speed, a movable joint
with a zero-length axis; so is an incomplete or repeated ``<inertial>``.
So are duplicate names, the name ``universe`` (Pinocchio's root joint and
frame), joints that name undefined links, a link with two parents, a cycle,
movable mimic joints (Pinocchio would make them independent degrees of
freedom) and unexpanded xacro files. Should urdfdom still report an error
on a model it builds, the error is raised. Files over
:data:`URDF_MAX_BYTES` are refused before parsing. :func:`resolve_meshes` finds every mesh of the visuals before
anything is drawn, so a missing one is known before a run, not after it.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from .._files import check_size, read_limit
from ..exceptions import InputError, ModelError, UnderactWarning

__all__ = ["UrdfDocument", "read_urdf", "build_model", "resolve_meshes", "MeshReport", "build_visual_model"]

#: The link Drake and others treat as defined even when a file does not define it.
WORLD = "world"

#: The name Pinocchio gives its own root joint and frame.
UNIVERSE = "universe"

#: Largest URDF read by default (bytes): 16 MiB; the environment variable
#: ``UNDERACT_MAX_FILE_BYTES`` overrides it.
URDF_MAX_BYTES = 16 * 2**20

#: The six moments urdfdom needs in an ``<inertia>``.
_MOMENTS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: The numeric attributes of a URDF: element -> {attribute: count of numbers}.
_NUMBERS = {
    "origin": {"xyz": 3, "rpy": 3},
    "mass": {"value": 1},
    "inertia": {name: 1 for name in _MOMENTS},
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
#: A number as urdfdom reads one: C++ ``>>`` in the classic locale, which
#: skips leading white space and must consume the rest, so ASCII digits with
#: an optional sign, point and exponent (float() also takes "1_0", "١" and
#: trailing spaces, which urdfdom drops). inf and nan are taken too, only so
#: that they are refused as not finite rather than as not numbers.
_NUMBER = re.compile(r"[ \t\n\v\f\r]*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
                     re.IGNORECASE)
#: Words of urdfdom's errors about what is only drawn (a visual's colour or
#: shape), which leave the dynamics as the file gives them.
_DRAWN = ("material", "color", "colour", "texture", "geometry", "visual", "collision", "mesh")
#: Said when float() would read what urdfdom does not.
_STRICT_HINT = (" (urdfdom reads only ASCII decimals split at spaces: no '_', no other digits, no tabs, no space "
                "after a lone number)")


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
        If no path is given, or the file is missing, a folder,
        unreadable, not XML, not a ``<robot>``, a xacro file, or has what
        the module's description lists; each message names the file.
    """
    if isinstance(path, str) and not path.strip():
        raise ModelError("no URDF path given (an empty string)")  # Path("") would be the current folder
    path = Path(path)
    if path.is_dir():
        raise ModelError(f"{path} is a folder, not a URDF file")
    if not path.is_file():
        # a bare name is most likely a bundled model's, which the command line takes as such
        bundled = f" (a bundled model? ua.models.path({str(path)!r}) gives its file)" if path.name == str(path) \
            and not path.suffix else ""
        raise ModelError(f"URDF file not found: {path}{bundled}")
    try:
        check_size(path, read_limit(URDF_MAX_BYTES))
    except InputError as err:
        raise ModelError(str(err)) from None
    try:
        tree = ET.parse(path)
    except ET.ParseError as err:
        raise ModelError(_parse_error(path, err)) from None
    except OSError as err:
        raise ModelError(f"cannot read URDF {path}: {err}") from None
    robot = tree.getroot()
    if robot.tag != "robot":
        raise ModelError(f"{path}: root element is <{robot.tag}>, expected <robot>")
    _refuse_xacro(robot, path)
    _refuse_reserved_names(robot, path)
    _refuse_mimic_joints(robot, path)
    _check_numbers(robot, path)
    _check_inertials(robot, path)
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
        Pinocchio refuses the file, or urdfdom reports an error and builds
        a model all the same (it drops what it cannot parse, an
        ``<inertial>`` say); the message names the file and carries
        urdfdom's own explanation.
    """
    failure = None
    with _captured_stderr() as captured:
        try:
            model = pin.buildModelFromXML(document.text)
        except (RuntimeError, ValueError) as err:
            failure = err
    if failure is None:
        errors = _logged_errors(captured.text)
        drawn = [error for error in errors if any(word in error.lower() for word in _DRAWN)]
        if drawn:  # what is drawn only: the dynamics are the file's, the picture may lack a colour or a shape
            warnings.warn(f"{document.path}: urdfdom could not read {'; '.join(drawn)}", UnderactWarning,
                          stacklevel=3)
        if len(drawn) < len(errors):  # a safety net under read_urdf's checks: the model is not the file's
            raise ModelError(f"{document.path}: urdfdom reported an error and built a model without what it "
                             f"could not read: {'; '.join(e for e in errors if e not in drawn)}")
        return model
    detail = " ".join(captured.text.split()) or str(failure)
    raise ModelError(f"Pinocchio cannot build a model from {document.path}: {detail}")


def _logged_errors(text: str) -> list[str]:
    """The messages of urdfdom's ``Error:`` lines (console_bridge prints
    ``Error:   message`` and then ``at line N in file.cpp``); its warnings
    and information lines are left alone."""
    return [" ".join(line.split()[1:]) for line in text.splitlines() if line.startswith("Error:")]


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
    for link in robot.findall("link"):  # the robot's own: urdfdom reads no <link> nested in a <gazebo> block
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


def _parse_error(path: Path, err: ET.ParseError) -> str:
    """The message for a file that is not XML; an undeclared ``xacro:``
    prefix is a xacro file, not a broken one."""
    message = f"malformed URDF {path}: {err}"
    if "unbound prefix" in str(err) and "xacro:" in path.read_bytes().decode("utf-8", errors="replace"):
        message += f"; it looks like a xacro file: {_expand_first(path)}"
    return message


def _expand_first(path: Path) -> str:
    """The advice for a xacro file, with a command that would expand it."""
    stem = path.name.removesuffix(".xacro").removesuffix(".urdf")
    expanded = f"{stem}.urdf" if f"{stem}.urdf" != path.name else f"{stem}_expanded.urdf"
    return f"expand it into a URDF first, e.g. `xacro {path.name} > {expanded}`"


def _in_xacro_namespace(name: str) -> bool:
    return name.startswith("{") and "xacro" in name[1:].partition("}")[0]


def _refuse_xacro(robot: ET.Element, path: Path) -> None:
    """A xacro file is a program that writes a URDF: read as a URDF, its
    macros, properties and ``${...}`` expressions would be skipped or
    garbled and a smaller or different robot loaded, silently."""
    # an expanded file often keeps xmlns:xacro on <robot>: only its use counts
    for element in robot.iter():
        if not isinstance(element.tag, str):  # a comment or processing instruction
            continue
        if _in_xacro_namespace(element.tag):
            found = f"element <xacro:{element.tag.partition('}')[2]}>"
        elif any(_in_xacro_namespace(name) for name in element.attrib):
            found = f"a xacro attribute in <{element.tag}>"
        elif any("${" in value for value in element.attrib.values()):
            found = f"a ${{...}} expression in <{element.tag}>"
        else:
            continue
        raise ModelError(f"{path} is a xacro file ({found}), not a URDF: {_expand_first(path)}")


def _refuse_reserved_names(robot: ET.Element, path: Path) -> None:
    # Pinocchio's getJointId("universe") and getFrameId("universe") find its
    # own root, so a joint's limits and annotations would silently vanish.
    for kind in ("link", "joint"):
        for element in robot.findall(kind):
            if element.get("name") == UNIVERSE:
                raise ModelError(f"{path}: {kind} {UNIVERSE!r}: Pinocchio names its root joint and frame "
                                 f"{UNIVERSE!r}, so the {kind} would be confused with them; rename it")


def _refuse_mimic_joints(robot: ET.Element, path: Path) -> None:
    # Pinocchio's URDF parser ignores <mimic>: the joint would become an
    # independent degree of freedom, silently dropping the coupling. Only the
    # robot's own joints: a <joint> in a <gazebo> or <transmission> block is
    # no joint of the model. A fixed joint has no degree of freedom to couple
    # (Pinocchio merges its links), so its <mimic> changes nothing: Talos's
    # gripper fingers are published so.
    for joint in robot.findall("joint"):
        if joint.find("mimic") is not None and joint.get("type") != "fixed":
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
    """The ``count`` numbers of an attribute, read as urdfdom reads them:
    one number is the whole text, several are split at spaces."""
    parts = [part for part in text.split(" ") if part] if count > 1 else [text]
    if len(parts) != count or not all(_NUMBER.fullmatch(part) for part in parts):
        raise ModelError(f"{where} must be {count} number{'s' * (count > 1)}, got {text!r}"
                         f"{_STRICT_HINT if _python_reads(text, count) else ''}")
    values = [float(part) for part in parts]
    if not all(math.isfinite(value) for value in values):
        raise ModelError(f"{where} must be finite, got {text!r}")
    if non_negative and any(value < 0 for value in values):
        raise ModelError(f"{where} must not be negative, got {text!r}")
    return values


def _python_reads(text: str, count: int) -> bool:
    """Whether float() reads the text as ``count`` numbers where urdfdom
    does not: the difference is then worth explaining."""
    try:
        return len([float(part) for part in text.split()]) == count
    except ValueError:
        return False


def _check_joint(joint: ET.Element, path: Path) -> None:
    """Limits that describe a range, and an axis that is a direction (their
    numbers already read by :func:`_check_numbers`)."""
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


def _check_inertials(robot: ET.Element, path: Path) -> None:
    """An ``<inertial>`` urdfdom can read whole: it drops one without its
    ``<mass value>`` (the link loads massless), its ``<inertia>`` or any of
    the six moments (the link loads with no rotational inertia), and reads
    only the first of two ``<inertial>``, ``<mass>``, ``<inertia>`` or
    ``<origin>``."""
    for link in robot.findall("link"):
        where = f"{path}: link {link.get('name')!r}"
        inertials = link.findall("inertial")
        if len(inertials) > 1:
            raise ModelError(f"{where} has {len(inertials)} <inertial> elements; urdfdom would use the first "
                             "only: merge them into one")
        for inertial in inertials:
            for tag in ("mass", "inertia", "origin"):
                if len(inertial.findall(tag)) > 1:
                    raise ModelError(f"{where}: its <inertial> has {len(inertial.findall(tag))} <{tag}> elements; "
                                     "urdfdom would use the first only")
            mass, inertia = inertial.find("mass"), inertial.find("inertia")
            if mass is None or mass.get("value") is None:
                raise ModelError(f"{where}: its <inertial> has no <mass value=...>; urdfdom would drop the "
                                 "<inertial> and load the link massless")
            if inertia is None:
                raise ModelError(f"{where}: its <inertial> has no <inertia>; urdfdom would load the link with no "
                                 "rotational inertia")
            missing = [moment for moment in _MOMENTS if inertia.get(moment) is None]
            if missing:
                raise ModelError(f"{where}: <inertia> lacks {', '.join(missing)} (all of {', '.join(_MOMENTS)} "
                                 "are needed; urdfdom would load the link with no rotational inertia)")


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
    # the robot's own joints: a <parent> in a <gazebo> block is no joint's
    parents = {parent.get("link") for parent in robot.findall("joint/parent")}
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
