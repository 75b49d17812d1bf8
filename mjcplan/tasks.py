"""Built-in tasks: the scenes that ship with mjcplan, found by name from any directory.

    scene_path("tatami_flip")           -> .../mjcf/scenes/tatami_flip.xml (the package's copy)
    scene_path("my_task.xml")           -> my_task.xml, a user's own scene file, as given
    builtin_scenes()                    -> ["board_lean", "cabinet_lower_table", ..., "tatami_unload"] (the four tasks and ten examples)

The MJCF tree (robot, shared pieces, scenes) lives at the repository's top as ``mjcf/``; a wheel carries
the same tree as package data, ``mjcplan/mjcf/`` (see ``pyproject.toml``). :func:`mjcf_dir` finds whichever
this copy of the package has: the wheel's, else the source checkout's (an editable install, or the
repository on ``sys.path``). The scenes include ``../mobile_xarm7.xml`` and ``../common/*.xml``, so the
whole tree is found together, never a scene alone.

A name that is an existing file is that file; otherwise a built-in task name; anything else is a
:class:`~mjcplan.errors.SceneError` in one line: an unknown name's lists the built-in names, a missing file's
(a name with a suffix or a folder) says where they are listed.
"""

from __future__ import annotations

from pathlib import Path

from mjcplan.errors import SceneError

ROBOT_FILE = "mobile_xarm7.xml"


def mjcf_dir() -> Path:
    """The folder holding ``mobile_xarm7.xml``, ``common/`` and ``scenes/``."""
    here = Path(__file__).resolve().parent
    for folder in (here / "mjcf", here.parent / "mjcf"):  # installed wheel, then the source checkout
        if (folder / ROBOT_FILE).is_file():
            return folder
    raise SceneError(f"mjcplan's MJCF files are missing (looked in {here / 'mjcf'} and {here.parent / 'mjcf'}): reinstall mjcplan")


def builtin_scenes() -> list[str]:
    """Names of the built-in tasks, sorted."""
    return sorted(p.stem for p in (mjcf_dir() / "scenes").glob("*.xml"))


def scene_path(name_or_path) -> Path:
    """The scene file for a built-in task name or a path to an MJCF file; see the module docstring."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    text = str(name_or_path)
    names = builtin_scenes()
    if text in names:
        return mjcf_dir() / "scenes" / f"{text}.xml"
    known = ", ".join(names)
    if path.suffix or len(path.parts) > 1:
        # a path was meant: the fourteen names would make the line long and say little ('mjcplan scenes' lists them)
        raise SceneError(f"scene file '{path}' not found: pass an existing MJCF file or a built-in task name "
                         "('mjcplan scenes' lists them)")
    raise SceneError(f"unknown scene '{text}': built-in tasks are {known} (see 'mjcplan scenes'), or pass an MJCF file")
