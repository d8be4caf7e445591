"""Ready robots: the URDFs bundled with underact, and n-link chains built in code.

The bundled files sit in the repository's ``urdf/`` folder and install as
package data, so :func:`path` finds them from any install, editable or not::

    >>> import underact as ua
    >>> ua.models.names()
    ('acrobot', 'gymnast', 'pendubot')
    >>> acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)
"""

from __future__ import annotations

import difflib
import os
from importlib import resources
from pathlib import Path

from ..exceptions import ModelError
from .chains import acrobot, gymnast, gymnast_parameters, planar_chain, planar_chain_urdf

__all__ = ["names", "path", "resolve", "planar_chain", "planar_chain_urdf", "acrobot", "gymnast",
           "gymnast_parameters"]

_PACKAGE = "underact.model.bundled"


def _folder() -> Path:
    return Path(str(resources.files(_PACKAGE)))


def names() -> tuple[str, ...]:
    """The bundled models' names, sorted.

    Returns
    -------
    tuple of str
        Names :func:`path` takes, e.g. ``"acrobot"``.
    """
    return tuple(sorted(p.stem for p in _folder().glob("*.urdf")))


def path(name: str) -> Path:
    """The file of the bundled model ``name`` (see :func:`names`).

    Parameters
    ----------
    name
        A bundled model's name, e.g. ``"acrobot"``.

    Returns
    -------
    pathlib.Path
        Its URDF file.

    Raises
    ------
    ModelError
        No bundled model has that name; the message lists them.
    """
    if name not in names():  # a name, not a path: "../x" must not reach outside the bundle
        raise ModelError(f"no bundled model {name!r}; bundled: {', '.join(names())}")
    return _folder() / f"{name}.urdf"


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A URDF file from what a user typed: an existing file as it is, else a
    bundled model's name (``underact swingup acrobot``, even beside a
    folder named ``acrobot``).

    Parameters
    ----------
    name_or_path
        A path to a URDF, or a bundled model's name.

    Returns
    -------
    pathlib.Path
        The file (which :func:`underact.load` checks).

    Raises
    ------
    ModelError
        A folder, or a name without a suffix that is neither a file nor a
        bundled model; the message lists the bundled models and suggests
        the closest.
    """
    given = Path(name_or_path)
    # what a bundled model's name looks like: no suffix, no folder
    typed = isinstance(name_or_path, str) and not given.suffix and given.name == name_or_path
    if given.is_file():
        return given
    if typed and name_or_path in names():
        return path(name_or_path)
    if given.is_dir():
        raise ModelError(f"{given} is a folder, not a URDF file")
    if typed:  # a misspelt name, most likely: "URDF file not found" would not say what else it could be
        close = difflib.get_close_matches(name_or_path, names(), n=1)
        raise ModelError(f"{name_or_path!r} is neither a file nor a bundled model"
                         + (f"; did you mean {close[0]!r}?" if close else "")
                         + f" (bundled: {', '.join(names())})")
    return given
