"""Where third-party robot files live."""

from __future__ import annotations

import site
import sysconfig
from pathlib import Path

from ..exceptions import ModelError

__all__ = ["example_robot_data_share", "example_robot_data_urdf", "default_package_dirs"]


def example_robot_data_share() -> Path:
    """The ``share`` folder of the example-robot-data package.

    example-robot-data 6 ships files only, under
    ``<site-packages>/cmeel.prefix/share/example-robot-data``; pass this
    folder in ``package_dirs`` so ``package://example-robot-data/...`` meshes
    resolve.
    """
    candidates = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"],
                  *site.getsitepackages(), site.getusersitepackages()]
    for folder in candidates:
        share = Path(folder) / "cmeel.prefix" / "share"
        if (share / "example-robot-data").is_dir():
            return share
    raise ModelError("example-robot-data is not installed (pip install example-robot-data)")


def example_robot_data_urdf(robot: str, urdf: str | None = None) -> Path:
    """Path of ``robots/<robot>_description/urdf/<urdf or robot>.urdf``."""
    path = (example_robot_data_share() / "example-robot-data" / "robots" / f"{robot}_description"
            / "urdf" / f"{urdf or robot}.urdf")
    if not path.is_file():
        raise ModelError(f"example-robot-data has no URDF {path}")
    return path


def default_package_dirs() -> list[Path]:
    """Folders always searched for ``package://`` paths: example-robot-data's
    ``share`` folder, when it is installed (it is a dependency)."""
    try:
        return [example_robot_data_share()]
    except ModelError:
        return []
