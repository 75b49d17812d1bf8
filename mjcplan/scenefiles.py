"""The files a scene is made of, and the ``<compiler angle>`` each of them sets (docs/design.md §2).

A scene file ``<include>``s others (the robot, shared pieces), which may include more, and names asset
files (meshes, textures, height fields, skins). :func:`scene_files` lists them all, the scene first: the
inputs a command must never overwrite with one of its outputs (:func:`mjcplan.atomic.refuse_inputs`).
:func:`compiler_angles` lists every ``<compiler angle="...">`` in the order MuJoCo reads them: MuJoCo
compiles the whole model with the last one, so a scene that sets degrees ahead of the robot's include
gets radians silently (the loader refuses it, :func:`mjcplan.modelcheck.check_angles`).

Both read the XML text only for what the compiled model no longer says (which file set what). An include
is looked up beside the file that includes it, then beside the scene file, as MuJoCo does; an asset in
the compiler's ``meshdir``/``texturedir``/``assetdir`` (relative to the scene's folder), beside the file
naming it, then beside the scene. A file that is missing or does not parse is skipped: MuJoCo has already
compiled the scene, so it is not one of the scene's files.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path

_ASSET_TAGS = ("mesh", "texture", "hfield", "skin")
_DIR_ATTRIBUTES = ("meshdir", "texturedir", "assetdir")


def _parse(path: Path):
    """The root element, comments dropped first: MuJoCo's parser (tinyxml2) takes comments holding "--",
    which strict XML does not."""
    try:
        return ElementTree.fromstring(re.sub(rb"<!--.*?-->", b"", path.read_bytes(), flags=re.S))
    except (OSError, ElementTree.ParseError):
        return None


def _first_file(name: str, folders) -> Path | None:
    candidate = Path(name).expanduser()
    if candidate.is_absolute():
        return candidate if candidate.is_file() else None
    for folder in folders:
        if (folder / candidate).is_file():
            return folder / candidate
    return None


def _walk(scene: Path):
    """(file, element) for every element of the scene and its includes, in MuJoCo's reading order."""
    scene = Path(scene)
    seen: set = set()

    def visit(path: Path):
        key = path.resolve()
        if key in seen:
            return
        seen.add(key)
        root = _parse(path)
        if root is None:
            return
        for element in root.iter():
            if element.tag == "include" and element.get("file"):
                included = _first_file(element.get("file"), (path.parent, scene.parent))
                if included is not None:
                    yield included, None
                    yield from visit(included)
            else:
                yield path, element

    yield scene, None
    yield from visit(scene)


def compiler_angles(scene) -> list[tuple[Path, str]]:
    """(file, value) of every ``<compiler angle="...">`` of the scene and its includes, in reading order."""
    return [(path, element.get("angle")) for path, element in _walk(scene)
            if element is not None and element.tag == "compiler" and element.get("angle") is not None]


def scene_files(scene) -> list[Path]:
    """The scene file, every file it includes (recursively) and every asset file they name, each once,
    the scene first; paths as found (not resolved)."""
    scene = Path(scene)
    elements = list(_walk(scene))
    folders = []
    for _, element in elements:
        if element is not None and element.tag == "compiler":
            folders += [scene.parent / element.get(a) for a in _DIR_ATTRIBUTES if element.get(a)]
    files: dict = {}
    for path, element in elements:
        if element is None:
            files.setdefault(path.resolve(), path)
        elif element.tag in _ASSET_TAGS:
            for attribute, value in element.attrib.items():
                found = _first_file(value, (*folders, path.parent, scene.parent)) if attribute.startswith("file") else None
                if found is not None:
                    files.setdefault(found.resolve(), found)
    return list(files.values())
